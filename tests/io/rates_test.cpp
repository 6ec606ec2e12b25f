// Frame rates of inputs: the 2D track sidecar (<file>.json) written by write_dlc_csv and read
// by read_track2d, a given rate winning over the file's with a warning, a 3D file without a
// rate, and 2D tracks resampled to another rate.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/prepare.hpp"
#include "test_support.hpp"

namespace quadmotion::io {
namespace {

class Rates : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::temp_dir("rates"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path file(const std::string& name, const std::string& text) {
    auto p = dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  std::filesystem::path dir_;
};

// Two points moving along x at 10 px per frame, with likelihoods.
Track2D moving_track(int64_t frames, double fps) {
  Track2D t(frames, {"Withers", "Head"}, fps);
  t.likelihood.assign(static_cast<size_t>(frames) * 2, 0.9f);
  for (int64_t f = 0; f < frames; ++f) {
    t.at(f, 0)[0] = static_cast<float>(10 * f), t.at(f, 0)[1] = 100;
    t.at(f, 1)[0] = static_cast<float>(10 * f + 50), t.at(f, 1)[1] = 80;
  }
  return t;
}

bool contains(const Warnings& w, const std::string& a, const std::string& b = "") {
  for (const auto& s : w)
    if (s.find(a) != std::string::npos && s.find(b) != std::string::npos) return true;
  return false;
}

TEST_F(Rates, WriterKeepsTheRateInASidecarThatTheReaderTakes) {
  const auto csv = dir_ / "tracks.csv";
  TrackSidecar info;
  info.width = 640, info.height = 360, info.video = "walk.mp4", info.generator = "test";
  write_dlc_csv(moving_track(12, 15.0), csv, info);
  ASSERT_EQ(sidecar_path(csv), dir_ / "tracks.csv.json");
  ASSERT_TRUE(std::filesystem::exists(sidecar_path(csv)));
  const auto j = nlohmann::json::parse(std::ifstream(sidecar_path(csv)));
  EXPECT_EQ(j["fps"], 15.0);
  EXPECT_EQ(j["frames"], 12);
  EXPECT_EQ(j["width"], 640);
  EXPECT_EQ(j["height"], 360);
  EXPECT_EQ(j["video"], "walk.mp4");
  Warnings w;
  const Track2D t = read_track2d(csv, {}, &w);
  EXPECT_DOUBLE_EQ(t.fps, 15.0);
  EXPECT_TRUE(w.empty()) << w.front();
  // Without the sidecar the rate is unknown.
  std::filesystem::remove(sidecar_path(csv));
  EXPECT_DOUBLE_EQ(read_track2d(csv).fps, 0.0);
  // A track without a rate leaves no sidecar, and removes a stale one of that name.
  write_dlc_csv(moving_track(12, 15.0), csv);
  ASSERT_TRUE(std::filesystem::exists(sidecar_path(csv)));
  write_dlc_csv(moving_track(12, 0.0), csv);
  EXPECT_FALSE(std::filesystem::exists(sidecar_path(csv)));
}

TEST_F(Rates, GivenRateWinsWithAWarning) {
  const auto csv = dir_ / "tracks.csv";
  write_dlc_csv(moving_track(12, 15.0), csv);
  Read2DOptions o;
  o.fps = 30;
  Warnings w;
  EXPECT_DOUBLE_EQ(read_track2d(csv, o, &w).fps, 30.0);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("sidecar"), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("gives 15 fps, the given rate is 30 fps"), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("--input-fps"), std::string::npos) << w[0];
  // The same rate as the file's: no warning.
  o.fps = 15;
  w.clear();
  EXPECT_DOUBLE_EQ(read_track2d(csv, o, &w).fps, 15.0);
  EXPECT_TRUE(w.empty());
  // A generic 2D CSV with a Time column at 60 Hz.
  const auto c2 =
      file("pts.csv", "frame,time,a_x,a_y\n0,0,1,2\n1,0.016667,2,3\n2,0.033333,3,4\n3,0.05,4,5\n");
  w.clear();
  EXPECT_DOUBLE_EQ(read_track2d(c2, {}, &w).fps, 60.0);
  EXPECT_TRUE(w.empty());
  o.fps = 25;
  EXPECT_DOUBLE_EQ(read_track2d(c2, o, &w).fps, 25.0);
  EXPECT_TRUE(contains(w, "Time column gives 60 fps", "given rate is 25 fps")) << (w.empty() ? "" : w[0]);
  // Time column and sidecar disagree: the Time column wins, said so.
  TrackSidecar sidecar50;  // not {.fps = 50}: GCC 12 -Wextra warns of the fields left out
  sidecar50.fps = 50;
  write_track_sidecar(sidecar50, c2);
  w.clear();
  EXPECT_DOUBLE_EQ(read_track2d(c2, {}, &w).fps, 60.0);
  EXPECT_TRUE(contains(w, "the Time column wins", "50 fps")) << (w.empty() ? "" : w[0]);
  o.fps = -1;
  EXPECT_THROW(read_track2d(c2, o), InvalidArgument);
}

TEST_F(Rates, BadSidecarsAreRefusedWithTheirName) {
  const auto csv = dir_ / "tracks.csv";
  write_dlc_csv(moving_track(4, 0.0), csv);
  for (const char* bad : {"{\"fps\": ", "[15]", "{\"frames\": 4}", "{\"fps\": -15}", "{\"fps\": \"15\"}",
                          "{\"fps\": 15, \"width\": \"wide\"}"}) {
    file("tracks.csv.json", bad);
    try {
      read_track2d(csv);
      FAIL() << "accepted the sidecar " << bad;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find("tracks.csv.json"), std::string::npos) << e.what();
    }
  }
  file("tracks.csv.json", "{\"fps\": 15, \"frames\": 9}");
  Warnings w;
  EXPECT_DOUBLE_EQ(read_track2d(csv, {}, &w).fps, 15.0);
  EXPECT_TRUE(contains(w, "states 9 frames", "has 4")) << (w.empty() ? "" : w[0]);
}

TEST_F(Rates, MotionFilesWithAndWithoutARate) {
  const auto with_time = file("m.csv",
                              "Frame,Time,AX,AY,AZ\n0,0,1,2,3\n1,0.016667,1,2,3\n2,0.033333,1,2,3\n"
                              "3,0.05,1,2,3\n");
  Warnings w;
  EXPECT_DOUBLE_EQ(read_motion(with_time, {}, &w).fps, 60.0);
  EXPECT_TRUE(w.empty());
  ReadOptions o;
  o.fps = 120;
  EXPECT_DOUBLE_EQ(read_motion(with_time, o, &w).fps, 120.0);
  EXPECT_TRUE(contains(w, "Time column gives 60 fps", "given rate is 120 fps")) << (w.empty() ? "" : w[0]);
  const auto no_time = file("n.csv", "AX,AY,AZ\n1,2,3\n1,2,3\n");
  try {
    read_motion(no_time);
    FAIL() << "a CSV without a Time column got a rate";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("pass --input-fps"), std::string::npos) << e.what();
  }
  EXPECT_DOUBLE_EQ(read_motion(no_time, o).fps, 120.0);
  // Dog joint text states no rate: 60 assumed, with a warning that names the option.
  std::string row;
  for (int i = 0; i < 81; ++i) row += (i ? ", " : "") + std::to_string(0.01 * i);
  const auto dog = file("dog_walk_joint_pos.txt", row + "\n" + row + "\n");
  w.clear();
  ReadOptions d;
  d.format = Format::kDogJoints;
  EXPECT_DOUBLE_EQ(read_motion(dog, d, &w).fps, 60.0);
  EXPECT_TRUE(contains(w, "60 fps assumed", "--input-fps")) << (w.empty() ? "" : w[0]);
  d.fps = 30;
  w.clear();
  EXPECT_DOUBLE_EQ(read_motion(dog, d, &w).fps, 30.0);
  EXPECT_TRUE(w.empty());
}

