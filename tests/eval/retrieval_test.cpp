// Retrieval evaluation: precision-recall with growing k and the logical search on a small
// synthetic database (leave-one-horse-out) and on the VHDC sessions (one session as the
// database, the other as queries; within a session with the query's trial excluded).
// Queries never find what the exclusion forbids; headline values are asserted.
#include "quadmotion/eval/retrieval.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "quadmotion/cycles.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/import.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace qm = quadmotion;
namespace rt = quadmotion::retrieval;
namespace re = quadmotion::eval::retrieval;
namespace fs = std::filesystem;
using qm::features::FeatureSet;
using quadmotion::testing::run_cli;
using quadmotion::testing::temp_dir;

namespace {

// 3 horses x walk, trot x 2 trials x 6 s at 120 Hz, the 7 VHDC markers, seed 1.
const fs::path& small_synth_db() {
  static const fs::path path = [] {
    const auto dir = temp_dir("evaluation-synth");
    qm::synth::SynthOptions o;
    o.horses = 3;
    o.trials = 2;
    o.seconds = 6;
    o.markerset = "horse-vhdc";
    qm::synth::create_database(o, dir / "s.qmdb", true, false);
    return dir / "s.qmdb";
  }();
  return path;
}

const re::ClassRetrieval& class_of(const re::RetrievalEvaluation& ev, FeatureSet set,
                                   const std::string& label) {
  for (const auto& f : ev.numerical)
    if (f.set == set)
      for (const auto& c : f.classes)
        if (c.label == label) return c;
  throw std::runtime_error("no class " + label);
}
const re::ClassLogical& logical_of(const re::RetrievalEvaluation& ev, FeatureSet set,
                                   const std::string& label) {
  for (const auto& f : ev.logical)
    if (f.set == set)
      for (const auto& c : f.classes)
        if (c.label == label) return c;
  throw std::runtime_error("no class " + label);
}
double rep_precision(const re::ClassRetrieval& c) {
  return c.queries.at(static_cast<size_t>(c.representative)).precision_at_recall;
}

// Every query: nothing forbidden returned, curves monotone in k and recall in [0, 1].
void expect_sane(const re::RetrievalEvaluation& ev) {
  for (const auto& f : ev.numerical)
    for (const auto& c : f.classes)
      for (const auto& q : c.queries) {
        EXPECT_EQ(q.forbidden_matches, 0) << q.query.trial_name << ":" << q.query.first;
        ASSERT_FALSE(q.points.empty());
        for (size_t i = 1; i < q.points.size(); ++i) {
          EXPECT_GT(q.points[i].k, q.points[i - 1].k);
          // A larger neighbourhood never loses a cycle of the query's class.
          EXPECT_GE(q.points[i].relevant, q.points[i - 1].relevant);
        }
        for (const auto& p : q.points) {
          EXPECT_GE(p.recall, 0);
          EXPECT_LE(p.recall, 1);
          EXPECT_LE(p.relevant, p.retrieved);
        }
      }
}

}  // namespace

TEST(Evaluation, OptionsAndSelfMatchRefused) {
  re::EvalOptions o;
  std::string err;
  EXPECT_TRUE(o.IsValid(&err)) << err;
  o.k_growth = 1.0;
  EXPECT_FALSE(o.IsValid(&err));
  o = {};
  o.hoof = "zz";
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("hoof"), std::string::npos);
  o = {};
  o.numerical = o.logical = false;
  EXPECT_FALSE(o.IsValid(&err));
  o = {};
  o.feature_sets.clear();
  EXPECT_FALSE(o.IsValid(&err));

  const auto db = qm::Database::open(small_synth_db(), true);
  o = {};
  o.exclude = rt::Exclude::kNone;
  try {
    re::evaluate_retrieval(db, nullptr, o);
    FAIL() << "a query from the database without exclusion must be refused";
  } catch (const qm::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("find themselves"), std::string::npos) << e.what();
  }
}

