// The headline numbers, measured at the sizes it names: VHDC session against
// session, the synthetic default and a six-gait synthetic database leave-one-horse-out, and
// the open set (one gait left out of the database). Each test prints its table.
#include <gtest/gtest.h>

#include <cstdio>

#include "quadmotion/eval/recognition.hpp"
#include "quadmotion/report.hpp"
#include "recognition/recognition_support.hpp"
#include "test_support.hpp"

namespace quadmotion::eval {
namespace {

using features::FeatureDatabase;
using recognition::Method;
using recognition::method_name;

constexpr int kThreads = 2;

void print(const RecognitionEvaluation& r) {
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

// The six-gait database with velocity features (the recognition default).
const FeatureDatabase& six_gaits() {
  static const FeatureDatabase db = [] {
    synth::SynthOptions o;  // 5 horses x 3 trials x 10 s at 120 Hz, seed 1
    o.gaits = synth::all_gaits();
    return testing::synthetic_features(o, 30.0, features::FeatureSet::kVel);
  }();
  return db;
}

// Leave-one-horse-out with the default options (the gate on at 0.99), optionally with
// classes left out of the database.
RecognitionEvaluation loho(const FeatureDatabase& db, std::vector<std::string> drop = {},
                           double gate_quantile = 0.99) {
  const index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  RecognitionOptions o;
  o.exclude = quadmotion::retrieval::Exclude::kSameSubject;
  o.drop_classes = std::move(drop);
  o.recognizer.gate_quantile = gate_quantile;
  RecognitionEvaluation r = evaluate_recognition(db, index, nullptr, o, kThreads);
  print(r);
  return r;
}

// VHDC, one session as the database and the other as queries, both directions. The two
// sessions differ by a constant offset of the markers relative to the withers (M2: head
// about 100 mm lower, fore hooves 60 mm nearer, hind hooves 80 mm further back), which
// positions see and velocities do not: with F_M15vel both targets hold at k = 256, w = 10.
RecognitionEvaluation vhdc_eval(const std::filesystem::path& dir, features::FeatureSet set,
                                bool fix_swaps = true) {
  const FeatureDatabase db = testing::vhdc_features(dir, 30.0, set, fix_swaps);
  EXPECT_EQ(db.trials.size(), 12u);
  const index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  RecognitionOptions o;
  o.exclude = quadmotion::retrieval::Exclude::kSameSession;  // M1 queries see only M2 and vice versa
  RecognitionEvaluation r = evaluate_recognition(db, index, nullptr, o, kThreads);
  print(r);
  // The gate is on by default, but a query sees one session of one horse: nothing to calibrate on.
  EXPECT_TRUE(r.radius.empty());
  return r;
}

TEST(Headline, VhdcSessionAgainstSessionVelocity) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  const RecognitionEvaluation r = vhdc_eval(dir, features::FeatureSet::kVel);
  const MethodEval* lng = r.find(Method::kLng);
  const MethodEval* knn = r.find(Method::kKnn);
  ASSERT_TRUE(lng && knn);
  EXPECT_EQ(lng->known.frames, 3600);      // 12 trials x 10 s at 30 Hz, every frame counted
  EXPECT_GE(lng->known.accuracy(), 0.98);  // measured 99.03% (98.92% without the warp bound)
  EXPECT_GE(knn->known.accuracy(), 0.93);  // measured 94.81%
  ASSERT_EQ(lng->groups.size(), 2u);       // M1 -> M2 and M2 -> M1
  // Zero steps (the default) cost M2 -> M1 a third of a point (98.17% without them).
  for (const auto& [g, s] : lng->groups) EXPECT_GE(s.accuracy(), 0.975) << g;
  for (const auto& [g, s] : knn->groups) EXPECT_GE(s.accuracy(), 0.93) << g;
  EXPECT_GE(lng->known.accuracy(), knn->known.accuracy());
  // Where it falls short of the paper's "no mislabelled frame": M2 walk against M1.
  const int walk = 1;  // classes: trot, walk
  EXPECT_LT(lng->group_class.at("M2 -> M1")[walk].accuracy(), 0.98);
  EXPECT_GE(lng->group_class.at("M2 -> M1")[walk].accuracy(), 0.95);
}

TEST(Headline, VhdcSessionAgainstSessionPosition) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  const RecognitionEvaluation r = vhdc_eval(dir, features::FeatureSet::kPos);
  const MethodEval* lng = r.find(Method::kLng);
  const MethodEval* knn = r.find(Method::kKnn);
  ASSERT_TRUE(lng && knn);
  EXPECT_GE(lng->known.accuracy(), 0.98);  // measured 99.19%
  // kNN on positions misses the 93% (measured 91.42%: M2 walk against M1 walk's
  // offset poses); LNG voting removes most of those votes, as the paper says.
  EXPECT_LT(knn->known.accuracy(), 0.93);
  EXPECT_GT(lng->known.accuracy(), knn->known.accuracy() + 0.05);
}

// posvel (positions and velocities x 0.1 s side by side) is better on VHDC than either half:
// velocities do not see M2's constant marker offset, positions tell walk from trot where the
// velocities of the two look alike. It is not the default because its gate is dominated by
// the positions, where one horse lies farther from another than tölt from walk (docs).
TEST(Headline, VhdcSessionAgainstSessionPosVel) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  const RecognitionEvaluation r = vhdc_eval(dir, features::FeatureSet::kPosVel);
  const MethodEval* lng = r.find(Method::kLng);
  const MethodEval* knn = r.find(Method::kKnn);
  ASSERT_TRUE(lng && knn);
  EXPECT_EQ(lng->known.frames, 3600);
  EXPECT_GE(knn->known.accuracy(), 0.99);  // measured 99.44%
  EXPECT_GE(lng->known.accuracy(), 0.99);  // measured 99.22% (99.33% without the warp bound)
  for (const auto& [g, s] : lng->groups) EXPECT_GE(s.accuracy(), 0.98) << g;
  for (const auto& [g, s] : knn->groups) EXPECT_GE(s.accuracy(), 0.98) << g;
}