TEST(ResampleTrack, LinearMotionAndGapsAtTwiceTheRate) {
  Track2D t = moving_track(31, 15.0);
  for (int64_t f = 10; f <= 12; ++f) t.at(f, 1)[0] = t.at(f, 1)[1] = kMissing;
  t.likelihood[20 * 2 + 0] = 0.5f;
  prepare::ResampleOptions o;
  o.target_fps = 30;
  const Track2D r = prepare::resample_track(t, o);
  ASSERT_EQ(r.num_frames, 61);
  EXPECT_DOUBLE_EQ(r.fps, 30.0);
  ASSERT_EQ(r.likelihood.size(), 61u * 2);
  for (int64_t j = 0; j < 61; ++j) {
    ASSERT_TRUE(r.present(j, 0)) << j;
    EXPECT_NEAR(r.at(j, 0)[0], 5.0 * j, 1e-3) << j;  // Catmull-Rom is exact on a line
    EXPECT_NEAR(r.at(j, 0)[1], 100.0, 1e-3);
  }
  // Head is missing at input frames 10-12 (times 0.667-0.8 s): output frames 20-24 stay missing.
  for (int64_t j = 20; j <= 24; ++j) EXPECT_FALSE(r.present(j, 1)) << j;
  EXPECT_TRUE(r.present(18, 1));
  EXPECT_TRUE(r.present(26, 1));
  EXPECT_NEAR(r.at(26, 1)[0], 5.0 * 26 + 50, 1e-3);
  EXPECT_NEAR(r.likelihood[40 * 2 + 0], 0.5f, 1e-3);  // input frame 20 is output frame 40
  EXPECT_NEAR(r.likelihood[10 * 2 + 0], 0.9f, 1e-3);
  // Downsampled to 7.5 fps: every other input frame's position.
  o.target_fps = 7.5;
  const Track2D d = prepare::resample_track(t, o);
  ASSERT_EQ(d.num_frames, 16);
  EXPECT_NEAR(d.at(5, 0)[0], 100.0, 1.0);
  t.fps = 0;
  EXPECT_THROW(prepare::resample_track(t, o), InvalidArgument);
}

}  // namespace
}  // namespace quadmotion::io