// Leave-one-horse-out on the small synthetic database. The numbers are this code's
// measurements (docs/evaluation.md); the tolerances catch a regression.
TEST(Evaluation, SyntheticLeaveOneHorseOut) {
  const auto db = qm::Database::open(small_synth_db(), true);
  re::EvalOptions o;
  o.exclude = rt::Exclude::kSameSubject;
  o.max_queries_per_class = 6;
  o.k_cap = 2048;
  const auto ev = re::evaluate_retrieval(db, nullptr, o);
  expect_sane(ev);
  ASSERT_EQ(ev.classes, (std::vector<std::string>{"trot", "walk"}));
  ASSERT_EQ(ev.numerical.size(), 3u);
  EXPECT_EQ(ev.query_cycles, 12);
  // Recall's denominator: the class's cycles of the other two horses.
  const auto cycles = re::database_cycles(db);
  for (const auto& f : ev.numerical)
    for (const auto& c : f.classes)
      for (const auto& q : c.queries) {
        int expected = 0;
        for (const auto& x : cycles) expected += x.label == q.query.label && x.subject != q.query.subject;
        EXPECT_EQ(q.class_cycles, expected);
      }
  const auto& walk = class_of(ev, FeatureSet::kPos, "walk");
  EXPECT_EQ(walk.reached, 6);
  EXPECT_GE(rep_precision(walk), 0.97);
  EXPECT_GE(walk.mean_precision_at_recall, 0.95);
  for (FeatureSet set : {FeatureSet::kPos, FeatureSet::kVel, FeatureSet::kAcc})
    for (const char* label : {"walk", "trot"}) {
      const auto& l = logical_of(ev, set, label);
      EXPECT_EQ(l.seeds, 6);
      EXPECT_EQ(l.total_false_positives, 0) << qm::features::feature_set_name(set) << " " << label;
      EXPECT_GE(l.mean_iterations, 0.5);  // measured 1.0-1.7
      EXPECT_TRUE(l.representative.converged);
    }
}

TEST(Evaluation, SameTrialExclusionNeverReturnsOwnTrial) {
  const auto db = qm::Database::open(small_synth_db(), true);
  re::EvalOptions o;
  o.exclude = rt::Exclude::kSameTrial;
  o.feature_sets = {FeatureSet::kVel};
  o.max_queries_per_class = 4;
  o.k_cap = 1024;
  const auto ev = re::evaluate_retrieval(db, nullptr, o);
  expect_sane(ev);
  const auto cycles = re::database_cycles(db);
  for (const auto& c : ev.numerical[0].classes)
    for (const auto& q : c.queries) {
      int expected = 0;
      for (const auto& x : cycles) expected += x.label == q.query.label && x.trial != q.query.trial;
      EXPECT_EQ(q.class_cycles, expected);
    }
  // The logical search never counts the seed's own trial either: at most the class minus it.
  for (const auto& c : ev.logical[0].classes) {
    EXPECT_LE(c.representative.found, c.representative.class_cycles + c.representative.false_positives);
    EXPECT_LE(c.max_iterations, o.logical_max_iterations);
  }
}

namespace {

fs::path vhdc_db(const std::string& session) {
  static std::map<std::string, fs::path> made;
  if (made.count(session)) return made[session];
  const auto dir = temp_dir("evaluation-vhdc-" + session);
  const auto data = quadmotion::testing::shared_path("horse-vhdc");
  std::vector<fs::path> files;
  for (const char* g : {"walk", "trot"})
    for (int t = 1; t <= 3; ++t)
      files.push_back(data / ("Horse1_" + session + "_" + g + std::to_string(t) + "_kinematics.csv"));
  auto db = qm::Database::create(dir / (session + ".qmdb"), true);
  qm::db::ImportOptions io;
  io.meta_from_name = "{subject}_{session}_{label}{take}_kinematics";
  // Horse1_M2_trot2 has its fore hoof labels swapped for the whole trial; the import repairs it.
  io.fix_swaps = true;
  qm::db::import_files(db, files, io);
  rt::detect_cycles(db, rt::CycleOptions{}, {}, true);
  return made[session] = dir / (session + ".qmdb");
}

}  // namespace

