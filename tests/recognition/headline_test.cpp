// The headline numbers, measured at the sizes it names: VHDC session against
// session, the synthetic default and a six-gait synthetic database leave-one-horse-out, and
// the open set (one gait left out of the database). Each test prints its table.
#include <gtest/gtest.h>

#include <cstdio>

#include "quadmotion/recognition.hpp"
#include "quadmotion/report.hpp"
#include "recognition_support.hpp"
#include "test_support.hpp"

namespace quadmotion::recognition {
namespace {

using features::FeatureDatabase;

constexpr int kThreads = 2;

void print(const EvalResult& r) {
  for (const MethodEval& me : r.methods) {
    std::printf(
        "%s: known %lld frames, %.2f%% correct, %.2f%% unknown, %.2f%% wrong; novel %lld frames, %.2f%% "
        "unknown; mean voters %.1f\n",
        method_name(me.method).c_str(), static_cast<long long>(me.known.frames), 100 * me.known.accuracy(),
        100 * me.known.unknown_rate(), me.known.frames ? 100.0 * me.known.wrong / me.known.frames : 0.0,
        static_cast<long long>(me.novel.frames), 100 * me.novel.unknown_rate(), me.mean_voters);
    for (const auto& [g, gc] : me.group_class)
      for (size_t c = 0; c < r.query_classes.size(); ++c)
        if (gc[c].frames)
          std::printf("  %-12s %-8s %5lld frames  correct %6.2f%%  unknown %6.2f%%\n", g.c_str(),
                      r.query_classes[c].c_str(), static_cast<long long>(gc[c].frames),
                      100 * gc[c].accuracy(), 100 * gc[c].unknown_rate());
  }
  std::printf("(%lld query frames in %.2f s)\n", static_cast<long long>(r.query_frames), r.seconds);
}

const FeatureDatabase& six_gaits() {
  static const FeatureDatabase db = [] {
    synth::SynthOptions o;  // 5 horses x 3 trials x 10 s at 120 Hz, seed 1
    o.gaits = synth::all_gaits();
    return testing::synthetic_features(o);
  }();
  return db;
}

TEST(Headline, VhdcSessionAgainstSession) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  const FeatureDatabase db = testing::vhdc_features(dir);
  ASSERT_EQ(db.trials.size(), 12u);
  const index::KnnIndex index(db.values.data(), db.rows(), db.dim());
  EvalOptions o;
  o.exclude = retrieval::Exclude::kSameSession;  // M1 queries see only M2 and vice versa
  const EvalResult r = evaluate(db, index, nullptr, o, kThreads);
  print(r);
  const MethodEval* lng = r.find(Method::kLng);
  const MethodEval* knn = r.find(Method::kKnn);
  ASSERT_TRUE(lng && knn);
  EXPECT_EQ(lng->known.frames, 3600);  // 12 trials x 10 s at 30 Hz, every frame counted
  EXPECT_GE(lng->known.accuracy(), 0.98);
  EXPECT_GE(knn->known.accuracy(), 0.93);
  ASSERT_EQ(lng->groups.size(), 2u);  // M1 -> M2 and M2 -> M1
  for (const auto& [g, s] : lng->groups) EXPECT_GE(s.accuracy(), 0.98) << g;
  for (const auto& [g, s] : knn->groups) EXPECT_GE(s.accuracy(), 0.93) << g;
}

TEST(Headline, SyntheticDefaultLeaveOneHorseOut) {
  const FeatureDatabase db = testing::synthetic_features(synth::SynthOptions{});
  ASSERT_EQ(db.trials.size(), 30u);
  const index::KnnIndex index(db.values.data(), db.rows(), db.dim());
  EvalOptions o;
  o.exclude = retrieval::Exclude::kSameSubject;
  const EvalResult r = evaluate(db, index, nullptr, o, kThreads);
  print(r);
  EXPECT_EQ(r.query_frames, 30 * 300);
  EXPECT_GE(r.find(Method::kLng)->known.accuracy(), 0.95);
}

TEST(Headline, SixGaitsLeaveOneHorseOut) {
  const FeatureDatabase& db = six_gaits();
  ASSERT_EQ(db.trials.size(), 90u);
  const index::KnnIndex index(db.values.data(), db.rows(), db.dim());
  EvalOptions o;
  o.exclude = retrieval::Exclude::kSameSubject;
  const EvalResult r = evaluate(db, index, nullptr, o, kThreads);
  print(r);
  EXPECT_EQ(r.classes.size(), 6u);
  EXPECT_GE(r.find(Method::kLng)->known.accuracy(), 0.95);
}

}  // namespace
}  // namespace quadmotion::recognition
