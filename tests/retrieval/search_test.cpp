// `quadmotion search pose|motion` end to end on a small database written through the
// Database API: JSON keys and values, frame numbers with --fps, exclusions and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>

#include "quadmotion/database.hpp"
#include "test_support.hpp"

using quadmotion::Motion;
using quadmotion::testing::run_cli;

namespace {

// A horse facing +X whose fore hooves swing with `hz` strides per second; 120 frames at 60 Hz.
Motion horse(const std::string& name, const std::string& label, double hz, double phase) {
  Motion m(120, {"Head", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"}, 60.0);
  m.meta.name = name;
  m.meta.label = label;
  m.meta.subject = "H1";
  m.meta.session = "S1";
  for (int64_t f = 0; f < m.num_frames; ++f) {
    const double t = f / 60.0, w = 2 * std::numbers::pi * hz * t + phase;
    const double pts[7][3] = {{600, 0, 1600 + 30 * std::sin(2 * w)},
                              {0, 0, 1500},
                              {-1000, 0, 1450},
                              {300 * std::sin(w), 150, 20 + 60 * std::max(0.0, std::cos(w))},
                              {-300 * std::sin(w), -150, 20 + 60 * std::max(0.0, -std::cos(w))},
                              {-1000 + 250 * std::sin(w + 1), 150, 20},
                              {-1000 - 250 * std::sin(w + 1), -150, 20}};
    for (int k = 0; k < 7; ++k)
      for (int a = 0; a < 3; ++a) m.at(f, k)[a] = static_cast<float>(pts[k][a]);
  }
  return m;
}

class SearchCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = quadmotion::testing::temp_dir("search-cli");
    db_ = (dir_ / "small.qmdb").string();
    auto db = quadmotion::Database::create(db_);
    db.add_trial(horse("walkA", "walk", 1.0, 0.0), "horse-vhdc");
    db.add_trial(horse("walkB", "walk", 1.05, 0.4), "horse-vhdc");
    db.add_trial(horse("trotA", "trot", 2.0, 0.0), "horse-vhdc");
    Motion gappy = horse("gappy", "walk", 1.0, 1.0);
    for (int a = 0; a < 3; ++a) gappy.at(10, 3)[a] = quadmotion::kMissing;
    db.add_trial(gappy, "horse-vhdc");
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir_); }
  static nlohmann::json json_of(const std::string& args) {
    const auto r = run_cli(args);
    EXPECT_EQ(r.exit_code, 0) << args << "\n" << r.err;
    return nlohmann::json::parse(r.out);
  }
  static void expect_one_line_error(const std::string& args, const std::string& needle) {
    const auto r = run_cli(args);
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_TRUE(r.out.empty()) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << args << ": " << r.err;
  }
  static inline std::filesystem::path dir_;
  static inline std::string db_;
};

}  // namespace

TEST_F(SearchCli, PoseNeighboursJson) {
  const auto j = json_of("search pose " + db_ + " --query walkA:30 --k 5 --json");
  ASSERT_EQ(j["neighbours"].size(), 5u);
  EXPECT_EQ(j["neighbours"][0]["trial"], "walkA");
  EXPECT_EQ(j["neighbours"][0]["frame"], 30);
  EXPECT_EQ(j["neighbours"][0]["distance"], 0.0);
  EXPECT_GE(j["neighbours"][0]["trial_id"].get<int64_t>(), 1);
  // Pos features depend on the stride phase only: walkA frame 90 and the trot (twice the
  // stride frequency) at frames 15, 45, 75, 105 are the same pose, up to float rounding.
  for (size_t i = 1; i < 5; ++i) {
    const auto& n = j["neighbours"][i];
    const bool same_phase = (n["trial"] == "walkA" && n["frame"] == 90) ||
                            (n["trial"] == "trotA" && n["frame"].get<int>() % 30 == 15);
    EXPECT_TRUE(same_phase) << n.dump();
    EXPECT_NEAR(n["distance"].get<double>(), 0.0, 0.05);
  }
  for (size_t i = 1; i < 5; ++i)
    EXPECT_LE(j["neighbours"][i - 1]["distance"].get<double>(), j["neighbours"][i]["distance"].get<double>());
  const auto r = run_cli("search pose " + db_ + " --query walkA:30 --k 3");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("walkA"), std::string::npos);
  EXPECT_NE(r.out.find("distance"), std::string::npos);
}

TEST_F(SearchCli, PoseExclusionLeavesOutTheQuerysTrialOrSession) {
  auto j = json_of("search pose " + db_ + " --query walkA:30 --k 5 --exclude same-trial --json");
  EXPECT_EQ(j["exclude"], "same-trial");
  ASSERT_EQ(j["neighbours"].size(), 5u);
  for (const auto& n : j["neighbours"]) EXPECT_NE(n["trial"], "walkA") << n.dump();
  // The same phase of the trot (twice the stride frequency) is still found, at distance ~0.
  EXPECT_EQ(j["neighbours"][0]["trial"], "trotA");
  EXPECT_NEAR(j["neighbours"][0]["distance"].get<double>(), 0.0, 0.05);
  // Every trial is in session S1: nothing is left to find.
  j = json_of("search pose " + db_ + " --query walkA:30 --k 5 --exclude same-session --json");
  EXPECT_TRUE(j["neighbours"].empty()) << j.dump();
  expect_one_line_error("search pose " + db_ + " --query walkA:30 --exclude sometimes", "sometimes");
}