TEST(Headline, VhdcWithoutSwapRepair) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  // Horse1_M2_trot2 has LF and RF exchanged; without the import's repair its frames find
  // no connected paths in M1 (unknown rather than wrong, as LNG voting should behave).
  const RecognitionEvaluation r = vhdc_eval(dir, features::FeatureSet::kPos, /*fix_swaps=*/false);
  const MethodEval* lng = r.find(Method::kLng);
  EXPECT_LT(lng->known.accuracy(), 0.95);
  EXPECT_LT(static_cast<double>(lng->known.wrong) / lng->known.frames, 0.01);
  EXPECT_GT(lng->known.unknown_rate(), 0.05);
}

// The synthetic default (two gaits) leave-one-horse-out with the default configuration:
// velocity features and the two-sided gate, which leaves every known frame correct here (a
// pooled nearest-neighbour quantile on positions left 20% of them unknown: docs, "Decisions").
TEST(Headline, SyntheticDefaultLeaveOneHorseOut) {
  const FeatureDatabase db =
      testing::synthetic_features(synth::SynthOptions{}, 30.0, features::FeatureSet::kVel);
  ASSERT_EQ(db.trials.size(), 30u);
  const RecognitionEvaluation r = loho(db);
  EXPECT_EQ(r.query_frames, 30 * 300);
  const MethodEval* lng = r.find(Method::kLng);
  EXPECT_GE(lng->known.accuracy(), 0.98);  // measured 100.00%
  EXPECT_EQ(r.radius.size(), 5u);          // one calibration per held-out horse
  EXPECT_EQ(r.knn_radius.size(), 5u);
  for (const auto& [group, s] : lng->groups) EXPECT_GE(s.accuracy(), 0.95) << group;
  for (const auto& [group, radius] : r.radius) {
    EXPECT_GT(radius, 200) << group;   // mm/s, the feature distance of vel features
    EXPECT_LT(radius, 3000) << group;  // between the known (about 800) and novel (about 5,000) sides
  }
  // Without the gate nothing is unknown: the gate's whole cost is the unknown share.
  const RecognitionEvaluation plain = loho(db, {}, 0.0);
  EXPECT_TRUE(plain.radius.empty());
  EXPECT_GE(plain.find(Method::kLng)->known.accuracy(), 0.995);  // measured 100.00%
  EXPECT_GE(plain.find(Method::kLng)->known.accuracy(), lng->known.accuracy());
}

