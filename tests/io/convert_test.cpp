// Format conversion: C3D analog channels, force platforms, events, first frame and unit through
// the writer and back; io::convert between every pair of formats on the shared files (values,
// gaps, rate and first frame kept; what a target cannot hold listed); the refusals.
#include "quadmotion/convert.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "test_support.hpp"

namespace quadmotion::io {
namespace {

namespace fs = std::filesystem;
using quadmotion::testing::temp_dir;

Motion small_motion(int64_t frames, double fps) {
  Motion m(frames, {"Head", "Withers", "HFL"}, fps);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1500.0f, 1500.0f);
  for (auto& v : m.xyz) v = u(rng);
  // A gap in Withers over frames 2-5 (as far as the motion reaches: a 5-frame motion ends at 4).
  for (int64_t f = 2; f < std::min<int64_t>(6, frames); ++f)
    for (int a = 0; a < 3; ++a) m.at(f, 1)[a] = kMissing;
  return m;
}

// Same names, frames, rate, first frame and gaps; values within `tol` (0 = bit for bit).
void expect_same(const Motion& a, const Motion& b, double tol, const std::string& what) {
  ASSERT_EQ(a.markers, b.markers) << what;
  ASSERT_EQ(a.num_frames, b.num_frames) << what;
  EXPECT_NEAR(a.fps, b.fps, 1e-9 * a.fps) << what;
  EXPECT_EQ(a.first_frame, b.first_frame) << what;
  size_t pattern = 0, off = 0;
  for (size_t i = 0; i < a.xyz.size(); ++i) {
    const bool na = std::isnan(a.xyz[i]), nb = std::isnan(b.xyz[i]);
    if (na != nb)
      ++pattern;
    else if (!na && std::abs(a.xyz[i] - b.xyz[i]) > tol * std::max(1.0f, std::abs(a.xyz[i])))
      ++off;
  }
  EXPECT_EQ(pattern, 0u) << what;
  EXPECT_EQ(off, 0u) << what;
}

TEST(C3dWrite, AnalogPlatformsEventsFirstFrameAndUnitRoundTrip) {
  const auto dir = temp_dir("c3d-analog");
  Motion m = small_motion(50, 100.0);
  m.first_frame = 37;
  m.meta.length_unit = "m";
  AnalogData& a = m.analog;
  a.rate = 1000.0;  // 10 samples per frame
  a.names = {"Fx1", "Fy1", "Fz1", "EMG"};
  a.units = {"N", "N", "N", "V"};
  a.descriptions = {"force x", "force y", "force z", ""};
  a.num_samples = 500;
  a.samples.resize(500 * 4);
  for (size_t i = 0; i < a.samples.size(); ++i) a.samples[i] = static_cast<float>(std::sin(0.01 * i) * 700.0);
  a.samples[13] = kMissing;
  ForcePlatform fp;
  fp.type = 2;
  fp.channels = {1, 2, 3};
  fp.corners = {600, 400, 0, 0, 400, 0, 0, 0, 0, 600, 0, 0};
  fp.origin = {0, 0, -40};
  a.platforms.push_back(fp);
  m.events = {{"Foot Strike", "Left", "hoof lf", "Horse1", 0.41},
              {"Foot Off", "Right", "", "", 0.63},
              {"Event", "General", "late", "", 75.5}};  // over a minute: minutes 1, seconds 15.5
  const auto path = dir / "analog.c3d";
  write_c3d(m, path);
  Warnings w;
  const Motion r = read_c3d(path, &w);
  EXPECT_TRUE(w.empty()) << w.front();
  expect_same(m, r, 1e-6, "c3d in metres");
  EXPECT_EQ(r.meta.length_unit, "m");
  const C3dInfo info = read_c3d_info(path);
  EXPECT_EQ(info.units, "m");
  EXPECT_EQ(info.first_frame, 37);
  ASSERT_EQ(r.analog.names, a.names);
  EXPECT_EQ(r.analog.units, a.units);
  EXPECT_EQ(r.analog.descriptions, a.descriptions);
  EXPECT_DOUBLE_EQ(r.analog.rate, 1000.0);
  ASSERT_EQ(r.analog.num_samples, 500);
  for (size_t i = 0; i < a.samples.size(); ++i) {
    if (std::isnan(a.samples[i]))
      EXPECT_TRUE(std::isnan(r.analog.samples[i]));
    else
      ASSERT_EQ(r.analog.samples[i], a.samples[i]) << i;
  }
  ASSERT_EQ(r.analog.platforms.size(), 1u);
  EXPECT_EQ(r.analog.platforms[0].type, 2);
  EXPECT_EQ(r.analog.platforms[0].channels, fp.channels);
  for (int k = 0; k < 12; ++k) EXPECT_NEAR(r.analog.platforms[0].corners[k], fp.corners[k], 1e-3);
  EXPECT_NEAR(r.analog.platforms[0].origin[2], -40.0, 1e-3);
  ASSERT_EQ(r.events.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(r.events[i].label, m.events[i].label);
    EXPECT_EQ(r.events[i].context, m.events[i].context);
    EXPECT_EQ(r.events[i].description, m.events[i].description);
    EXPECT_EQ(r.events[i].subject, m.events[i].subject);
    EXPECT_NEAR(r.events[i].time_s, m.events[i].time_s, 1e-5);
  }
  // The event at 0.41 s is the file's frame 42 (time (n - 1) / fps), index 42 - 37 = 5.
  EXPECT_EQ(r.frame_of(r.events[0].time_s), 5);
  EXPECT_NEAR(r.time_of(5), 0.41, 1e-12);
}

TEST(C3dWrite, RefusesAnalogRateThatIsNotAMultipleAndTooManyEvents) {
  const auto dir = temp_dir("c3d-refuse");
  Motion m = small_motion(10, 100.0);
  m.analog.rate = 150.0;
  m.analog.names = {"A"};
  m.analog.num_samples = 15;
  m.analog.samples.assign(15, 0.0f);
  try {
    write_c3d(m, dir / "x.c3d");
    FAIL() << "expected InvalidArgument";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("integer multiple of the frame rate"), std::string::npos)
        << e.what();
  }
  Motion e = small_motion(10, 100.0);
  e.events.assign(256, MotionEvent{"Foot Strike", "Left", "", "", 0.01});
  EXPECT_THROW(write_c3d(e, dir / "y.c3d"), InvalidArgument);
  EXPECT_FALSE(fs::exists(dir / "x.c3d"));
}

