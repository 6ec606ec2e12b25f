// C3D reader/writer tests: round trips (with NaN gaps, > 255 markers, > 65535 frames),
// corrupted headers that must throw, and the real files of ../shared/data/c3d. Expected
// values were decoded independently from the raw bytes with a separate script (header
// words, parameter records and the first point words of the data section).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <set>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "test_support.hpp"

namespace quadmotion::io {
namespace {

namespace fs = std::filesystem;
using quadmotion::testing::temp_dir;

std::vector<std::byte> file_bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::vector<char> c((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::vector<std::byte> b(c.size());
  std::memcpy(b.data(), c.data(), c.size());
  return b;
}

Motion random_motion(int64_t frames, int markers, double fps, unsigned seed) {
  std::vector<std::string> names;
  for (int k = 0; k < markers; ++k) names.push_back("Mk" + std::to_string(k));
  Motion m(frames, names, fps);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-2000.0f, 2000.0f);
  for (auto& v : m.xyz) v = u(rng);
  // gaps: a run on marker 0 and scattered single samples
  for (int64_t f = 3; f < std::min<int64_t>(frames, 9); ++f)
    for (int a = 0; a < 3; ++a) m.at(f, 0)[a] = kMissing;
  for (int64_t f = 0; f < frames; f += 7)
    for (int a = 0; a < 3; ++a) m.at(f, static_cast<int>(f % markers))[a] = kMissing;
  return m;
}

void expect_same_motion(const Motion& a, const Motion& b) {
  ASSERT_EQ(a.num_frames, b.num_frames);
  ASSERT_EQ(a.markers, b.markers);
  EXPECT_DOUBLE_EQ(a.fps, b.fps);
  ASSERT_EQ(a.xyz.size(), b.xyz.size());
  size_t mismatches = 0;
  for (size_t i = 0; i < a.xyz.size(); ++i) {
    const bool na = std::isnan(a.xyz[i]), nb = std::isnan(b.xyz[i]);
    if (na != nb || (!na && a.xyz[i] != b.xyz[i])) ++mismatches;
  }
  EXPECT_EQ(mismatches, 0u);
}

TEST(C3dWrite, RoundTripKeepsValuesGapsNamesAndRate) {
  const auto dir = temp_dir("c3d-rt");
  Motion m = random_motion(100, 5, 120.0, 1);
  m.markers = {"Head", "Withers", "Sacrum", "HFL", "HFR"};
  const auto path = dir / "trial_01.c3d";
  write_c3d(m, path);
  Warnings w;
  const Motion r = read_c3d(path, &w);
  expect_same_motion(m, r);
  EXPECT_TRUE(w.empty()) << w.front();
  EXPECT_EQ(r.meta.name, "trial_01");
  EXPECT_EQ(r.meta.source, path.string());
  EXPECT_NEAR(r.missing_fraction(), m.missing_fraction(), 1e-12);
  EXPECT_GT(r.missing_fraction(), 0.03);

  const C3dInfo info = read_c3d_info(path);
  EXPECT_EQ(info.processor, "intel");
  EXPECT_TRUE(info.float_storage);
  EXPECT_LT(info.scale, 0.0);
  EXPECT_EQ(info.units, "mm");
  EXPECT_EQ(info.first_frame, 1);
  EXPECT_EQ(info.frames, 100);
  EXPECT_EQ(info.analog_per_frame, 0);
  fs::remove_all(dir);
}

TEST(C3dWrite, MoreThan255MarkersUseLabels2) {
  const auto dir = temp_dir("c3d-labels2");
  Motion m = random_motion(12, 300, 60.0, 2);
  const auto path = dir / "many.c3d";
  write_c3d(m, path);
  const Motion r = read_c3d(path);
  expect_same_motion(m, r);
  EXPECT_EQ(r.markers[254], "Mk254");
  EXPECT_EQ(r.markers[255], "Mk255");
  EXPECT_EQ(r.markers[299], "Mk299");
  const auto bytes = file_bytes(path);
  const std::string s(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  EXPECT_NE(s.find("LABELS2"), std::string::npos);
  fs::remove_all(dir);
}

TEST(C3dWrite, MoreThan65535FramesSurviveTheSixteenBitHeader) {
  const auto dir = temp_dir("c3d-frames");
  Motion m = random_motion(70000, 1, 250.0, 3);
  const auto path = dir / "long.c3d";
  write_c3d(m, path);
  Warnings w;
  const Motion r = read_c3d(path, &w);
  expect_same_motion(m, r);
  EXPECT_TRUE(w.empty());
  fs::remove_all(dir);
}

TEST(C3dWrite, RejectsMotionsC3dCannotHold) {
  const auto dir = temp_dir("c3d-reject");
  Motion no_markers(10, {}, 100.0);
  EXPECT_THROW(write_c3d(no_markers, dir / "a.c3d"), InvalidArgument);
  Motion no_frames(0, {"A"}, 100.0);
  EXPECT_THROW(write_c3d(no_frames, dir / "b.c3d"), InvalidArgument);
  Motion long_name(1, {std::string(300, 'x')}, 100.0);
  EXPECT_THROW(write_c3d(long_name, dir / "c.c3d"), InvalidArgument);
  EXPECT_FALSE(fs::exists(dir / "a.c3d"));
  fs::remove_all(dir);
}

// A written file as bytes, to corrupt in the tests below.
std::vector<std::byte> written(const Motion& m) {
  const auto dir = temp_dir("c3d-bytes");
  write_c3d(m, dir / "x.c3d");
  auto b = file_bytes(dir / "x.c3d");
  fs::remove_all(dir);
  return b;
}

size_t find_text(const std::vector<std::byte>& b, const std::string& t) {
  const std::string s(reinterpret_cast<const char*>(b.data()), b.size());
  return s.find(t);
}

void expect_format_error(const std::vector<std::byte>& b, const std::string& part) {
  try {
    read_c3d_bytes(b, "bad.c3d");
    ADD_FAILURE() << "no error, expected one containing '" << part << "'";
  } catch (const FormatError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("bad.c3d"), std::string::npos) << msg;
    EXPECT_NE(msg.find(part), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

TEST(C3dRead, CorruptHeadersThrowWithTheByteOffset) {
  const auto good = written(random_motion(20, 3, 100.0, 4));
  expect_format_error({}, "byte 0: expected a 512-byte C3D header, found 0 bytes");
  expect_format_error(std::vector<std::byte>(good.begin(), good.begin() + 300), "found 300 bytes");
  auto b = good;
  b[1] = std::byte{0x51};
  expect_format_error(b, "byte 1: expected the C3D key 0x50, found 0x51");
  b = good;
  b[512 + 3] = std::byte{99};
  expect_format_error(b, "byte 515: expected processor type 84 (Intel), 85 (DEC) or 86 (MIPS), found 99");
  b = good;
  b[0] = std::byte{200};
  expect_format_error(b, "byte 101888");
  b = good;
  b[16] = std::byte{0xff};
  b[17] = std::byte{0x7f};
  expect_format_error(b, "byte 16: expected a data start block within the file");
  b = good;
  std::memset(&b[20], 0, 4);                        // header rate 0 and ...
  std::memset(&b[find_text(b, "RATE") + 8], 0, 4);  // ... POINT:RATE 0 (name, offset, type, ndims)
  expect_format_error(b, "byte 20: expected a positive frame rate in POINT:RATE or the header, found 0");
  b = good;
  b[2] = b[3] = std::byte{0};  // header point count 0
  expect_format_error(b, "no point data");
}

TEST(C3dRead, TruncatedDataSectionReadsTheWholeFramesAndWarns) {
  const Motion m = random_motion(40, 4, 100.0, 5);
  auto b = written(m);
  const size_t data_start = 512 * 2;  // header block, one parameter block, then the data
  ASSERT_EQ(static_cast<unsigned>(b[16]), 3u);
  b.resize(data_start + 10 * 4 * 16 + 20);  // 10 frames and part of the 11th
  Warnings w;
  const Motion r = read_c3d_bytes(b, "cut.c3d", &w);
  ASSERT_EQ(r.num_frames, 10);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0], "cut.c3d: data section holds 10 whole frames, header promises 40; read 10");
  for (int64_t f = 0; f < 10; ++f)
    for (int k = 0; k < 4; ++k)
      for (int a = 0; a < 3; ++a) {
        const float x = m.at(f, k)[a], y = r.at(f, k)[a];
        EXPECT_TRUE((std::isnan(x) && std::isnan(y)) || x == y);
      }
  b.resize(data_start + 20);
  expect_format_error(b, "byte 1024: expected at least one whole frame of 64 bytes, found 20 bytes of data");
}

TEST(C3dRead, DuplicateAndEmptyLabelsAndUnits) {
  Motion m = random_motion(5, 3, 50.0, 6);
  m.markers = {"AA", "BB", "CC"};
  auto b = written(m);
  const size_t bb = find_text(b, "BB"), cc = find_text(b, "CC");
  b[bb] = b[bb + 1] = std::byte{'A'};
  b[cc] = b[cc + 1] = std::byte{' '};
  const size_t units = find_text(b, "UNITS") + 5 + 2 + 3;  // name, offset, type, ndims, dim
  ASSERT_EQ(static_cast<char>(b[units]), 'm');
  b[units] = std::byte{'c'};
  Warnings w;
  const Motion r = read_c3d_bytes(b, "labels.c3d", &w);
  EXPECT_EQ(r.markers, (std::vector<std::string>{"AA", "AA_2", "M3"}));
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0], "labels.c3d: 1 duplicate point labels made unique: AA -> AA_2");
  for (size_t i = 0; i < m.xyz.size(); ++i) {
    if (!std::isnan(m.xyz[i])) {
      EXPECT_FLOAT_EQ(r.xyz[i], m.xyz[i] * 10.0f);
    }
  }
  // metres: "m " (the unit is two characters long)
  b[units] = std::byte{'m'};
  b[units + 1] = std::byte{' '};
  const Motion rm = read_c3d_bytes(b, "labels.c3d");
  for (size_t i = 0; i < m.xyz.size(); ++i) {
    if (!std::isnan(m.xyz[i])) {
      EXPECT_FLOAT_EQ(rm.xyz[i], m.xyz[i] * 1000.0f);
    }
  }
}

// ---- the shared real files ---------------------------------------------------------------

fs::path c3d_root() { return quadmotion::testing::shared_path("c3d"); }

std::string rel(const fs::path& p) { return fs::relative(p, c3d_root()).generic_string(); }

TEST(C3dShared, EveryFileIsReadOrRejectedWithOneLineNamingIt) {
  QM_SHARED_OR_SKIP(root, "c3d");
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    std::string ext = e.path().extension().string();
    if (e.is_regular_file() && (ext == ".c3d" || ext == ".C3D")) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 70u);
  std::map<std::string, std::string> rejected;
  int read = 0;
  for (const auto& f : files) {
    try {
      Warnings w;
      const Motion m = read_c3d(f, &w);
      m.validate();
      EXPECT_GT(m.num_frames, 0) << f;
      EXPECT_GT(m.num_markers(), 0) << f;
      ++read;
    } catch (const FormatError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
      EXPECT_NE(msg.find(f.string()), std::string::npos) << msg;
      rejected[rel(f)] = msg.substr(msg.find(f.string()) + f.string().size());
    }
  }
  // Only files without point data (analog-only EMG recordings) and the 0-byte file fail.
  const std::map<std::string, std::string> expected = {
      {"btk-edge-cases/1123x01EMG.c3d",
       ": byte 2: no point data (the file holds 0 3D points, analog channels only)"},
      {"btk-edge-cases/Empty.c3d", ": byte 0: expected a 512-byte C3D header, found 0 bytes"},
      {"c3d-org/sample_00/Cometa Systems/EMG Data Cometa.c3d",
       ": byte 2: no point data (the file holds 0 3D points, analog channels only)"},
      {"c3d-org/sample_35/Mega Electronics Isokinetic EMG Angle Torque Sample File.c3d",
       ": byte 2: no point data (the file holds 0 3D points, analog channels only)"},
  };
  EXPECT_EQ(rejected, expected);
  EXPECT_EQ(read + static_cast<int>(rejected.size()), static_cast<int>(files.size()));
}