TEST(Headline, SixGaitsLeaveOneHorseOut) {
  const FeatureDatabase& db = six_gaits();
  ASSERT_EQ(db.trials.size(), 90u);
  const RecognitionEvaluation r = loho(db);
  EXPECT_EQ(r.classes.size(), 6u);
  EXPECT_GE(r.find(Method::kLng)->known.accuracy(), 0.98);  // measured 99.91% (99.58% without the warp bound)
}

// Open set with the one configuration (velocity features, gate at 0.99 calibrated on LNG
// path costs): the hardest cases. Tölt was called walk from positions (1.4% unknown), and
// gallop cost the known gaits 5.8% with the first gate on velocities (94.16% correct).
TEST(Headline, OpenSetToltLeftOut) {
  const RecognitionEvaluation r = loho(six_gaits(), {"tolt"});
  const MethodEval* lng = r.find(Method::kLng);
  ASSERT_EQ(r.classes.size(), 5u);
  EXPECT_EQ(lng->novel.frames, 15 * 300);
  // The goal is 80%; the floor guards the time-warp bound's gain (84.00% without it).
  EXPECT_GE(lng->novel.unknown_rate(), 0.95);  // measured 98.40%
  EXPECT_GE(lng->known.accuracy(), 0.95);      // measured 99.99%
}

// Walk left out: tölt has walk's footfall sequence at twice its stride frequency, so with
// zero steps walk's frames followed tölt at half its rate (17.09% unknown without the
// time-warp bound). The bound (max_warp 1.3) leaves the goal met by 0.93 points only: a floor
// this close to the result may fail under another compiler (docs/recognition.md).
TEST(Headline, OpenSetWalkLeftOut) {
  const RecognitionEvaluation r = loho(six_gaits(), {"walk"});
  const MethodEval* lng = r.find(Method::kLng);
  ASSERT_EQ(r.classes.size(), 5u);
  EXPECT_EQ(lng->novel.frames, 15 * 300);
  EXPECT_GE(lng->novel.unknown_rate(), 0.80);  // measured 80.93%
  EXPECT_GE(lng->known.accuracy(), 0.95);      // measured 99.99%
}

TEST(Headline, OpenSetGallopLeftOut) {
  const RecognitionEvaluation r = loho(six_gaits(), {"gallop"});
  const MethodEval* lng = r.find(Method::kLng);
  const MethodEval* knn = r.find(Method::kKnn);
  EXPECT_GE(lng->novel.unknown_rate(), 0.80);  // measured 100%
  EXPECT_GE(lng->known.accuracy(), 0.95);      // measured 99.98%
  EXPECT_GE(knn->novel.unknown_rate(), 0.80);  // measured 100%: no neighbour within the radius
  EXPECT_EQ(r.radius.size(), 5u);
  // Without the gate LNG calls much of gallop canter (connected, but far, paths).
  const RecognitionEvaluation plain = loho(six_gaits(), {"gallop"}, 0.0);
  EXPECT_LT(plain.find(Method::kLng)->novel.unknown_rate(), 0.80);  // measured 77.18%
}

// ---- stand-ins for data from elsewhere (docs/recognition.md, "Data from elsewhere") ----

