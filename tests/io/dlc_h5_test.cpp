// DeepLabCut .h5: files that pandas/PyTables write from a shared CSV (table and fixed layouts,
// one animal and two) must read equal to the CSV of the same predictions; a minimal file
// written here by hand with the HDF5 C API (pickles typed out) reads to known values; and
// damaged pickles and truncated files give a FormatError, never a crash.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstdlib>
#include <fstream>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "test_support.hpp"

namespace quadmotion::io {
namespace {

namespace fs = std::filesystem;
using quadmotion::testing::temp_dir;

void expect_same_track(const Track2D& a, const Track2D& b, const std::string& what) {
  ASSERT_EQ(a.points, b.points) << what;
  ASSERT_EQ(a.num_frames, b.num_frames) << what;
  EXPECT_EQ(a.frame_names, b.frame_names) << what;
  EXPECT_EQ(a.individuals, b.individuals) << what;
  size_t diff = 0;
  for (size_t i = 0; i < a.xy.size(); ++i)
    diff += !(a.xy[i] == b.xy[i] || (std::isnan(a.xy[i]) && std::isnan(b.xy[i])));
  EXPECT_EQ(diff, 0u) << what;
  ASSERT_EQ(a.likelihood.size(), b.likelihood.size()) << what;
  diff = 0;
  for (size_t i = 0; i < a.likelihood.size(); ++i)
    diff +=
        !(a.likelihood[i] == b.likelihood[i] || (std::isnan(a.likelihood[i]) && std::isnan(b.likelihood[i])));
  EXPECT_EQ(diff, 0u) << what;
}

// Debian's python3 with pandas and PyTables (scripts/install-deps.sh installs them); the
// pyenv python first on PATH has neither.
constexpr const char* kPython = "/usr/bin/python3";

bool have_pandas_tables() {
  const std::string cmd = std::string(kPython) + " -c 'import pandas, tables' >/dev/null 2>&1";
  return std::system(cmd.c_str()) == 0;
}

// Writes predictions made from the labelled horse CSV (x, y as labelled, likelihood 0.95 where
// labelled, 0.1 where not) as CSV and .h5, for one animal and for two (the second shifted).
void make_files_with_pandas(const fs::path& csv_in, const fs::path& dir) {
  const fs::path script = dir / "make.py";
  std::ofstream(script) << R"(import sys
import numpy as np, pandas as pd
src, out = sys.argv[1], sys.argv[2]
lab = pd.read_csv(src, header=[0, 1, 2], index_col=[0, 1, 2])
scorer = lab.columns.get_level_values(0)[0]
parts = list(dict.fromkeys(lab.columns.get_level_values(1)))
def frame(individuals):
    cols, data = [], []
    for k, ind in enumerate(individuals):
        for p in parts:
            x = lab[(scorer, p, 'x')].values + 7.25 * k
            y = lab[(scorer, p, 'y')].values - 3.5 * k
            l = np.where(np.isnan(x), 0.1, 0.95)
            for c, v in (('x', x), ('y', y), ('likelihood', l)):
                cols.append((scorer, ind, p, c) if ind else (scorer, p, c))
                data.append(v)
    names = ['scorer', 'individuals', 'bodyparts', 'coords'] if individuals[0] else ['scorer', 'bodyparts', 'coords']
    return pd.DataFrame(np.array(data).T, columns=pd.MultiIndex.from_tuples(cols, names=names))
one, two = frame([None]), frame(['horse1', 'horse2'])
one.to_csv(out + '/pred.csv')
one.to_hdf(out + '/pred_table.h5', key='df_with_missing', format='table', mode='w')
one.to_hdf(out + '/pred_fixed.h5', key='df_with_missing', format='fixed', mode='w')
two.to_csv(out + '/ma.csv')
two.to_hdf(out + '/ma_table.h5', key='df_with_missing', format='table', mode='w')
two.to_hdf(out + '/ma_fixed.h5', key='df_with_missing', format='fixed', mode='w')
)";
  const std::string cmd =
      std::string(kPython) + " " + script.string() + " '" + csv_in.string() + "' '" + dir.string() + "' 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

TEST(DlcH5, PandasTableAndFixedFilesEqualTheCsvOfTheSamePredictions) {
  QM_SHARED_OR_SKIP(csv, "horse-dlc/CollectedData_lyphardcross.csv");
  if (!have_pandas_tables())
    GTEST_SKIP() << kPython << " lacks pandas or PyTables (apt python3-pandas python3-tables; "
                 << "scripts/install-deps.sh installs them)";
  const auto dir = temp_dir("dlc-h5");
  make_files_with_pandas(csv, dir);
  const Track2D from_csv = read_track2d(dir / "pred.csv");
  ASSERT_EQ(from_csv.num_frames, 301);
  ASSERT_EQ(from_csv.num_points(), 16);
  EXPECT_EQ(detect_format(dir / "pred_table.h5"), Format::kDlcH5);
  for (const char* f : {"pred_table.h5", "pred_fixed.h5"})
    expect_same_track(read_track2d(dir / f), from_csv, f);
  // The likelihood threshold acts the same on both.
  Read2DOptions o;
  o.likelihood_threshold = 0.5;
  expect_same_track(read_track2d(dir / "pred_table.h5", o), read_track2d(dir / "pred.csv", o), "threshold");
  EXPECT_GT(read_track2d(dir / "pred.csv", o).missing_fraction(), 0.0);

  // Two animals: all points as <individual>_<bodypart>, or one animal chosen by name.
  const Track2D ma_csv = read_track2d(dir / "ma.csv");
  EXPECT_EQ(ma_csv.individuals, (std::vector<std::string>{"horse1", "horse2"}));
  EXPECT_EQ(ma_csv.num_points(), 32);
  EXPECT_EQ(ma_csv.points[0], "horse1_nose");
  for (const char* f : {"ma_table.h5", "ma_fixed.h5"}) expect_same_track(read_track2d(dir / f), ma_csv, f);
  Read2DOptions h2;
  h2.individual = "horse2";
  const Track2D two = read_track2d(dir / "ma_table.h5", h2);
  expect_same_track(two, read_track2d(dir / "ma.csv", h2), "horse2");
  ASSERT_EQ(two.points, from_csv.points);
  for (int64_t f = 0; f < two.num_frames; ++f)
    if (from_csv.present(f, 0)) {
      EXPECT_FLOAT_EQ(two.at(f, 0)[0], static_cast<float>(static_cast<double>(from_csv.at(f, 0)[0]) + 7.25));
      break;
    }
  h2.individual = "horse3";
  try {
    read_track2d(dir / "ma_table.h5", h2);
    FAIL() << "expected an error for an unknown individual";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("it holds: horse1, horse2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_track2d(dir / "pred.csv", h2), InvalidArgument);
}

// ---- a minimal file written by hand ---------------------------------------------------------

// Columns (me, nose, x/y/likelihood) and (me, tail, x/y/likelihood) as protocol-0 pickles.
const char* kColumns =
    "(lp0\n(Vme\np1\nVnose\np2\nVx\np3\ntp4\na(g1\ng2\nVy\np5\ntp6\na(g1\ng2\nVlikelihood\np7\ntp8\n"
    "a(g1\nVtail\np9\ng3\ntp10\na(g1\ng9\ng5\ntp11\na(g1\ng9\ng7\ntp12\na.";
const char* kNonIndexAxes =
    "(lp0\n(I1\n(lp1\n(Vme\np2\nVnose\np3\nVx\np4\ntp5\na(g2\ng3\nVy\np6\ntp7\na(g2\ng3\nVlikelihood\np8\n"
    "tp9\na(g2\nVtail\np10\ng4\ntp11\na(g2\ng10\ng6\ntp12\na(g2\ng10\ng8\ntp13\natp14\na.";

void put_string_attr(hid_t obj, const char* name, const std::string& value) {
  const hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, value.size() + 1);
  const hid_t s = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name, t, s, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, t, value.c_str());
  H5Aclose(a), H5Sclose(s), H5Tclose(t);
}

// Three rows: frame numbers 10, 11, 12; the tail is missing in row 1.
void write_minimal(const fs::path& path, const std::string& non_index_axes = kNonIndexAxes,
                   const std::string& kind = kColumns) {
  struct Row {
    int64_t index;
    double v[6];
  };
  const double nan = std::nan("");
  const Row rows[3] = {{10, {1.5, 2.5, 0.9, 10, 20, 0.8}},
                       {11, {3.0, 4.0, 0.7, nan, nan, 0.05}},
                       {12, {5.25, 6.75, 0.99, 30, 40, 0.6}}};
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  const hid_t g = H5Gcreate2(f, "df_with_missing", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  put_string_attr(g, "pandas_type", "frame_table");
  put_string_attr(g, "non_index_axes", non_index_axes);
  const hsize_t six[1] = {6};
  const hid_t arr = H5Tarray_create2(H5T_IEEE_F64LE, 1, six);
  const hid_t ct = H5Tcreate(H5T_COMPOUND, sizeof(Row));
  H5Tinsert(ct, "index", HOFFSET(Row, index), H5T_STD_I64LE);
  H5Tinsert(ct, "values_block_0", HOFFSET(Row, v), arr);
  const hsize_t n[1] = {3};
  const hid_t sp = H5Screate_simple(1, n, nullptr);
  const hid_t d = H5Dcreate2(g, "table", ct, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Dwrite(d, ct, H5S_ALL, H5S_ALL, H5P_DEFAULT, rows);
  put_string_attr(d, "values_block_0_kind", kind);
  H5Dclose(d), H5Sclose(sp), H5Tclose(ct), H5Tclose(arr), H5Gclose(g), H5Fclose(f);
}

TEST(DlcH5, HandWrittenMinimalTableReadsToItsValues) {
  const auto dir = temp_dir("dlc-h5-min");
  const auto path = dir / "min.h5";
  write_minimal(path);
  Warnings w;
  const Track2D t = read_track2d(path, {}, &w);
  EXPECT_TRUE(w.empty());
  ASSERT_EQ(t.points, (std::vector<std::string>{"nose", "tail"}));
  ASSERT_EQ(t.num_frames, 3);
  EXPECT_EQ(t.frame_names, (std::vector<std::string>{"10", "11", "12"}));
  EXPECT_EQ(t.fps, 0.0);  // the file states no rate
  EXPECT_FLOAT_EQ(t.at(0, 0)[0], 1.5f);
  EXPECT_FLOAT_EQ(t.at(2, 0)[1], 6.75f);
  EXPECT_FLOAT_EQ(t.at(2, 1)[0], 30.0f);
  EXPECT_FALSE(t.present(1, 1));
  ASSERT_EQ(t.likelihood.size(), 6u);
  EXPECT_FLOAT_EQ(t.likelihood[1], 0.8f);
  Read2DOptions o;
  o.likelihood_threshold = 0.65;
  const Track2D th = read_track2d(path, o);
  EXPECT_TRUE(th.present(0, 0));
  EXPECT_FALSE(th.present(2, 1));  // likelihood 0.6
  // The column order comes from the block's own labels: reversed labels swap the points' data.
  const std::string reversed =
      "(lp0\n(Vme\nVtail\nVx\ntp1\na(Vme\nVtail\nVy\nta(Vme\nVtail\nVlikelihood\nta(Vme\nVnose\nVx\nta"
      "(Vme\nVnose\nVy\nta(Vme\nVnose\nVlikelihood\nta.";
  write_minimal(dir / "rev.h5", kNonIndexAxes, reversed);
  const Track2D r = read_track2d(dir / "rev.h5");
  EXPECT_FLOAT_EQ(r.at(0, 0)[0], 10.0f);  // nose now holds what was written first
  EXPECT_FLOAT_EQ(r.at(0, 1)[0], 1.5f);
}

TEST(DlcH5, DamagedPicklesAndTruncatedFilesGiveAFormatError) {
  const auto dir = temp_dir("dlc-h5-bad");
  const std::string good = kNonIndexAxes;
  int errors = 0, read = 0;
  // Every prefix of the column pickle, and every byte replaced by a few others.
  std::vector<std::string> variants;
  for (size_t n = 0; n + 1 < good.size(); n += 3) variants.push_back(good.substr(0, n));
  for (size_t i = 0; i < good.size(); i += 2)
    for (char c : {'(', 't', 'a', 'g', '.', 'c', 'V', '\x80', '9'}) {
      std::string s = good;
      s[i] = c;
      variants.push_back(s);
    }
  for (size_t k = 0; k < variants.size(); ++k) {
    const auto p = dir / ("v" + std::to_string(k) + ".h5");
    write_minimal(p, variants[k].empty() ? std::string(" ") : variants[k]);
    try {
      read_track2d(p);
      ++read;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
      ++errors;
    } catch (const InvalidArgument&) {
      ++errors;
    }
    fs::remove(p);
  }
  EXPECT_GT(errors, static_cast<int>(variants.size()) / 2);
  // Truncated files: HDF5 refuses them, we say so in one line.
  write_minimal(dir / "full.h5");
  std::ifstream in(dir / "full.h5", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (size_t n : {size_t{0}, size_t{8}, size_t{100}, bytes.size() / 2, bytes.size() - 1}) {
    const auto p = dir / ("cut" + std::to_string(n) + ".h5");
    std::ofstream(p, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(n));
    try {
      read_dlc_h5(p);
      ADD_FAILURE() << "a file cut to " << n << " of " << bytes.size() << " bytes was read";
    } catch (const FormatError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.find('\n'), std::string::npos);
      EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
    }
  }
}

}  // namespace
}  // namespace quadmotion::io