TEST_F(SearchCli, MotionMatchesJsonAndExclusion) {
  auto j = json_of("search motion " + db_ + " --query walkA:20-49 --k 64 --top 5 --json");
  ASSERT_FALSE(j["matches"].empty());
  EXPECT_EQ(j["matches"][0]["trial"], "walkA");
  EXPECT_EQ(j["matches"][0]["start"], 20);
  EXPECT_EQ(j["matches"][0]["end"], 49);
  EXPECT_EQ(j["matches"][0]["cost"], 0.0);
  EXPECT_EQ(j["query"]["frames"], 30);
  for (size_t i = 1; i < j["matches"].size(); ++i)
    EXPECT_LE(j["matches"][i - 1]["cost"].get<double>(), j["matches"][i]["cost"].get<double>());
  j = json_of("search motion " + db_ + " --query walkA:20-49 --k 64 --top 5 --exclude same-trial --json");
  ASSERT_FALSE(j["matches"].empty());
  for (const auto& m : j["matches"]) EXPECT_NE(m["trial"], "walkA");
  // The nearest other walk beats the trot at twice the stride frequency.
  EXPECT_NE(j["matches"][0]["trial"], "trotA");
  j = json_of("search motion " + db_ + " --query walkA:20-49 --exclude same-session --json");
  EXPECT_TRUE(j["matches"].empty());  // every trial is in session S1 of H1
}

TEST_F(SearchCli, MotionMergesNearDuplicatesAndSaysHowMany) {
  // Without a top every full path is a match or merged into one; the JSON counts both.
  auto count = [](const nlohmann::json& j) {
    int64_t sum = 0, adjacent = 0;
    for (const auto& m : j["matches"]) {
      sum += m["merged"].get<int64_t>();
      adjacent += m["merged_adjacent"].get<int64_t>();
      EXPECT_LE(m["merged_adjacent"].get<int64_t>(), m["merged"].get<int64_t>());
    }
    EXPECT_EQ(sum, j["merged"].get<int64_t>());
    EXPECT_EQ(j["full_paths"].get<int64_t>(), static_cast<int64_t>(j["matches"].size()) + sum);
    return adjacent;
  };
  const auto wide =
      json_of("search motion " + db_ + " --query walkA:20-49 --k 64 --top 0 --merge-gap 10 --json");
  const auto tight =
      json_of("search motion " + db_ + " --query walkA:20-49 --k 64 --top 0 --merge-gap -1 --json");
  EXPECT_EQ(wide["merge_gap"], 10);
  EXPECT_EQ(tight["merge_gap"], -1);
  EXPECT_EQ(count(tight), 0);  // -1 merges overlapping paths only
  count(wide);
  EXPECT_EQ(wide["full_paths"], tight["full_paths"]);
  EXPECT_LE(wide["matches"].size(), tight["matches"].size());
  // Kept matches of one trial are more than the gap apart (frames at the 60 Hz search rate).
  for (const auto& a : wide["matches"])
    for (const auto& b : wide["matches"])
      if (&a != &b && a["trial"] == b["trial"]) {
        EXPECT_TRUE(a["start"].get<int64_t>() > b["end"].get<int64_t>() + 11 ||
                    b["start"].get<int64_t>() > a["end"].get<int64_t>() + 11)
            << a.dump() << " " << b.dump();
      }
  const auto r = run_cli("search motion " + db_ + " --query walkA:20-49 --k 64");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("merged into the matches: overlapping or within 3 frames"), std::string::npos)
      << r.out;
  expect_one_line_error("search motion " + db_ + " --query walkA:20-49 --merge-gap -2",
                        "merge_gap must be >= -1");
}

TEST_F(SearchCli, FrameNumbersStayInTheDatabaseRateWithFps) {
  // At 30 Hz the 60 Hz frames 20..50 are feature frames 10..25; the match maps back.
  const auto j = json_of("search motion " + db_ + " --query walkA:20-50 --fps 30 --k 64 --json");
  ASSERT_FALSE(j["matches"].empty());
  EXPECT_EQ(j["query"]["frames"], 16);
  EXPECT_EQ(j["matches"][0]["trial"], "walkA");
  EXPECT_EQ(j["matches"][0]["start"], 20);
  EXPECT_EQ(j["matches"][0]["end"], 50);
  EXPECT_NEAR(j["matches"][0]["cost"].get<double>(), 0.0, 1e-6);
  const auto p = json_of("search pose " + db_ + " --query walkB:41 --fps 30 --k 1 --features vel --json");
  EXPECT_EQ(p["neighbours"][0]["trial"], "walkB");
  EXPECT_EQ(p["neighbours"][0]["frame"], 42);  // feature frame round(41 / 2) = 21 -> 42
}

TEST_F(SearchCli, BadInputIsOneLineAndNonZero) {
  expect_one_line_error("search pose " + db_ + " --query nosuch:3", "unknown trial");
  expect_one_line_error("search pose " + db_ + " --query walkA:500", "out of range");
  expect_one_line_error("search pose " + db_ + " --query gappy:10", "missing feature markers");
  expect_one_line_error("search motion " + db_ + " --query gappy:0-20", "missing feature markers");
  expect_one_line_error("search pose " + db_ + " --query walkA:3 --k 0", "k must be >= 1");
  expect_one_line_error("search motion " + db_ + " --query walkA:30-20", "ends before it starts");
  expect_one_line_error("search motion " + db_ + " --query walkA:1-5 --features speed",
                        "pos, vel, acc or posvel");
  expect_one_line_error("search motion " + db_ + " --query walkA:1-5 --exclude horse", "same-trial");
  expect_one_line_error("search pose " + dir_.string() + "/missing.qmdb --query walkA:3", "missing.qmdb");
}
