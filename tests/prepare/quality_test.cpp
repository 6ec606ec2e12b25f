#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "prepare_test_support.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"

namespace quadmotion::prepare {
namespace {

const MarkerSet& vhdc_set() { return builtin_markerset("horse-vhdc"); }

void swap_labels(Motion& m, const std::string& a, const std::string& b, int64_t first, int64_t last) {
  fix_swaps(m, {{a, b, first, last, 1.0}});
}

bool same_bytes(const Motion& a, const Motion& b) {
  return a.xyz.size() == b.xyz.size() &&
         std::memcmp(a.xyz.data(), b.xyz.data(), a.xyz.size() * sizeof(float)) == 0;
}

// The swapped trial of the shared data: the fore hoof labels HFL/HFR are exchanged over the
// whole of Horse1_M2_trot2 (HFL is on the right of the body in all 1200 frames).
constexpr const char* kSwappedTrial = "Horse1_M2_trot2";

TEST(RealData, VhdcSwapIsFoundAndNothingElse) {
  int checked = 0;
  for (const auto& trial : testing::vhdc_trials()) {
    QM_SHARED_OR_SKIP(path, testing::vhdc_rel(trial));
    Motion m = testing::read_vhdc(path);
    auto r = check_quality(m, vhdc_set());
    EXPECT_EQ(r.trial, trial + "_kinematics");
    EXPECT_TRUE(r.gaps.markers.empty()) << trial;
    EXPECT_TRUE(r.spikes.empty()) << trial << ": first spike "
                                  << (r.spikes.empty() ? "" : r.spikes[0].marker);
    if (trial == kSwappedTrial) {
      ASSERT_EQ(r.swaps.size(), 1u);
      EXPECT_EQ(r.swaps[0].marker_a, "HFL");
      EXPECT_EQ(r.swaps[0].marker_b, "HFR");
      EXPECT_EQ(r.swaps[0].first_frame, 0);
      EXPECT_EQ(r.swaps[0].last_frame, 1199);
      EXPECT_DOUBLE_EQ(r.swaps[0].confidence, 1.0);
    } else {
      EXPECT_TRUE(r.swaps.empty()) << trial << ": " << r.to_json();
    }
    // Withers-sacrum is nearly rigid (sd 3.5-6.2 mm over the 12 trials); head-withers moves
    // with the neck (sd 15-43 mm).
    ASSERT_EQ(r.rigid.size(), 2u);
    EXPECT_EQ(r.rigid[0].marker_a, "Head");
    EXPECT_EQ(r.rigid[0].marker_b, "Withers");
    EXPECT_EQ(r.rigid[1].marker_a, "Withers");
    EXPECT_EQ(r.rigid[1].marker_b, "Sacrum");
    EXPECT_GT(r.rigid[1].mean_mm, 735.0) << trial;
    EXPECT_LT(r.rigid[1].mean_mm, 760.0) << trial;
    EXPECT_LT(r.rigid[1].sd_mm, 7.0) << trial;
    EXPECT_GT(r.rigid[1].sd_mm, 3.0) << trial;
    EXPECT_LT(r.rigid[1].max_mm - r.rigid[1].min_mm, 30.0) << trial;
    EXPECT_GT(r.rigid[0].mean_mm, 1090.0) << trial;
    EXPECT_LT(r.rigid[0].mean_mm, 1240.0) << trial;
    EXPECT_GT(r.rigid[0].sd_mm, 14.0) << trial;
    EXPECT_LT(r.rigid[0].sd_mm, 45.0) << trial;
    ++checked;
  }
  EXPECT_EQ(checked, 12);
}

TEST(RealData, FixingTheVhdcSwapMakesTheTrialClean) {
  QM_SHARED_OR_SKIP(path, testing::vhdc_rel(kSwappedTrial));
  Motion m = testing::read_vhdc(path);
  const Motion original = m;
  auto r = check_quality(m, vhdc_set());
  ASSERT_EQ(r.swaps.size(), 1u);
  fix_swaps(m, r.swaps);
  auto after = check_quality(m, vhdc_set());
  EXPECT_TRUE(after.swaps.empty()) << after.to_json();
  EXPECT_TRUE(after.spikes.empty());
  // The labels changed, nothing else: HFL now holds what HFR held.
  const int hfl = m.marker_index("HFL"), hfr = m.marker_index("HFR"), head = m.marker_index("Head");
  for (int64_t f : {0, 600, 1199}) {
    EXPECT_EQ(m.at(f, hfl)[1], original.at(f, hfr)[1]);
    EXPECT_EQ(m.at(f, hfr)[0], original.at(f, hfl)[0]);
    EXPECT_EQ(m.at(f, head)[2], original.at(f, head)[2]);
  }
  fix_swaps(m, r.swaps);
  EXPECT_TRUE(same_bytes(m, original));
}

TEST(RealData, InjectedSwapsAreFoundWithTheirFramesAndFixedBack) {
  struct Case {
    const char* trial;
    const char* a;
    const char* b;
    int64_t first, last;
  };
  for (const Case& c :
       {Case{"Horse1_M2_walk1", "HHL", "HHR", 300, 599}, Case{"Horse1_M2_walk2", "HFL", "HFR", 0, 239},
        Case{"Horse1_M1_walk3", "HFL", "HFR", 420, 599}, Case{"Horse1_M1_trot1", "HHL", "HHR", 100, 130},
        Case{"Horse1_M2_trot3", "HFL", "HFR", 517, 1046}}) {
    QM_SHARED_OR_SKIP(path, testing::vhdc_rel(c.trial));
    const Motion clean = testing::read_vhdc(path);
    Motion m = clean;
    swap_labels(m, c.a, c.b, c.first, c.last);
    auto r = check_quality(m, vhdc_set());
    ASSERT_EQ(r.swaps.size(), 1u) << c.trial << ": " << r.to_json();
    EXPECT_EQ(r.swaps[0].marker_a, c.a);
    EXPECT_EQ(r.swaps[0].marker_b, c.b);
    EXPECT_EQ(r.swaps[0].first_frame, c.first) << c.trial;
    EXPECT_EQ(r.swaps[0].last_frame, c.last) << c.trial;
    EXPECT_GT(r.swaps[0].confidence, 0.99);
    fix_swaps(m, r.swaps);
    EXPECT_TRUE(same_bytes(m, clean)) << c.trial;
    EXPECT_TRUE(check_quality(m, vhdc_set()).swaps.empty());
  }
}

TEST(RealData, SwapAfterADropoutStartsAtTheGap) {
  // Capture software often relabels markers when they come back after a dropout: both hind
  // hoof markers vanish for frames 495-499 and return exchanged.
  QM_SHARED_OR_SKIP(path, testing::vhdc_rel("Horse1_M2_walk3"));
  Motion m = testing::read_vhdc(path);
  const int hhl = m.marker_index("HHL"), hhr = m.marker_index("HHR");
  swap_labels(m, "HHL", "HHR", 500, 799);
  for (int64_t f = 495; f < 500; ++f)
    for (int a = 0; a < 3; ++a) m.at(f, hhl)[a] = m.at(f, hhr)[a] = kMissing;
  auto r = check_quality(m, vhdc_set());
  ASSERT_EQ(r.swaps.size(), 1u) << r.to_json();
  EXPECT_EQ(r.swaps[0].first_frame, 500);
  EXPECT_EQ(r.swaps[0].last_frame, 799);
  // The dropout is reported as a gap of both markers.
  ASSERT_EQ(r.gaps.markers.size(), 2u);
  EXPECT_EQ(r.gaps.markers[0].marker, "HHL");
  EXPECT_EQ(r.gaps.markers[0].left, 1);
  EXPECT_EQ(r.gaps.markers[0].frames_left, 5);
  EXPECT_EQ(r.gaps.markers[0].longest_left, 5);
}

// A horse14 motion built from a VHDC trial: HeadL/HeadR 80 mm either side of the head
// (across the body), six neck markers evenly from the head to the withers.
Motion horse14_from(const Motion& v) {
  Motion m(v.num_frames,
           {"HeadL", "HeadR", "Neck1", "Neck2", "Neck3", "Neck4", "Neck5", "Neck6", "Withers", "Sacrum",
            "HFL", "HFR", "HHL", "HHR"},
           v.fps);
  m.meta = v.meta;
  for (int64_t f = 0; f < v.num_frames; ++f) {
    const float* head = v.at(f, v.marker_index("Head"));
    const float* w = v.at(f, v.marker_index("Withers"));
    const float* s = v.at(f, v.marker_index("Sacrum"));
    const double dx = w[0] - s[0], dy = w[1] - s[1], h = std::hypot(dx, dy);
    const double ly[2] = {-dy / h, dx / h};
    for (int a = 0; a < 3; ++a) {
      const double side = a < 2 ? 80.0 * ly[a] : 0.0;
      m.at(f, 0)[a] = static_cast<float>(head[a] + side);
      m.at(f, 1)[a] = static_cast<float>(head[a] - side);
      for (int k = 1; k <= 6; ++k)
        m.at(f, 1 + k)[a] = static_cast<float>(head[a] + (w[a] - head[a]) * k / 7.0);
    }
    for (const char* name : {"Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"})
      std::memcpy(m.at(f, m.marker_index(name)), v.at(f, v.marker_index(name)), 3 * sizeof(float));
  }
  return m;
}

TEST(RealData, Horse14HeadPairSwap) {
  QM_SHARED_OR_SKIP(path, testing::vhdc_rel("Horse1_M2_walk1"));
  const Motion clean = horse14_from(testing::read_vhdc(path));
  const auto& set = builtin_markerset("horse14");
  auto r0 = check_quality(clean, set);
  EXPECT_TRUE(r0.swaps.empty()) << r0.to_json();
  ASSERT_EQ(r0.rigid.size(), 2u);
  EXPECT_EQ(r0.rigid[0].marker_a, "HeadL+HeadR");
  Motion m = clean;
  swap_labels(m, "HeadL", "HeadR", 100, 400);
  auto r = check_quality(m, set);
  ASSERT_EQ(r.swaps.size(), 1u) << r.to_json();
  EXPECT_EQ(r.swaps[0].marker_a, "HeadL");
  EXPECT_EQ(r.swaps[0].marker_b, "HeadR");
  EXPECT_EQ(r.swaps[0].first_frame, 100);
  EXPECT_EQ(r.swaps[0].last_frame, 400);
  fix_swaps(m, r.swaps);
  EXPECT_TRUE(same_bytes(m, clean));
}

TEST(RealData, SpikesAndGapsAreReported) {
  QM_SHARED_OR_SKIP(path, testing::vhdc_rel("Horse1_M2_walk2"));
  Motion m = testing::read_vhdc(path);
  const int w = m.marker_index("Withers"), head = m.marker_index("Head"), sacrum = m.marker_index("Sacrum");
  m.at(400, w)[2] += 60.0f;  // a one-frame outlier: 60 mm in 1/120 s and back
  for (int64_t f = 800; f < 1200; ++f) m.at(f, sacrum)[0] += 300.0f;  // a 300 mm jump that stays
  for (int64_t f = 10; f < 20; ++f)
    for (int a = 0; a < 3; ++a) m.at(f, head)[a] = kMissing;
  auto r = check_quality(m, vhdc_set());
  ASSERT_EQ(r.spikes.size(), 2u) << r.to_json();
  EXPECT_EQ(r.spikes[0].marker, "Withers");
  EXPECT_EQ(r.spikes[0].frame, 400);
  EXPECT_NEAR(r.spikes[0].jump_mm, 60.0, 3.0);
  EXPECT_EQ(r.spikes[1].marker, "Sacrum");
  EXPECT_EQ(r.spikes[1].frame, 800);
  EXPECT_NEAR(r.spikes[1].jump_mm, 300.0, 5.0);
  ASSERT_EQ(r.gaps.markers.size(), 1u);
  EXPECT_EQ(r.gaps.markers[0].marker, "Head");
  EXPECT_EQ(r.gaps.markers[0].frames_left, 10);
  EXPECT_TRUE(r.swaps.empty());

  // JSON keys as documented in docs/prepare.md.
  auto j = nlohmann::json::parse(r.to_json());
  EXPECT_EQ(j["trial"], "Horse1_M2_walk2_kinematics");
  EXPECT_EQ(j["clean"], false);
  EXPECT_EQ(j["gaps"][0]["marker"], "Head");
  EXPECT_EQ(j["gaps"][0]["left"], 1);
  EXPECT_EQ(j["gaps"][0]["frames_left"], 10);
  EXPECT_EQ(j["gaps"][0]["longest_left"], 10);
  EXPECT_EQ(j["gaps"][0]["filled"], 0);
  EXPECT_EQ(j["spikes"][1]["frame"], 800);
  EXPECT_EQ(j["spikes"][1]["marker"], "Sacrum");
  EXPECT_TRUE(j["spikes"][1]["jump_mm"].is_number());
  EXPECT_EQ(j["rigid"][1]["marker_a"], "Withers");
  for (const char* key : {"mean_mm", "sd_mm", "min_mm", "max_mm"})
    EXPECT_TRUE(j["rigid"][1][key].is_number()) << key;
  EXPECT_TRUE(j["swaps"].is_array());
  EXPECT_EQ(j["swaps"].size(), 0u);
}

TEST(Quality, JsonOfASwapAndOfACleanTrial) {
  QualityReport r;
  r.trial = "t";
  r.swaps.push_back({"HFL", "HFR", 3, 9, 0.75});
  r.rigid.push_back({"A", "B", std::nan(""), 0, 0, 0});
  auto j = nlohmann::json::parse(r.to_json());
  EXPECT_EQ(j["clean"], false);
  EXPECT_EQ(j["swaps"][0]["marker_a"], "HFL");
  EXPECT_EQ(j["swaps"][0]["marker_b"], "HFR");
  EXPECT_EQ(j["swaps"][0]["first_frame"], 3);
  EXPECT_EQ(j["swaps"][0]["last_frame"], 9);
  EXPECT_DOUBLE_EQ(j["swaps"][0]["confidence"].get<double>(), 0.75);
  EXPECT_TRUE(j["rigid"][0]["mean_mm"].is_null());  // no frame with both markers
  QualityReport clean;
  EXPECT_EQ(nlohmann::json::parse(clean.to_json())["clean"], true);
}

TEST(Quality, FixSwapsRejectsBadEventsAndLeavesTheMotion) {
  Motion m(10, {"A", "B"}, 60.0);
  for (size_t i = 0; i < m.xyz.size(); ++i) m.xyz[i] = static_cast<float>(i);
  const Motion orig = m;
  EXPECT_THROW(fix_swaps(m, {{"A", "B", 0, 3, 1}, {"A", "C", 0, 3, 1}}), InvalidArgument);
  EXPECT_THROW(fix_swaps(m, {{"A", "B", 5, 10, 1}}), InvalidArgument);
  EXPECT_THROW(fix_swaps(m, {{"A", "B", 5, 4, 1}}), InvalidArgument);
  EXPECT_TRUE(same_bytes(m, orig));
  fix_swaps(m, {{"B", "A", 2, 2, 1}});
  EXPECT_EQ(m.at(2, 0)[0], orig.at(2, 1)[0]);
  EXPECT_EQ(m.at(1, 0)[0], orig.at(1, 0)[0]);
}

TEST(Quality, MotionWithoutRolesStillGetsGapsAndSpikes) {
  Motion m(50, {"X"}, 100.0);
  for (int64_t f = 0; f < 50; ++f) m.at(f, 0)[0] = m.at(f, 0)[1] = m.at(f, 0)[2] = static_cast<float>(f);
  m.at(25, 0)[0] = kMissing;
  m.at(40, 0)[1] = 1000.0f;
  auto r = check_quality(m, vhdc_set());
  EXPECT_EQ(r.gaps.markers.size(), 1u);
  ASSERT_EQ(r.spikes.size(), 1u);
  EXPECT_EQ(r.spikes[0].frame, 40);
  EXPECT_TRUE(r.rigid.empty());
  EXPECT_TRUE(r.swaps.empty());
}

}  // namespace
}  // namespace quadmotion::prepare