// Reads the files of one sample folder, all stored the same recording.
std::vector<std::pair<std::string, Motion>> read_set(const fs::path& dir,
                                                     const std::vector<std::string>& names) {
  std::vector<std::pair<std::string, Motion>> out;
  for (const auto& n : names) out.emplace_back(n, read_c3d(dir / n));
  return out;
}

// Max |a - b| over samples present in both; fails when the missing patterns differ.
double max_difference(const Motion& a, const Motion& b) {
  EXPECT_EQ(a.num_frames, b.num_frames);
  EXPECT_EQ(a.markers, b.markers);
  if (a.xyz.size() != b.xyz.size()) return INFINITY;
  double d = 0;
  size_t pattern = 0;
  for (size_t i = 0; i < a.xyz.size(); ++i) {
    if (std::isnan(a.xyz[i]) != std::isnan(b.xyz[i]))
      ++pattern;
    else if (!std::isnan(a.xyz[i]))
      d = std::max(d, static_cast<double>(std::abs(a.xyz[i] - b.xyz[i])));
  }
  EXPECT_EQ(pattern, 0u);
  return d;
}

TEST(C3dShared, Sample01SixVariantsDecodeToTheSameCoordinates) {
  QM_SHARED_OR_SKIP(dir, "c3d/c3d-org/sample_01");
  const auto set = read_set(
      dir, {"Eb015pr.c3d", "Eb015sr.c3d", "Eb015vr.c3d", "Eb015pi.c3d", "Eb015si.c3d", "Eb015vi.c3d"});
  const Motion& ref = set[0].second;
  ASSERT_EQ(ref.num_frames, 450);
  ASSERT_EQ(ref.num_markers(), 26);
  // independent decode: frame 225 (0-based), RFT1 = (231.583344, 820.916687, 37.416668)
  EXPECT_NEAR(ref.at(225, 0)[0], 231.583344, 1e-4);
  EXPECT_NEAR(ref.at(225, 0)[1], 820.916687, 1e-4);
  EXPECT_NEAR(ref.at(225, 0)[2], 37.416668, 1e-4);
  EXPECT_FALSE(ref.present(0, 3));         // residual -1 in frame 0, LFT1
  const double step = 0.0833333358168602;  // |POINT:SCALE| of the integer files
  for (size_t i = 1; i < set.size(); ++i) {
    const double d = max_difference(ref, set[i].second);
    // float files agree exactly; integer files within one scale step (here they match the
    // float values to float rounding, as the data were quantised before being stored)
    EXPECT_LE(d, i < 3 ? 0.0 : step) << set[i].first;
  }
  EXPECT_NEAR(set[4].second.at(10, 5)[0], -95.416670, 1e-3);  // MIPS int, frame 10, marker 5
  EXPECT_NEAR(set[4].second.at(10, 5)[2], 44.250001, 1e-3);
}