// ---- the shared files ----------------------------------------------------------------------

TEST(C3dShared, OpenSimWalkingHasAnalogChannelsAndForcePlatformsThatConvertKeeps) {
  QM_SHARED_OR_SKIP(file, "c3d/opensim/walking2.c3d");
  const Motion m = read_c3d(file);
  // Expected values from the file's parameter section (ANALOG:USED, FORCE_PLATFORM:USED).
  EXPECT_GT(m.analog.num_channels(), 0);
  EXPECT_EQ(m.analog.platforms.size(), 2u);
  EXPECT_EQ(m.analog.num_samples, m.num_frames * static_cast<int64_t>(std::llround(m.analog.rate / m.fps)));
  const auto dir = temp_dir("convert-opensim");
  const auto out = dir / "w.c3d";
  const ConvertSummary s = convert(file, out);
  EXPECT_EQ(s.analog_channels, m.analog.num_channels());
  EXPECT_EQ(s.force_platforms, 2);
  EXPECT_TRUE(s.dropped.empty());
  const Motion r = read_c3d(out);
  expect_same(m, r, 0.0, "walking2 c3d -> c3d");
  ASSERT_EQ(r.analog.samples.size(), m.analog.samples.size());
  size_t off = 0;
  for (size_t i = 0; i < m.analog.samples.size(); ++i)
    off += !(r.analog.samples[i] == m.analog.samples[i] ||
             (std::isnan(r.analog.samples[i]) && std::isnan(m.analog.samples[i])));
  EXPECT_EQ(off, 0u);
  EXPECT_EQ(r.analog.names, m.analog.names);
  for (size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(r.analog.platforms[k].type, m.analog.platforms[k].type);
    EXPECT_EQ(r.analog.platforms[k].channels, m.analog.platforms[k].channels);
    for (int c = 0; c < 12; ++c)
      EXPECT_NEAR(r.analog.platforms[k].corners[c], m.analog.platforms[k].corners[c], 1e-3);
  }
  // TRC holds no analog data: the summary says so, and the markers are the same.
  const ConvertSummary t = convert(file, dir / "w.trc");
  ASSERT_GE(t.dropped.size(), 2u);
  EXPECT_NE(t.dropped[0].find("analog channels"), std::string::npos) << t.dropped[0];
  expect_same(m, read_trc(dir / "w.trc"), 0.0, "walking2 c3d -> trc");
}

// Every 3D source (one per format and a few C3D vendors) into every 3D target and back.
TEST(ConvertShared, Every3dSourceToEvery3dTargetKeepsValuesGapsRateAndFirstFrame) {
  QM_SHARED_OR_SKIP(root, "");
  const std::vector<std::string> sources = {
      "horse-vhdc/Horse1_M1_walk1_kinematics.csv",
      "dog-mann/joints/dog_walk00_joint_pos.txt",
      "dog-mann/bvh/D1_007_KAN01_001.bvh",
      "human-cmu-bvh/131_01.bvh",
      "c3d/opensim/walking2.c3d",
      "c3d/ezc3d/Vicon.c3d",
      "c3d/ezc3d/Qualisys.c3d",
      "c3d/c3d-org/sample_01/Eb015pi.c3d",
      "c3d/c3d-org/sample_00/Vicon Motion Systems/pyCGM2 lower limb CGM24 Walking01.c3d",
  };
  const auto dir = temp_dir("convert-pairs");
  int pairs = 0;
  for (const auto& rel : sources) {
    const fs::path src = root / rel;
    if (!fs::exists(src)) {
      ADD_FAILURE() << "missing shared file " << src;
      continue;
    }
    const Motion m = read_motion(src);
    for (const char* ext : {".c3d", ".trc", ".csv"}) {
      const fs::path out = dir / (src.stem().string() + ext);
      const ConvertSummary s = convert(src, out);
      EXPECT_EQ(s.frames, m.num_frames) << rel << ext;
      // Marker CSV states no rate: its Time column gives it back (to the precision of its text).
      const Motion r = read_motion(out);
      const bool metres = m.meta.length_unit == "m" && std::string(ext) != ".csv";
      expect_same(m, r, metres ? 1e-6 : 0.0, rel + " -> " + ext);
      ++pairs;
      // And back to C3D from the converted file: the same again.
      const fs::path back = dir / (src.stem().string() + std::string(ext).substr(1) + "_back.c3d");
      convert(out, back);
      expect_same(m, read_c3d(back), metres ? 1e-6 : 0.0, rel + " -> " + ext + " -> c3d");
    }
  }
  EXPECT_EQ(pairs, static_cast<int>(sources.size()) * 3);
}

