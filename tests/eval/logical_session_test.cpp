// Logical search in a new session (issue 13): one VHDC session as the database and the other
// as queries, both directions, and the synthetic DB_quad leave-one-horse-out, with the shipped
// defaults (k per database cycle). The numbers are this code's measurements
// (docs/evaluation.md, "Logical search in a new session"); the test fails when they regress.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <string>

#include "quadmotion/cycles.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/eval/retrieval.hpp"
#include "quadmotion/import.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace qm = quadmotion;
namespace rt = quadmotion::retrieval;
namespace re = quadmotion::eval::retrieval;
namespace fs = std::filesystem;
using qm::features::FeatureSet;

namespace {

fs::path vhdc_session(const std::string& session) {
  static std::map<std::string, fs::path> made;
  if (made.count(session)) return made[session];
  const auto dir = qm::testing::temp_dir("logical-session-" + session);
  const auto data = qm::testing::shared_path("horse-vhdc");
  std::vector<fs::path> files;
  for (const char* g : {"walk", "trot"})
    for (int t = 1; t <= 3; ++t)
      files.push_back(data / ("Horse1_" + session + "_" + g + std::to_string(t) + "_kinematics.csv"));
  auto db = qm::Database::create(dir / (session + ".qmdb"), true);
  qm::db::ImportOptions io;
  io.meta_from_name = "{subject}_{session}_{label}{take}_kinematics";
  io.fix_swaps = true;  // Horse1_M2_trot2's fore hoof labels are swapped
  qm::db::import_files(db, files, io);
  rt::detect_cycles(db, rt::CycleOptions{}, {}, true);
  return made[session] = dir / (session + ".qmdb");
}

const re::ClassLogical& logical_of(const re::RetrievalEvaluation& ev, FeatureSet set,
                                   const std::string& label) {
  for (const auto& f : ev.logical)
    if (f.set == set)
      for (const auto& c : f.classes)
        if (c.label == label) return c;
  throw std::runtime_error("no logical result for " + label);
}

re::EvalOptions logical_only(std::vector<FeatureSet> sets) {
  re::EvalOptions o;
  o.feature_sets = std::move(sets);
  o.numerical = false;
  return o;
}

}  // namespace

TEST(LogicalSession, KGrowsWithTheDatabaseCycles) {
  re::EvalOptions o;
  EXPECT_EQ(o.logical_k_for(66, 1800), 198);     // one VHDC session at 30 Hz
  EXPECT_EQ(o.logical_k_for(133, 3600), 399);    // both sessions
  EXPECT_EQ(o.logical_k_for(1000, 2000), 2000);  // never more than the rows
  o.logical_k_per_cycle = 0;
  EXPECT_EQ(o.logical_k_for(133, 3600), 256);  // the paper's fixed k
  o.logical_k_per_cycle = -1;
  EXPECT_FALSE(o.IsValid(nullptr));
}

// Velocity features, each session against the other: every class at least 90% of its cycles
// found on average over the seeds, no false positive.
TEST(LogicalSession, VhdcVelocityAcrossSessions) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  const auto m1 = qm::Database::open(vhdc_session("M1"), true);
  const auto m2 = qm::Database::open(vhdc_session("M2"), true);
  re::EvalOptions o = logical_only({FeatureSet::kVel, FeatureSet::kPos});
  o.exclude = rt::Exclude::kNone;  // a separate test database
  const auto a = re::evaluate_retrieval(m1, &m2, o);
  const auto b = re::evaluate_retrieval(m2, &m1, o);
  ASSERT_EQ(a.database_cycles, 66);
  ASSERT_EQ(b.database_cycles, 67);
  EXPECT_EQ(a.logical[0].k, 198);
  EXPECT_EQ(b.logical[0].k, 201);
  for (const auto* ev : {&a, &b})
    for (const char* label : {"walk", "trot"}) {
      const auto& l = logical_of(*ev, FeatureSet::kVel, label);
      EXPECT_GE(l.mean_found_fraction, 0.9) << ev->database << " " << label;
      EXPECT_EQ(l.total_false_positives, 0) << ev->database << " " << label;
    }
  // Measured: M1 database walk 92.3% (the two M2 walk3 seeds at the pace change, frames 473
  // and 589, find no walk cycle; every other seed finds 24-26 of 26), trot 100%; M2 database
  // walk 96.2%, trot 100%.
  EXPECT_NEAR(logical_of(a, FeatureSet::kVel, "walk").mean_found_fraction, 0.923, 0.01);
  EXPECT_NEAR(logical_of(b, FeatureSet::kVel, "walk").mean_found_fraction, 0.962, 0.01);
  EXPECT_NEAR(logical_of(a, FeatureSet::kVel, "trot").mean_found_fraction, 1.0, 1e-9);
  // Position features: walk clean; M2's trot seeds leak one walk cycle each (42 in all; 1092
  // with k = 4 per cycle, so the default is 3).
  EXPECT_EQ(logical_of(a, FeatureSet::kPos, "walk").total_false_positives, 0);
  EXPECT_EQ(logical_of(b, FeatureSet::kPos, "walk").total_false_positives, 0);
  EXPECT_EQ(logical_of(a, FeatureSet::kPos, "trot").total_false_positives, 0);
  EXPECT_LE(logical_of(b, FeatureSet::kPos, "trot").total_false_positives, 42);
}

// The synthetic DB_quad (5 horses x walk, trot x 3 trials x 10 s), each seed's own horse left
// out: with the paper's fixed k = 256 the vel walk search finds 59.5% of the class; with k per
// cycle at least 97%, no false positive.
TEST(LogicalSession, SyntheticLeaveOneHorseOut) {
  const auto dir = qm::testing::temp_dir("logical-session-synth");
  qm::synth::create_database(qm::synth::SynthOptions{}, dir / "s.qmdb", true, false);
  const auto db = qm::Database::open(dir / "s.qmdb", true);
  re::EvalOptions o = logical_only({FeatureSet::kVel});
  o.exclude = rt::Exclude::kSameSubject;
  const auto now = re::evaluate_retrieval(db, nullptr, o);
  ASSERT_EQ(now.database_cycles, 318);
  EXPECT_EQ(now.logical[0].k, 954);
  for (const char* label : {"walk", "trot"}) {
    const auto& l = logical_of(now, FeatureSet::kVel, label);
    EXPECT_GE(l.mean_found_fraction, 0.97) << label;
    EXPECT_GE(l.min_found_fraction, 0.9) << label;
    EXPECT_EQ(l.total_false_positives, 0) << label;
  }
  o.logical_k_per_cycle = 0;  // the fixed k = 256
  const auto fixed = re::evaluate_retrieval(db, nullptr, o);
  EXPECT_EQ(fixed.logical[0].k, 256);
  EXPECT_LT(logical_of(fixed, FeatureSet::kVel, "walk").mean_found_fraction, 0.7);
  EXPECT_EQ(logical_of(fixed, FeatureSet::kVel, "walk").total_false_positives, 0);
}