namespace quadmotion::prepare {
namespace {

TEST(RealData, DogClipsHaveNoSwaps) {
  // The MANN dog crosses its paws laterally in turns and in walk (down to 26 cm mirrored in
  // dog_turn00), which must not read as label swaps: the capture has none.
  QM_SHARED_OR_SKIP(dir, "dog-mann/joints");
  const auto& set = builtin_markerset("dog-mann");
  int clips = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".txt" ||
        entry.path().filename().string().find("_joint_pos") == std::string::npos)
      continue;
    Motion m = io::read_dog_joints(entry.path());
    m.meta.name = entry.path().stem().string();
    auto r = check_quality(m, set);
    testing::report_measured(m.meta.name + " swaps", double(r.swaps.size()));
    testing::report_measured(m.meta.name + " spikes", double(r.spikes.size()));
    EXPECT_TRUE(r.swaps.empty()) << r.to_json();
    ++clips;
  }
  EXPECT_EQ(clips, 15);
}

}  // namespace
}  // namespace quadmotion::prepare

namespace quadmotion::prepare {
namespace {

TEST(Quality, OptionsAreValidated) {
  QualityOptions o;
  std::string err;
  EXPECT_TRUE(o.IsValid(&err));
  o.max_speed_mm_s = 0;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("max_speed_mm_s"), std::string::npos);
  Motion m(3, {"A"}, 60.0);
  EXPECT_THROW(check_quality(m, builtin_markerset("horse-vhdc"), o), InvalidArgument);
  o = {};
  o.min_swap_seconds = -1;
  EXPECT_FALSE(o.IsValid(&err));
}

}  // namespace
}  // namespace quadmotion::prepare