TEST(C3dShared, Sample02SixVariantsAgreeWithinOneScaleStep) {
  QM_SHARED_OR_SKIP(dir, "c3d/c3d-org/sample_02");
  const auto set = read_set(
      dir, {"pc_real.c3d", "sgi_real.c3d", "dec_real.c3d", "pc_int.c3d", "sgi_int.c3d", "dec_int.c3d"});
  const Motion& ref = set[0].second;
  ASSERT_EQ(ref.num_frames, 89);
  ASSERT_EQ(ref.num_markers(), 36);
  EXPECT_EQ(std::vector<std::string>(ref.markers.begin(), ref.markers.begin() + 4),
            (std::vector<std::string>{"RFT1", "RFT2", "RFT3", "RSK1"}));
  EXPECT_NEAR(ref.at(44, 0)[0], 365.536438, 1e-3);
  EXPECT_NEAR(ref.at(44, 0)[1], 918.902344, 1e-3);
  const double step = 0.28118187189102173;
  for (size_t i = 1; i < set.size(); ++i) {
    const double d = max_difference(ref, set[i].second);
    EXPECT_LE(d, i < 3 ? 0.0 : step + 1e-3) << set[i].first;
  }
  EXPECT_NEAR(set[5].second.at(44, 0)[2], 71.701377, 1e-3);  // DEC int
}

