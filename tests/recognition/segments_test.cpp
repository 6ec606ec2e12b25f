// Segments from per-frame votes (HMM Viterbi + minimum duration): flicker is absorbed, real
// changes and stretches without votes are kept, the boundaries land where the votes change.
#include "quadmotion/segments.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "quadmotion/error.hpp"

namespace quadmotion::recognition {
namespace {

// `n` LNG frames voting `votes` (per class) each.
void add(std::vector<FrameResult>& frames, int n, std::vector<int32_t> votes) {
  for (int i = 0; i < n; ++i) {
    FrameResult f;
    f.frame = static_cast<int64_t>(frames.size());
    f.votes(Method::kLng).counts = votes;
    for (int32_t v : votes) f.votes(Method::kLng).voters += v;
    frames.push_back(f);
  }
}

TEST(Segments, FlickerIsAbsorbedRealChangeKept) {
  std::vector<FrameResult> frames;
  add(frames, 40, {30, 2});
  add(frames, 3, {10, 12});  // three frames lean to class 1: flicker
  add(frames, 40, {28, 3});
  add(frames, 60, {1, 40});  // a real change at frame 83
  const auto s = segment_votes(frames, Method::kLng, 2, 30.0);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].first, 0);
  EXPECT_EQ(s[0].last, 82);
  EXPECT_EQ(s[0].label, 0);
  EXPECT_EQ(s[1].first, 83);
  EXPECT_EQ(s[1].last, 142);
  EXPECT_EQ(s[1].label, 1);
  EXPECT_NEAR(s[1].confidence, 40.0 / 41.0, 1e-9);
  // The confidence is the mean vote share of the label: (40*30/32 + 3*10/22 + 40*28/31) / 83.
  EXPECT_NEAR(s[0].confidence, (40 * 30.0 / 32 + 3 * 10.0 / 22 + 40 * 28.0 / 31) / 83, 1e-9);
  const auto labels = segment_labels(s, 143);
  EXPECT_EQ(labels[41], 0);
  EXPECT_EQ(labels[83], 1);
}

TEST(Segments, NoVotesForLongIsUnknownShortGapIsBridged) {
  std::vector<FrameResult> frames;
  add(frames, 30, {20, 0});
  add(frames, 5, {0, 0});  // 1/6 s without voters: bridged
  add(frames, 30, {20, 0});
  add(frames, 45, {0, 0});  // 1.5 s without voters: unknown
  add(frames, 30, {20, 0});
  const auto s = segment_votes(frames, Method::kLng, 2, 30.0);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].label, 0);
  EXPECT_EQ(s[0].last, 64);
  EXPECT_EQ(s[1].label, -1);
  EXPECT_EQ(s[1].first, 65);
  EXPECT_EQ(s[1].last, 109);
  EXPECT_DOUBLE_EQ(s[1].confidence, 1.0);
  EXPECT_EQ(s[2].label, 0);
}

TEST(Segments, MinimumDurationMergesIntoTheBetterSupportedNeighbour) {
  std::vector<FrameResult> frames;
  add(frames, 40, {30, 0, 0});
  add(frames, 8, {0, 0, 30});  // 8 frames of class 2: shorter than 0.5 s at 30 Hz (15 frames)
  add(frames, 40, {0, 30, 0});
  SegmentOptions o;
  o.mean_segment_seconds = 0.1;  // switching is cheap, so Viterbi keeps the short run
  auto s = segment_votes(frames, Method::kLng, 3, 30.0, o);
  for (const auto& seg : s) EXPECT_GE(seg.frames(), 15) << seg.first << "-" << seg.last;
  ASSERT_EQ(s.size(), 2u);
  o.min_segment_seconds = 0;
  s = segment_votes(frames, Method::kLng, 3, 30.0, o);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[1].label, 2);
  EXPECT_EQ(s[1].first, 40);
  EXPECT_EQ(s[1].last, 47);
}

TEST(Segments, InvalidFramesCountAsWithoutVotes) {
  std::vector<FrameResult> frames;
  add(frames, 30, {10, 0});
  for (int i = 0; i < 40; ++i) {
    FrameResult f;
    f.frame = static_cast<int64_t>(frames.size());
    f.valid = false;
    frames.push_back(f);
  }
  const auto s = segment_votes(frames, Method::kLng, 2, 30.0);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[1].label, -1);
  EXPECT_EQ(s[1].first, 30);
}

TEST(Segments, JsonCsvAndValidation) {
  std::vector<FrameResult> frames;
  add(frames, 20, {5, 15});
  const std::vector<std::string> names = {"trot", "walk"};
  const auto s = segment_votes(frames, Method::kLng, 2, 30.0);
  const auto j = nlohmann::json::parse(segments_json(s, names));
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(j[0]["first"], 0);
  EXPECT_EQ(j[0]["last"], 19);
  EXPECT_EQ(j[0]["label"], "walk");
  EXPECT_DOUBLE_EQ(j[0]["confidence"].get<double>(), 0.75);
  EXPECT_EQ(segments_csv(s, names), "first,last,label,confidence\n0,19,walk,0.7500\n");
  EXPECT_TRUE(segment_votes({}, Method::kLng, 2, 30.0).empty());
  SegmentOptions bad;
  bad.unknown_empty = 1;
  EXPECT_THROW(segment_votes(frames, Method::kLng, 2, 30.0, bad), InvalidArgument);
  EXPECT_THROW(segment_votes(frames, Method::kLng, 2, 0.0), InvalidArgument);
}

}  // namespace
}  // namespace quadmotion::recognition