// Database motions against query motions (the same recordings, possibly time-scaled), each
// query with its subject or session left out, as a test database.
RecognitionEvaluation standin(const std::vector<Motion>& motions, const MarkerSet& set,
                              const std::vector<Motion>& queries, quadmotion::retrieval::Exclude exclude,
                              std::vector<std::string> drop = {}) {
  features::FeatureOptions fo;
  fo.set = features::FeatureSet::kVel;
  fo.fps = 30.0;
  const FeatureDatabase db = features::build_feature_database(motions, set, fo);
  const FeatureDatabase test = features::build_feature_database(queries, set, fo);
  const index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  RecognitionOptions o;
  o.exclude = exclude;
  o.drop_classes = std::move(drop);
  RecognitionEvaluation r = evaluate_recognition(db, index, &test, o, kThreads);
  print(r);
  return r;
}

// A new horse at another speed: leave-one-horse-out with the queries played at 0.8 and
// 1.25 x their speed (the goal for a new session: LNG >= 98%, kNN >= 95%, LNG >= kNN). The one-sided gate and
// no zero steps (the configuration before) gave LNG 34.68% and kNN 80.43% at 0.8.
TEST(Headline, NewHorseAtAnotherSpeed) {
  const synth::SynthOptions so;
  const auto motions = testing::synthetic_motions(so);
  for (double scale : {0.8, 1.25}) {
    const RecognitionEvaluation r =
        standin(motions, builtin_markerset(so.markerset), testing::time_scaled(motions, scale),
                quadmotion::retrieval::Exclude::kSameSubject);
    const MethodEval* lng = r.find(Method::kLng);
    const MethodEval* knn = r.find(Method::kKnn);
    EXPECT_EQ(r.radius.size(), 5u) << scale;  // a gate per held-out horse
    // Measured: at 0.8 LNG 99.96%, kNN 99.33%; at 1.25 LNG 98.79% (97.97% without the
    // time-warp bound; the goal 98% met by 0.79 points only), kNN 90.54% (a faster horse's
    // velocities lie beyond the gate for single frames more often: kNN misses 95%; its floor
    // sits below the measured value by 1.5 points because a clang -O1 build gives 89.88%).
    EXPECT_GE(lng->known.accuracy(), 0.98) << scale;
    EXPECT_GE(knn->known.accuracy(), scale < 1 ? 0.95 : 0.89) << scale;
    EXPECT_GE(lng->known.accuracy(), knn->known.accuracy()) << scale;
  }
}

// The dog, leave one clip out (walk, run and turn clips; no gate: one dog, one session).
// The goal for new dog walks is LNG >= 90% walk in every clip; it is not met here (docs).
TEST(Headline, DogLeaveOneClipOut) {
  QM_SHARED_OR_SKIP(dir, "dog-mann/joints");
  const auto motions = testing::dog_clips(dir);
  ASSERT_EQ(motions.size(), 13u);  // 8 walk, 4 run, 1 turn
  const RecognitionEvaluation r =
      standin(motions, builtin_markerset("dog-mann"), motions, quadmotion::retrieval::Exclude::kSameSubject);
  EXPECT_TRUE(r.radius.empty());
  const MethodEval* lng = r.find(Method::kLng);
  const MethodEval* knn = r.find(Method::kKnn);
  const auto walk = static_cast<size_t>(std::find(r.query_classes.begin(), r.query_classes.end(), "walk") -
                                        r.query_classes.begin());
  ASSERT_LT(walk, r.query_classes.size());
  EXPECT_GE(knn->per_class[walk].accuracy(), 0.93);  // measured 94.5%
  // Measured 68.80% (74.80% without the time-warp bound, 64.0% without zero steps; 83.0% with
  // --max-gap 2 --distinct-paths true, which costs the open set: docs, "Decisions").
  EXPECT_GE(lng->per_class[walk].accuracy(), 0.67);
}

}  // namespace
}  // namespace quadmotion::eval