// One VHDC session as the database, the other as queries, both directions.
TEST(Evaluation, VhdcAcrossSessions) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  const auto m1 = qm::Database::open(vhdc_db("M1"), true);
  const auto m2 = qm::Database::open(vhdc_db("M2"), true);
  re::EvalOptions o;
  o.exclude = rt::Exclude::kNone;
  o.max_queries_per_class = 8;
  o.k_cap = 2048;
  const auto a = re::evaluate_retrieval(m1, &m2, o);  // M1 database, M2 queries
  expect_sane(a);
  EXPECT_EQ(a.database_cycles, 66);
  EXPECT_EQ(a.query_cycles, 16);
  for (FeatureSet set : {FeatureSet::kPos, FeatureSet::kVel, FeatureSet::kAcc}) {
    const auto& walk = class_of(a, set, "walk");
    EXPECT_EQ(walk.reached, 8);
    EXPECT_NEAR(rep_precision(walk), 1.0, 1e-9) << qm::features::feature_set_name(set);
    const auto& l = logical_of(a, set, "walk");
    EXPECT_EQ(l.total_false_positives, 0);
  }
  EXPECT_GE(class_of(a, FeatureSet::kAcc, "walk").mean_precision_at_recall, 0.99);

  const auto b = re::evaluate_retrieval(m2, &m1, o);  // M2 database, M1 queries
  expect_sane(b);
  EXPECT_EQ(b.database_cycles, 67);
  for (FeatureSet set : {FeatureSet::kPos, FeatureSet::kVel, FeatureSet::kAcc}) {
    EXPECT_EQ(class_of(b, set, "walk").reached, 8);
    EXPECT_NEAR(rep_precision(class_of(b, set, "walk")), 1.0, 1e-9);
    EXPECT_EQ(logical_of(b, set, "walk").total_false_positives, 0);
  }
  // Velocity features separate trot best (measured: 100% at recall 0.97 for every query).
  EXPECT_GE(class_of(b, FeatureSet::kVel, "trot").mean_precision_at_recall, 0.99);
  EXPECT_EQ(logical_of(b, FeatureSet::kVel, "trot").total_false_positives, 0);
}

// Within one session, the query's own trial excluded.
TEST(Evaluation, VhdcWithinSession) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  const auto m2 = qm::Database::open(vhdc_db("M2"), true);
  re::EvalOptions o;
  o.exclude = rt::Exclude::kSameTrial;
  o.max_queries_per_class = 8;
  o.k_cap = 2048;
  const auto ev = re::evaluate_retrieval(m2, nullptr, o);
  expect_sane(ev);
  for (FeatureSet set : {FeatureSet::kPos, FeatureSet::kVel, FeatureSet::kAcc}) {
    for (const char* label : {"walk", "trot"}) EXPECT_EQ(class_of(ev, set, label).reached, 8) << label;
    EXPECT_NEAR(rep_precision(class_of(ev, set, "walk")), 1.0, 1e-9);
    EXPECT_EQ(logical_of(ev, set, "walk").total_false_positives, 0);
  }
  // Trot: velocity better than position (measured over all queries: 100% vs 96.2%).
  EXPECT_GE(class_of(ev, FeatureSet::kVel, "trot").mean_precision_at_recall, 0.99);
  EXPECT_GE(class_of(ev, FeatureSet::kVel, "trot").mean_precision_at_recall,
            class_of(ev, FeatureSet::kPos, "trot").mean_precision_at_recall);
}

TEST(Evaluation, CliWritesJsonAndFigures) {
  const auto out = temp_dir("evaluation-cli");
  auto r =
      run_cli("eval retrieval " + small_synth_db().string() +
              " --exclude same-subject --features pos,vel --queries 2 --k-cap 1024 --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("P@R97"), std::string::npos) << r.out;
  for (const char* f : {"retrieval.json", "logical.json", "precision_recall.svg", "precision_recall.png",
                        "logical.svg", "logical.png"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  std::ifstream in(out / "retrieval.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["exclude"], "same-subject");
  ASSERT_EQ(j["feature_sets"].size(), 2u);
  for (const auto& f : j["feature_sets"])
    for (const auto& c : f["classes"]) {
      EXPECT_EQ(c["queries"].size(), 2u);
      for (const auto& q : c["queries"]) {
        EXPECT_EQ(q["forbidden_matches"], 0);
        EXPECT_TRUE(q["curve"][0].contains("precision"));
        EXPECT_TRUE(q["curve"][0].contains("recall"));
        EXPECT_TRUE(q["curve"][0].contains("k"));
      }
    }
  std::ifstream lin(out / "logical.json");
  const auto l = nlohmann::json::parse(lin);
  EXPECT_EQ(l["k"], 256);
  EXPECT_TRUE(l["feature_sets"][0]["classes"][0]["representative"].contains("new_cycles"));

  r = run_cli("eval retrieval " + small_synth_db().string() + " --exclude sideways");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("same-trial"), std::string::npos) << r.err;
  r = run_cli("eval retrieval " + small_synth_db().string() + " --features foo");
  EXPECT_EQ(r.exit_code, 1);
  r = run_cli("eval retrieval " + small_synth_db().string() + " --exclude none");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("find themselves"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  r = run_cli("eval");
  EXPECT_NE(r.exit_code, 0);
}
