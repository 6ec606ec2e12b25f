// Text marker formats: marker CSV on the 12 VHDC trials, the MANN dog joint text, TRC, the
// cut-short-row rule, frame-rate estimation, and round trips with NaN gaps.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "test_support.hpp"

namespace quadmotion::io {
namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void write_text(const std::filesystem::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
}

std::vector<std::string> split(const std::string& line, char d) {
  std::vector<std::string> r;
  std::string cur;
  for (char c : line) {
    if (c == d)
      r.push_back(cur), cur.clear();
    else if (c != '\r' && c != '\n')
      cur += c;
  }
  r.push_back(cur);
  return r;
}

bool has_warning(const Warnings& w, const std::string& part) {
  for (const auto& s : w)
    if (s.find(part) != std::string::npos) return true;
  return false;
}

// A FormatError from `fn` whose message holds every part.
template <class Fn>
void expect_format_error(Fn fn, const std::vector<std::string>& parts) {
  try {
    fn();
    ADD_FAILURE() << "no FormatError";
  } catch (const FormatError& e) {
    const std::string msg = e.what();
    for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << msg << "\n  wanted: " << p;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

// ---- VHDC marker CSV ---------------------------------------------------------------

TEST(MarkerCsv, VhdcTrialsRead) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  const std::vector<std::string> names = {"Head", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"};
  int files = 0;
  for (const char* session : {"M1", "M2"})
    for (const char* gait : {"walk", "trot"})
      for (int take = 1; take <= 3; ++take) {
        const auto path =
            dir / (std::string("Horse1_") + session + "_" + gait + std::to_string(take) + "_kinematics.csv");
        ASSERT_TRUE(std::filesystem::exists(path)) << path;
        Warnings w;
        const Motion m = read_marker_csv(path, {}, &w);
        const bool m1 = std::string(session) == "M1";
        EXPECT_EQ(m.num_frames, m1 ? 600 : 1200) << path;
        EXPECT_DOUBLE_EQ(m.fps, m1 ? 60.0 : 120.0) << path;
        EXPECT_EQ(m.markers, names) << path;
        EXPECT_TRUE(w.empty()) << path << ": " << (w.empty() ? "" : w[0]);
        EXPECT_EQ(m.missing_fraction(), 0.0);
        EXPECT_EQ(m.meta.name, path.stem().string());
        // First and last data rows against the raw text (values in mm, Z up already).
        const std::string text = slurp(path);
        std::vector<std::string> lines = split(text, '\n');
        while (!lines.empty() && lines.back().empty()) lines.pop_back();
        ASSERT_EQ(lines.size(), static_cast<size_t>(m.num_frames) + 1);
        for (int64_t f : {int64_t{0}, m.num_frames - 1}) {
          const auto cells = split(lines[static_cast<size_t>(f) + 1], ',');
          ASSERT_EQ(cells.size(), 23u);
          for (int k = 0; k < 21; ++k)
            EXPECT_EQ(m.at(f, k / 3)[k % 3], std::stof(cells[static_cast<size_t>(k) + 2]))
                << path << " frame " << f;
        }
        ++files;
      }
  EXPECT_EQ(files, 12);
}

TEST(MarkerCsv, FirstRowOfWalk1) {
  QM_SHARED_OR_SKIP(path, "horse-vhdc/Horse1_M1_walk1_kinematics.csv");
  const Motion m = read_marker_csv(path);
  // "1,0.000,498.09637,-159.01657,1469.75330,-672.89978,..."
  EXPECT_FLOAT_EQ(m.at(0, 0)[0], 498.09637f);
  EXPECT_FLOAT_EQ(m.at(0, 0)[1], -159.01657f);
  EXPECT_FLOAT_EQ(m.at(0, 0)[2], 1469.75330f);
  EXPECT_FLOAT_EQ(m.at(0, 1)[0], -672.89978f);
}

// ---- CSV rules on small files ------------------------------------------------------

class TextFiles : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::temp_dir("text"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path file(const std::string& name, const std::string& text) {
    auto p = dir_ / name;
    write_text(p, text);
    return p;
  }
  std::filesystem::path dir_;
};

TEST_F(TextFiles, CsvCutShortLastRowIsDroppedWithWarning) {
  const auto p = file("cut.csv", "Frame,Time,AX,AY,AZ\n1,0,1,2,3\n2,0.01,4,5,6\n3,0.02,7,8\n");
  Warnings w;
  const Motion m = read_marker_csv(p, {}, &w);
  EXPECT_EQ(m.num_frames, 2);
  EXPECT_DOUBLE_EQ(m.fps, 100.0);
  EXPECT_TRUE(has_warning(w, "line 4: last row is cut short")) << (w.empty() ? "" : w[0]);
}

TEST_F(TextFiles, CsvShortRowElsewhereIsAnError) {
  const auto p = file("short.csv", "Frame,Time,AX,AY,AZ\n1,0,1,2,3\n2,0.01,4,5\n3,0.02,7,8,9\n");
  expect_format_error([&] { read_marker_csv(p); }, {"short.csv", "line 3", "expected 5 cells, found 4"});
}

TEST_F(TextFiles, CsvNonNumberNamesLineAndColumn) {
  const auto p = file("bad.csv", "Frame,Time,AX,AY,AZ\n1,0,1,2,3\n2,0.01,4,five,6\n");
  expect_format_error([&] { read_marker_csv(p); }, {"line 3, column 4", "'AY'", "found 'five'"});
}

TEST_F(TextFiles, CsvBadHeaderNamesColumn) {
  const auto p = file("hdr.csv", "Time,AX,AY,BZ\n0,1,2,3\n");
  expect_format_error([&] { read_marker_csv(p); }, {"line 1, column 4", "expected 'AZ'"});
}

TEST_F(TextFiles, CsvWithoutTimeNeedsFps) {
  const auto p = file("notime.csv", "\"AX\",\"AY\",\"AZ\"\n1,2,3\n,,\n4,5,6\n");
  expect_format_error([&] { read_marker_csv(p); }, {"frame rate unknown", "--input-fps"});
  ReadOptions o;
  o.fps = 25;
  const Motion m = read_marker_csv(p, o);
  EXPECT_EQ(m.num_frames, 3);
  EXPECT_DOUBLE_EQ(m.fps, 25.0);
  EXPECT_FALSE(m.present(1, 0));  // empty cells are missing
  EXPECT_TRUE(m.present(2, 0));
  EXPECT_FLOAT_EQ(m.at(2, 0)[2], 6.0f);
}

TEST_F(TextFiles, RateFromMillisecondTimesSnaps) {
  // 120 Hz with times rounded to milliseconds: one-row steps alternate 8 and 9 ms.
  std::string text = "Frame,Time,AX,AY,AZ\n";
  char buf[64];
  for (int f = 0; f < 240; ++f)
    std::snprintf(buf, sizeof buf, "%d,%.3f,1,2,3\n", f + 1, f / 120.0), text += buf;
  EXPECT_DOUBLE_EQ(read_marker_csv(file("ms.csv", text)).fps, 120.0);
  // 59.94 Hz (NTSC) snaps to 60000/1001, not to 60.
  text = "Time,AX,AY,AZ\n";
  for (int f = 0; f < 100; ++f)
    std::snprintf(buf, sizeof buf, "%.6f,1,2,3\n", f * 1001.0 / 60000.0), text += buf;
  EXPECT_NEAR(read_marker_csv(file("ntsc.csv", text)).fps, 60000.0 / 1001.0, 1e-9);
  // 47.3 Hz is not near a round rate and stays.
  text = "Time,AX,AY,AZ\n";
  for (int f = 0; f < 100; ++f) std::snprintf(buf, sizeof buf, "%.9f,1,2,3\n", f / 47.3), text += buf;
  EXPECT_NEAR(read_marker_csv(file("odd.csv", text)).fps, 47.3, 1e-6);
}

TEST_F(TextFiles, MarkerCsvRoundTripWithGaps) {
  Motion m(50, {"Head", "Hoof, left", "Tail"}, 120.0);
  for (int64_t f = 0; f < m.num_frames; ++f)
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) m.at(f, k)[a] = static_cast<float>(std::sin(0.1 * f + k + a) * 1234.5678);
  for (int64_t f = 10; f < 20; ++f) m.at(f, 1)[0] = m.at(f, 1)[1] = m.at(f, 1)[2] = kMissing;
  m.at(49, 2)[0] = m.at(49, 2)[1] = m.at(49, 2)[2] = kMissing;  // a gap in the last row
  const auto p = dir_ / "rt.csv";
  write_marker_csv(m, p);
  EXPECT_EQ(slurp(p).substr(0, 30), "Frame,Time,HeadX,HeadY,HeadZ,\"");
  const Motion r = read_marker_csv(p);
  EXPECT_EQ(r.markers, m.markers);
  EXPECT_DOUBLE_EQ(r.fps, 120.0);
  ASSERT_EQ(r.num_frames, m.num_frames);
  for (size_t i = 0; i < m.xyz.size(); ++i) {
    if (std::isnan(m.xyz[i]))
      EXPECT_TRUE(std::isnan(r.xyz[i])) << i;
    else
      EXPECT_EQ(r.xyz[i], m.xyz[i]) << i;
  }
}

// ---- dog joints --------------------------------------------------------------------

TEST(DogJoints, AllClipsRead) {
  QM_SHARED_OR_SKIP(dir, "dog-mann/joints");
  const std::pair<const char*, int64_t> clips[] = {
      {"pace", 39},    {"run00", 567},   {"run01", 155},   {"run02", 203},   {"run04", 1263},
      {"trot", 33},    {"turn00", 1079}, {"walk00", 593},  {"walk01", 1072}, {"walk02", 911},
      {"walk03", 548}, {"walk04", 548},  {"walk05", 1077}, {"walk06", 1348}, {"walk09", 4336}};
  for (const auto& [clip, frames] : clips) {
    Warnings w;
    const Motion m = read_dog_joints(dir / (std::string("dog_") + clip + "_joint_pos.txt"), {}, &w);
    EXPECT_EQ(m.num_frames, frames) << clip;
    EXPECT_EQ(m.num_markers(), 27);
    EXPECT_DOUBLE_EQ(m.fps, 60.0);
    // The text states no rate: the one warning says 60 is assumed and how to set another.
    ASSERT_EQ(w.size(), 1u) << clip;
    EXPECT_NE(w[0].find("60 fps assumed (the MANN capture's rate; set it with --input-fps)"),
              std::string::npos)
        << w[0];
    EXPECT_EQ(m.missing_fraction(), 0.0);
  }
}

TEST(DogJoints, NamesUnitsAndAxes) {
  QM_SHARED_OR_SKIP(path, "dog-mann/joints/dog_walk00_joint_pos.txt");
  const Motion m = read_dog_joints(path);
  EXPECT_EQ(m.markers[0], "Hips");
  EXPECT_EQ(m.markers[5], "HeadSite");
  EXPECT_EQ(m.markers[10], "LeftHandSite");
  EXPECT_EQ(m.markers[15], "RightHandSite");
  EXPECT_EQ(m.markers[19], "LeftFootSite");
  EXPECT_EQ(m.markers[23], "RightFootSite");
  EXPECT_EQ(m.markers[26], "Tail1Site");
  // Line 1 starts "0.00000, 0.08217, 0.00000, ..., 0.07684, 0.20246, 0.12540" (m, Y up):
  // Hips at 82.17 mm height; Spine1 (x, y, z) -> (x, -z, y) in mm.
  EXPECT_FLOAT_EQ(m.at(0, 0)[2], 82.17f);
  EXPECT_FLOAT_EQ(m.at(0, 2)[0], 76.84f);
  EXPECT_FLOAT_EQ(m.at(0, 2)[1], -125.40f);
  EXPECT_FLOAT_EQ(m.at(0, 2)[2], 202.46f);
  ReadOptions o;
  o.fps = 30;
  EXPECT_DOUBLE_EQ(read_dog_joints(path, o).fps, 30.0);
}

std::string dog_line(double v) {
  std::string s;
  for (int i = 0; i < 81; ++i) s += (i ? ",\t" : "") + std::to_string(v + i * 0.001);
  return s + "\n";
}

TEST_F(TextFiles, DogJointsCutShortLastLine) {
  std::string cut = dog_line(0.5);
  cut.resize(cut.size() / 2);
  Warnings w;
  const Motion m = read_dog_joints(file("cut_joint_pos.txt", dog_line(0.1) + dog_line(0.2) + cut), {}, &w);
  EXPECT_EQ(m.num_frames, 2);
  EXPECT_TRUE(has_warning(w, "line 3: last row is cut short"));
  expect_format_error(
      [&] { read_dog_joints(file("mid_joint_pos.txt", dog_line(0.1) + cut + "\n" + dog_line(0.2))); },
      {"line 2", "expected 81 numbers (27 joints x 3)"});
}

// ---- TRC ---------------------------------------------------------------------------

const char* kTrc =
    "PathFileType\t4\t(X/Y/Z)\twalk.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
    "100.00\t100.00\t3\t2\tm\t100.00\t1\t3\n"
    "Frame#\tTime\tHead\t\t\tTail\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
    "\n"
    "1\t0.00\t1.0\t2.0\t3.0\t4.0\t5.0\t6.0\n"
    "2\t0.01\t\t\t\t4.5\t5.5\t6.5\n"
    "3\t0.02\t1.2\t2.2\t3.2\t\t\t\n";

TEST_F(TextFiles, TrcReadsUnitsAndEmptyCells) {
  const Motion m = read_trc(file("walk.trc", kTrc));
  EXPECT_EQ(m.markers, (std::vector<std::string>{"Head", "Tail"}));
  EXPECT_EQ(m.num_frames, 3);
  EXPECT_DOUBLE_EQ(m.fps, 100.0);
  EXPECT_FLOAT_EQ(m.at(0, 1)[2], 6000.0f);  // metres -> mm
  EXPECT_FALSE(m.present(1, 0));
  EXPECT_FALSE(m.present(2, 1));
  EXPECT_FLOAT_EQ(m.at(2, 0)[0], 1200.0f);
  std::string cm = kTrc;
  cm.replace(cm.find("\tm\t"), 3, "\tcm\t");
  EXPECT_FLOAT_EQ(read_trc(file("cm.trc", cm)).at(0, 1)[2], 60.0f);
  std::string furlong = kTrc;
  furlong.replace(furlong.find("\tm\t"), 3, "\tft\t");
  expect_format_error([&] { read_trc(file("ft.trc", furlong)); },
                      {"line 3, column 5", "expected Units mm, cm or m"});
}

// NumFrames is checked as a count (the fuzzer's 2.6e71 was cast to int64_t: undefined).
TEST_F(TextFiles, TrcNumFramesMustBeACount) {
  for (const char* bad : {"2.55556e+71", "-3", "2.5"}) {
    std::string t = kTrc;
    const std::string values = "100.00\t100.00\t3\t";
    t.replace(t.find(values), values.size(), std::string("100.00\t100.00\t") + bad + "\t");
    expect_format_error([&] { read_trc(file("frames.trc", t)); },
                        {"line 3, column 3", "expected a frame count, found"});
  }
}

TEST_F(TextFiles, TrcShortRows) {
  std::string cut = std::string(kTrc) + "4\t0.03\t1.3\t2.3";
  Warnings w;
  EXPECT_EQ(read_trc(file("cut.trc", cut), &w).num_frames, 3);
  EXPECT_TRUE(has_warning(w, "line 10: last row is cut short"));
  std::string mid = kTrc;
  const std::string row2 = "2\t0.01\t\t\t\t4.5\t5.5\t6.5";
  mid.replace(mid.find(row2), row2.size(), "2\t0.01\t1\t2\t3\t4.5");
  expect_format_error([&] { read_trc(file("mid.trc", mid)); }, {"line 8", "expected 8 cells"});
  expect_format_error([&] { read_trc(file("nohdr.trc", "Frame#\tTime\n")); }, {"line 1", "PathFileType"});
}

TEST_F(TextFiles, TrcRoundTripWithGapsInOpenSimLayout) {
  Motion m(30, {"Head", "Withers", "HFL"}, 60.0);
  for (int64_t f = 0; f < m.num_frames; ++f)
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) m.at(f, k)[a] = static_cast<float>(f * 10.25 + k * 100 + a - 0.3333);
  for (int64_t f = 3; f < 8; ++f) m.at(f, 2)[0] = m.at(f, 2)[1] = m.at(f, 2)[2] = kMissing;
  m.at(29, 2)[0] = m.at(29, 2)[1] = m.at(29, 2)[2] = kMissing;
  const auto p = dir_ / "rt.trc";
  write_trc(m, p);
  const Motion r = read_trc(p);
  EXPECT_EQ(r.markers, m.markers);
  EXPECT_DOUBLE_EQ(r.fps, 60.0);
  ASSERT_EQ(r.num_frames, m.num_frames);
  for (size_t i = 0; i < m.xyz.size(); ++i) {
    if (std::isnan(m.xyz[i]))
      EXPECT_TRUE(std::isnan(r.xyz[i])) << i;
    else
      EXPECT_EQ(r.xyz[i], m.xyz[i]) << i;
  }
  // What OpenSim's TRCFileAdapter checks: the eight header keys in order, as many values,
  // NumMarkers + 2 labels (blank cells dropped), X1..Z3, then rows of 2 + 3 * 3 tab cells.
  const std::string text = slurp(p);
  std::vector<std::string> lines = split(text, '\n');
  EXPECT_EQ(lines[0].rfind("PathFileType\t4\t(X/Y/Z)\trt.trc", 0), 0u);
  EXPECT_EQ(
      lines[1],
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames");
  EXPECT_EQ(lines[2], "60\t60\t30\t3\tmm\t60\t1\t30");
  std::vector<std::string> labels;
  for (auto& c : split(lines[3], '\t'))
    if (!c.empty()) labels.push_back(c);
  EXPECT_EQ(labels, (std::vector<std::string>{"Frame#", "Time", "Head", "Withers", "HFL"}));
  EXPECT_EQ(lines[4], "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3");
  EXPECT_EQ(lines[5], "");
  EXPECT_EQ(split(lines[6], '\t').size(), 11u);
  EXPECT_EQ(split(lines[9], '\t')[8], "NaN");  // frame 4, HFL X
}

}  // namespace
}  // namespace quadmotion::io