struct Expected {
  std::string file;
  int64_t frames;
  int markers;
  double fps;
  int64_t first_frame;
  std::vector<std::string> first_labels;
  std::string processor;
  bool float_storage;
  int analog_channels;
  int analog_per_frame;
};

TEST(C3dShared, FrameCountsRatesAndLabelsMatchTheParameterSection) {
  QM_SHARED_OR_SKIP(root, "c3d");
  const std::vector<Expected> cases = {
      {"c3d-org/sample_01/Eb015vi.c3d",
       450,
       26,
       50.0,
       1,
       {"RFT1", "RFT2", "RFT3", "LFT1"},
       "dec",
       false,
       16,
       64},
      {"c3d-org/sample_02/sgi_real.c3d", 89, 36, 50.0, 1, {"RFT1", "RFT2"}, "mips", true, 16, 64},
      {"c3d-org/sample_00/Vicon Motion Systems/pyCGM2 lower limb CGM24 Walking01.c3d",
       493,
       171,
       100.0,
       63,
       {"PELO", "PELA", "PELL", "PELP"},
       "intel",
       true,
       6,
       60},
      {"ezc3d/Qualisys.c3d",
       340,
       55,
       200.0,
       705,
       {"L_IAS", "L_IPS", "R_IPS", "R_IAS"},
       "intel",
       true,
       69,
       690},
      {"c3d-org/sample_17/128analogchannels.c3d",
       4038,
       10,
       160.0,
       1,
       {"*1", "*2", "*3"},
       "intel",
       true,
       128,
       128},
      {"btk-edge-cases/Res16bits.c3d", 100, 44, 100.0, 1, {"RTET", "LTET", "C7"}, "intel", true, 81, 810},
      {"c3d-org/sample_34/AlbertoREAL.c3d",
       4921,
       64,
       120.0,
       1,
       {"pHipOrigin", "pRightASI"},
       "intel",
       false,
       0,
       0},
      {"c3d-org/sample_03/gait-pig-nz.c3d",
       301,
       85,
       120.0,
       300,
       {"RKNE", "RTHI", "LTHI", "LKNE", "*5"},
       "intel",
       true,
       18,
       270},
      {"btk-edge-cases/shd01.c3d", 237, 27, 250.0, 91, {"AbcdeFghijk:RASI"}, "intel", true, 6, 24},
      {"c3d-org/sample_32/vicon_zerowire.c3d", 306, 55, 100.0, 306, {"LKNE", "LWRB"}, "intel", true, 13, 520},
      {"opensim/walking2.c3d", 1249, 44, 250.0, 1, {"RTH1", "RFHD", "RTH3"}, "intel", true, 12, 96},
      {"c3d-org/sample_33/bigparlove.c3d",
       323,
       205,
       200.0,
       1,
       {"Sacr", "Lasi", "Rasi"},
       "intel",
       true,
       30,
       150},
  };
  for (const auto& c : cases) {
    const fs::path p = root / c.file;
    SCOPED_TRACE(c.file);
    const Motion m = read_c3d(p);
    const C3dInfo info = read_c3d_info(p);
    EXPECT_EQ(m.num_frames, c.frames);
    EXPECT_EQ(m.num_markers(), c.markers);
    EXPECT_DOUBLE_EQ(m.fps, c.fps);
    EXPECT_EQ(info.first_frame, c.first_frame);
    EXPECT_EQ(info.frames, c.frames);
    EXPECT_EQ(info.processor, c.processor);
    EXPECT_EQ(info.float_storage, c.float_storage);
    EXPECT_EQ(info.analog_channels, c.analog_channels);
    EXPECT_EQ(info.analog_per_frame, c.analog_per_frame);
    ASSERT_GE(m.markers.size(), c.first_labels.size());
    for (size_t i = 0; i < c.first_labels.size(); ++i) EXPECT_EQ(m.markers[i], c.first_labels[i]);
  }
}