TEST(ConvertShared, DeepLabCutCsvToDlcAnd2dCsvAndBack) {
  QM_SHARED_OR_SKIP(file, "horse-dlc/CollectedData_lyphardcross.csv");
  const Track2D t = read_track2d(file);
  const auto dir = temp_dir("convert-2d");
  for (const char* fmt : {"dlc", "csv2d"}) {
    const fs::path out = dir / (std::string(fmt) + ".csv");
    ConvertOptions o;
    o.output_format = parse_format(fmt);
    const ConvertSummary s = convert(file, out, o);
    EXPECT_EQ(s.frames, t.num_frames);
    EXPECT_EQ(s.names, 16);
    const Track2D r = read_track2d(out);
    ASSERT_EQ(r.points, t.points) << fmt;
    ASSERT_EQ(r.num_frames, t.num_frames) << fmt;
    EXPECT_EQ(r.frame_names, t.frame_names) << fmt;
    size_t diff = 0;
    for (size_t i = 0; i < t.xy.size(); ++i)
      diff += !(r.xy[i] == t.xy[i] || (std::isnan(r.xy[i]) && std::isnan(t.xy[i])));
    EXPECT_EQ(diff, 0u) << fmt;
    // back to DeepLabCut from the 2D CSV
    const fs::path back = dir / (std::string(fmt) + "_back.csv");
    ConvertOptions b;
    b.output_format = Format::kDlc;
    convert(out, back, b);
    const Track2D rb = read_track2d(back);
    EXPECT_EQ(rb.points, t.points);
    EXPECT_EQ(rb.frame_names, t.frame_names);
    diff = 0;
    for (size_t i = 0; i < t.xy.size(); ++i)
      diff += !(rb.xy[i] == t.xy[i] || (std::isnan(rb.xy[i]) && std::isnan(t.xy[i])));
    EXPECT_EQ(diff, 0u) << fmt << " -> dlc";
  }
}

TEST(Convert, RefusesReadOnlyTargetsAndCrossingBetween3dAnd2d) {
  const auto dir = temp_dir("convert-refuse");
  Motion m = small_motion(5, 50.0);
  write_marker_csv(m, dir / "m.csv");
  auto message = [&](const fs::path& out, Format f) {
    try {
      ConvertOptions o;
      o.output_format = f;
      convert(dir / "m.csv", out, o);
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(dir / "x.bvh", Format::kAuto).find("BVH is read only"), std::string::npos);
  EXPECT_NE(message(dir / "x.h5", Format::kAuto).find(".h5 is read only"), std::string::npos);
  EXPECT_NE(message(dir / "x.csv", Format::kDlc).find("3D motion"), std::string::npos);
  EXPECT_NE(message(dir / "x.xyz", Format::kAuto).find("--format"), std::string::npos);
  EXPECT_NE(message(dir / "m.csv", Format::kAuto).find("is the input file"), std::string::npos);
  // An output folder outside the current directory is not created.
  EXPECT_NE(message("/nonexistent-quadmotion-dir/x.trc", Format::kAuto).find("does not exist"),
            std::string::npos);
}

TEST(Convert, GapsStayGapsUnlessFillGapsIsGiven) {
  const auto dir = temp_dir("convert-gaps");
  Motion m = small_motion(40, 100.0);
  write_marker_csv(m, dir / "m.csv");
  convert(dir / "m.csv", dir / "kept.trc");
  EXPECT_NEAR(read_trc(dir / "kept.trc").missing_fraction(), m.missing_fraction(), 1e-12);
  ConvertOptions o;
  o.fill_gaps_seconds = 0.1;
  const ConvertSummary s = convert(dir / "m.csv", dir / "filled.trc", o);
  EXPECT_EQ(s.samples_filled, 4);
  EXPECT_EQ(read_trc(dir / "filled.trc").missing_fraction(), 0.0);
}

}  // namespace
}  // namespace quadmotion::io