TEST(C3dShared, CoordinatesMatchAnIndependentDecode) {
  QM_SHARED_OR_SKIP(root, "c3d");
  struct Sample {
    std::string file;
    int64_t frame;
    int marker;
    double x, y, z;
  };
  // 0-based frame; values in mm (files in cm and m are scaled).
  const std::vector<Sample> samples = {
      {"c3d-org/sample_34/AlbertoREAL.c3d", 2460, 0, 93.207421, -65.214433, 903.773606},  // integers
      {"ezc3d/Optotrak.c3d", 28, 53, 1223.372559, 343.358978, -285.602814},               // last whole frame
      {"ezc3d/Qualisys.c3d", 0, 0, -220.122620, 306.424805, 846.336121},
      {"c3d-org/sample_17/128analogchannels.c3d", 4037, 9, 625.455444, 2783.301758,
       1317.074097},  // 128 analog
      {"c3d-org/sample_00/Advanced Realtime Tracking GmbH/arthuman-sample.c3d", 2003, 0, -294.576817,
       169.960537, 819.431763},  // cm
      {"c3d-org/sample_00/Innovative Sports Training/Gait with EMG.c3d", 67, 0, 617.233694, 91.959991,
       1343.123198},  // m
  };
  for (const auto& s : samples) {
    SCOPED_TRACE(s.file);
    const Motion m = read_c3d(root / s.file);
    ASSERT_LT(s.frame, m.num_frames);
    ASSERT_TRUE(m.present(s.frame, s.marker));
    EXPECT_NEAR(m.at(s.frame, s.marker)[0], s.x, 2e-3);
    EXPECT_NEAR(m.at(s.frame, s.marker)[1], s.y, 2e-3);
    EXPECT_NEAR(m.at(s.frame, s.marker)[2], s.z, 2e-3);
  }
}

TEST(C3dShared, KnownTraps) {
  QM_SHARED_OR_SKIP(root, "c3d");
  {  // AlbertoREAL is stored as integers (positive POINT:SCALE) despite its name
    const C3dInfo info = read_c3d_info(root / "c3d-org/sample_34/AlbertoREAL.c3d");
    EXPECT_FALSE(info.float_storage);
    EXPECT_NEAR(info.scale, 0.3076152503490448, 1e-9);
    EXPECT_EQ(info.units, "mm");
    EXPECT_NEAR(info.rate, 120.0, 0);  // header rate: the file has no POINT:RATE
  }
  {  // Optotrak promises 1149 frames and holds 29
    Warnings w;
    const Motion m = read_c3d(root / "ezc3d/Optotrak.c3d", &w);
    EXPECT_EQ(m.num_frames, 29);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_NE(w[0].find("data section holds 29 whole frames, header promises 1149; read 29"),
              std::string::npos);
    EXPECT_EQ(read_c3d_info(root / "ezc3d/Optotrak.c3d").frames_declared, 1149);
  }
  {  // one frame
    const Motion m = read_c3d(root / "btk-edge-cases/MyCube.c3d");
    EXPECT_EQ(m.num_frames, 1);
    EXPECT_EQ(m.num_markers(), 14);
    EXPECT_EQ(m.markers[0], "PBLeiden01_1");
    EXPECT_DOUBLE_EQ(m.fps, 50.0);
  }
  {  // POINT:LABELS lacks its description-length byte: labels are still read
    const Motion m = read_c3d(root / "btk-edge-cases/mocap36.c3d");
    EXPECT_EQ(m.num_frames, 1380);
    EXPECT_EQ(m.num_markers(), 36);
    EXPECT_EQ(m.markers[0], "Skeleton_Hip2");
  }
  {  // a parameter outside the parameter section
    const Motion m = read_c3d(root / "btk-edge-cases/parameterOverflow.c3d");
    EXPECT_EQ(m.num_frames, 101);
    EXPECT_EQ(m.num_markers(), 142);
    EXPECT_EQ(m.markers[0], "LFHD");
  }
  {  // header scale -1 but POINT:SCALE -0.01: float storage either way
    const Motion m = read_c3d(root / "btk-edge-cases/badParameterOffset.c3d");
    EXPECT_EQ(m.num_frames, 111);
    EXPECT_EQ(m.num_markers(), 41);
    EXPECT_EQ(m.markers[0], "Point    1");
  }
  {  // header says 11 points, POINT:USED 12: the header lays out the data
    Warnings w;
    const Motion m = read_c3d(root / "c3d-org/sample_27/kyowadengyo.c3d", &w);
    EXPECT_EQ(m.num_markers(), 11);
    EXPECT_EQ(m.num_frames, 152);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_NE(w[0].find("POINT:USED is 12 but the header (byte 2) says 11"), std::string::npos);
  }
  {  // duplicate labels (RTHI twice) made unique
    Warnings w;
    const Motion m = read_c3d(root / "c3d-org/sample_21/sample21.c3d", &w);
    EXPECT_EQ(m.markers[3], "RTHI");
    EXPECT_EQ(m.markers[4], "RTHI_2");
    ASSERT_EQ(w.size(), 1u);
    EXPECT_NE(w[0].find("4 duplicate point labels made unique"), std::string::npos);
  }
  {  // an empty group record with offset -1 ends the parameter section (sample_18)
    const Motion m = read_c3d(root / "c3d-org/sample_18/bad_parameter_section.c3d");
    EXPECT_EQ(m.num_frames, 332);
    EXPECT_EQ(m.markers[0], "P1");
    EXPECT_EQ(m.markers[44], "P45");
  }
}

}  // namespace
}  // namespace quadmotion::io
