// The Recognizer against slow obvious references: kNN votes against a brute-force kNN
// count, LNG votes against an exhaustive reachability programme over the window.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>

#include "quadmotion/error.hpp"
#include "quadmotion/recognition.hpp"
#include "recognition_support.hpp"

namespace quadmotion::recognition {
namespace {

using features::FeatureDatabase;

const FeatureDatabase& small_db() {
  static const FeatureDatabase db = [] {
    synth::SynthOptions o;
    o.horses = 2;
    o.trials = 2;
    o.seconds = 3.0;
    o.markerset = "horse-vhdc";
    return testing::synthetic_features(o);
  }();
  return db;
}

TEST(Decide, MajorityTiesMarginAndMinimumVotes) {
  RecognizerOptions o;
  const std::vector<int32_t> a = {5, 3}, tie = {4, 4}, none = {0, 0}, clear = {1, 7, 0};
  EXPECT_EQ(decide(a, 8, o), 0);
  EXPECT_EQ(decide(tie, 8, o), -1);
  EXPECT_EQ(decide(none, 0, o), -1);
  EXPECT_EQ(decide(clear, 8, o), 1);
  o.margin = 0.5;  // the lead must be at least half the votes
  EXPECT_EQ(decide(a, 8, o), -1);
  EXPECT_EQ(decide(clear, 8, o), 1);  // lead 6 >= 4
  o.margin = 0;
  o.min_votes = 9;
  EXPECT_EQ(decide(a, 8, o), -1);
  EXPECT_EQ(decide(a, 9, o), 0);
}

TEST(Methods, ParseAndReject) {
  EXPECT_EQ(parse_method("knn"), Method::kKnn);
  EXPECT_EQ(parse_method("lng"), Method::kLng);
  EXPECT_THROW(parse_method("svm"), InvalidArgument);
  const auto list = parse_methods("lng,knn,lng");
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0], Method::kLng);
  EXPECT_EQ(list[1], Method::kKnn);
  EXPECT_THROW(parse_methods("knn,"), InvalidArgument);
}

TEST(Options, Validation) {
  RecognizerOptions o;
  std::string error;
  EXPECT_TRUE(o.IsValid(&error));
  o.graph.window = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("window"), std::string::npos);
  o = {};
  o.k = 0;
  EXPECT_FALSE(o.IsValid(&error));
  o = {};
  o.margin = 1.0;
  EXPECT_FALSE(o.IsValid(&error));
  o = {};
  o.max_warp = 0.5;  // a ratio below 1 would admit no rate at all
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("max_warp"), std::string::npos);
  o = {};
  o.path_slack = -0.1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("path_slack"), std::string::npos);
  const FeatureDatabase& db = small_db();
  const ClassMap classes = class_map(db);
  const index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  RecognizerOptions bad;
  bad.graph.window = 0;
  EXPECT_THROW(Recognizer(db, index, classes, bad), InvalidArgument);
}

TEST(ClassMap, LabelsSortedAndUnlabelledRejected) {
  const FeatureDatabase& db = small_db();
  const ClassMap classes = class_map(db);
  ASSERT_EQ(classes.names, (std::vector<std::string>{"trot", "walk"}));
  for (int64_t r = 0; r < db.rows(); ++r)
    ASSERT_EQ(classes.names[static_cast<size_t>(classes.row_class[static_cast<size_t>(r)])],
              db.trials[static_cast<size_t>(db.row_trial[static_cast<size_t>(r)])].label);
  FeatureDatabase unlabelled = db;
  unlabelled.trials[1].label.clear();
  try {
    class_map(unlabelled);
    FAIL() << "expected InvalidArgument";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("no class labels"), std::string::npos) << e.what();
  }
}

// Reference LNG votes at the newest of `sets`: nodes of the newest set reachable by a chain
// through all of the last min(t, w) sets (same trial, min_step..s_max frames per step).
std::vector<int32_t> reference_lng(const FeatureDatabase& db, const ClassMap& classes,
                                   const std::vector<std::vector<index::Neighbour>>& sets, int w, int s_max,
                                   int min_step) {
  const size_t t = sets.size();
  const size_t first = t > static_cast<size_t>(w) ? t - static_cast<size_t>(w) : 0;
  std::vector<int64_t> alive;
  for (const auto& n : sets[first]) alive.push_back(n.row);
  for (size_t i = first + 1; i < t; ++i) {
    std::vector<int64_t> next;
    for (const auto& n : sets[i])
      for (int64_t m : alive)
        if (db.row_trial[static_cast<size_t>(m)] == db.row_trial[static_cast<size_t>(n.row)]) {
          const int step = db.row_frame[static_cast<size_t>(n.row)] - db.row_frame[static_cast<size_t>(m)];
          if (step >= min_step && step <= s_max) {
            next.push_back(n.row);
            break;
          }
        }
    alive = next;
  }
  std::vector<int32_t> counts(static_cast<size_t>(classes.size()), 0);
  for (int64_t r : alive) ++counts[static_cast<size_t>(classes.row_class[static_cast<size_t>(r)])];
  return counts;
}

TEST(Recognizer, MatchesBruteForceKnnAndExhaustiveLng) {
  const FeatureDatabase& db = small_db();
  const ClassMap classes = class_map(db);
  const index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  for (bool zero : {false, true}) {
    RecognizerOptions o;
    o.k = 24;
    o.graph.window = 6;
    o.graph.allow_zero_step = zero;
    o.max_warp = 0;  // every reachable end node votes (the paper's rule; the bound is tested below)
    o.path_slack = 0;
    int64_t lng_votes = 0, frames = 0;
    for (int ti : {0, 3, 5}) {
      const auto who = retrieval::identity_of(db, ti);
      const index::RowRanges excluded = retrieval::excluded_rows(db, retrieval::Exclude::kSameTrial, who);
      Recognizer rec(db, index, classes, o, excluded);
      std::vector<std::vector<index::Neighbour>> sets;
      const auto& t = db.trials[static_cast<size_t>(ti)];
      for (int64_t r = t.first_row; r < t.first_row + t.num_rows; ++r) {
        const FrameResult& fr = rec.push(db.row(r));
        sets.push_back(
            index::brute_force_knn(db.values().data(), db.rows(), db.dim(), db.row(r), o.k, &excluded));
        std::vector<int32_t> knn_counts(2, 0);
        for (const auto& n : sets.back()) {
          ASSERT_FALSE(excluded.contains(n.row)) << "a query found its own trial";
          ++knn_counts[static_cast<size_t>(classes.row_class[static_cast<size_t>(n.row)])];
        }
        ASSERT_EQ(fr.votes(Method::kKnn).counts, knn_counts) << "trial " << ti << " row " << r;
        ASSERT_EQ(fr.votes(Method::kKnn).voters, o.k);
        const auto lng_counts = reference_lng(db, classes, sets, o.graph.window, o.graph.s_max, zero ? 0 : 1);
        ASSERT_EQ(fr.votes(Method::kLng).counts, lng_counts) << "trial " << ti << " row " << r;
        if (r == t.first_row) {
          ASSERT_EQ(fr.votes(Method::kLng).counts, fr.votes(Method::kKnn).counts)
              << "the first frame votes like kNN";
        }
        lng_votes += fr.votes(Method::kLng).voters;
        ++frames;
      }
    }
    // The window filters: fewer LNG voters than neighbours on average, but not none.
    EXPECT_GT(lng_votes, 0);
    EXPECT_LT(lng_votes, frames * o.k);
  }
}

TEST(Recognizer, InvalidFrameIsUnknownAndRestartsTheWindow) {
  const FeatureDatabase& db = small_db();
  const ClassMap classes = class_map(db);
  const index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  RecognizerOptions o;
  o.k = 16;
  o.graph.window = 4;
  Recognizer rec(db, index, classes, o);
  const auto& t = db.trials[0];
  for (int i = 0; i < 6; ++i) rec.push(db.row(t.first_row + i));
  std::vector<float> bad(db.row(t.first_row + 6), db.row(t.first_row + 6) + db.dim());
  bad[4] = std::numeric_limits<float>::quiet_NaN();
  const FrameResult& r = rec.push(bad.data());
  EXPECT_FALSE(r.valid);
  EXPECT_EQ(r.votes(Method::kKnn).label, -1);
  EXPECT_EQ(r.votes(Method::kLng).label, -1);
  EXPECT_EQ(r.votes(Method::kLng).voters, 0);
  EXPECT_EQ(r.frame, 6);
  const FrameResult& after = rec.push(db.row(t.first_row + 7));
  EXPECT_TRUE(after.valid);
  EXPECT_EQ(after.frame, 7);
  EXPECT_EQ(after.votes(Method::kLng).counts, after.votes(Method::kKnn).counts)
      << "after a gap the window starts again";
}

TEST(Recognize, OfflineRunsTheOnlineCode) {
  const FeatureDatabase& db = small_db();
  const ClassMap classes = class_map(db);
  const index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  RecognizerOptions o;
  o.k = 32;
  const auto& t = db.trials[2];
  features::FeatureMatrix q;
  q.layout = db.layout();
  q.fps = db.fps;
  q.frames = t.num_rows;
  q.values.assign(db.row(t.first_row), db.row(t.first_row) + t.num_rows * db.dim());
  q.valid.assign(static_cast<size_t>(t.num_rows), 1);
  const index::RowRanges excluded =
      retrieval::excluded_rows(db, retrieval::Exclude::kSameTrial, retrieval::identity_of(db, 2));
  const RecognitionResult res = recognize(db, index, classes, q, o, excluded);
  Recognizer rec(db, index, classes, o, excluded);
  ASSERT_EQ(res.frames.size(), static_cast<size_t>(t.num_rows));
  for (int64_t f = 0; f < t.num_rows; ++f) {
    const FrameResult& r = rec.push(q.row(f));
    ASSERT_EQ(res.frames[static_cast<size_t>(f)].votes(Method::kLng).counts, r.votes(Method::kLng).counts);
    ASSERT_EQ(res.frames[static_cast<size_t>(f)].votes(Method::kKnn).counts, r.votes(Method::kKnn).counts);
  }
  // This trial's class is walk or trot; the summary adds up to one.
  double sum = 0;
  for (const auto& [name, v] : res.summary(Method::kLng)) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-9);
  EXPECT_NE(res.to_json(Method::kLng).find("\"summary\""), std::string::npos);
}

TEST(Subset, DropsTrialsAndKeepsRowsConsistent) {
  const FeatureDatabase& db = small_db();
  const FeatureDatabase walk = subset(db, [](const features::FeatureTrial& t) { return t.label == "walk"; });
  ASSERT_EQ(walk.trials.size(), db.trials.size() / 2);
  int64_t rows = 0;
  for (size_t i = 0; i < walk.trials.size(); ++i) {
    const auto& t = walk.trials[i];
    EXPECT_EQ(t.label, "walk");
    EXPECT_EQ(t.first_row, rows);
    rows += t.num_rows;
    const int src = db.find_trial(t.name);
    ASSERT_GE(src, 0);
    const auto& s = db.trials[static_cast<size_t>(src)];
    for (int64_t r = 0; r < t.num_rows; ++r) {
      ASSERT_EQ(walk.row_trial[static_cast<size_t>(t.first_row + r)], static_cast<int32_t>(i));
      ASSERT_EQ(walk.row_frame[static_cast<size_t>(t.first_row + r)],
                db.row_frame[static_cast<size_t>(s.first_row + r)]);
      ASSERT_EQ(walk.row(t.first_row + r)[7], db.row(s.first_row + r)[7]);
    }
  }
  EXPECT_EQ(walk.rows(), rows);
}

}  // namespace
}  // namespace quadmotion::recognition

namespace quadmotion::recognition {
namespace {

// The gate's radius against the obvious computation: every row's nearest row of another
// subject (brute force), sorted, the quantile's element.
TEST(Gate, CalibrateRadiusMatchesBruteForce) {
  const FeatureDatabase& db = small_db();
  const index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  auto reference = [&](retrieval::Exclude by, const index::RowRanges& hidden, double q) {
    std::vector<float> d;
    for (int64_t r = 0; r < db.rows(); ++r) {
      if (hidden.contains(r)) continue;
      const int ti = db.row_trial[static_cast<size_t>(r)];
      index::RowRanges ex = retrieval::excluded_rows(db, by, retrieval::identity_of(db, ti));
      for (const auto& [a, b] : hidden.ranges) ex.add(a, b);
      const auto nb = index::brute_force_knn(db.values().data(), db.rows(), db.dim(), db.row(r), 1, &ex);
      d.push_back(nb.at(0).distance);
    }
    std::sort(d.begin(), d.end());
    return static_cast<double>(d[static_cast<size_t>(std::llround(q * static_cast<double>(d.size() - 1)))]);
  };
  for (double q : {0.0, 0.5, 0.99, 1.0}) {
    EXPECT_EQ(calibrate_radius(db, index, retrieval::Exclude::kSameSubject, q),
              reference(retrieval::Exclude::kSameSubject, {}, q))
        << q;
    EXPECT_EQ(calibrate_radius(db, index, retrieval::Exclude::kSameTrial, q, {}, 1, 2),
              reference(retrieval::Exclude::kSameTrial, {}, q))
        << q;
  }
  // With one of the two subjects hidden, leave-one-subject-out is impossible: no gate (0);
  // leave-one-trial-out over the visible subject still works.
  const index::RowRanges h1 =
      retrieval::excluded_rows(db, retrieval::Exclude::kSameSubject, retrieval::identity_of(db, 0));
  EXPECT_EQ(calibrate_radius(db, index, retrieval::Exclude::kSameSubject, 0.9, h1), 0.0);
  EXPECT_EQ(calibrate_radius(db, index, retrieval::Exclude::kSameTrial, 0.9, h1),
            reference(retrieval::Exclude::kSameTrial, h1, 0.9));
  // Other subjects are farther than other trials of the same subject.
  EXPECT_GT(calibrate_radius(db, index, retrieval::Exclude::kSameSubject, 0.5),
            calibrate_radius(db, index, retrieval::Exclude::kSameTrial, 0.5));
  EXPECT_THROW(calibrate_radius(db, index, retrieval::Exclude::kSameTrial, 1.5), InvalidArgument);
  RecognizerOptions o;
  o.radius = -1;
  EXPECT_FALSE(o.IsValid(nullptr));
  o.radius = 0;
  o.gate_quantile = 2;
  EXPECT_FALSE(o.IsValid(nullptr));
}

// With the gate, a known motion of another horse is still recognised (neighbours within the
// radius vote; the kNN counts are the brute-force neighbours within it), and a motion unlike
// anything in the database (the same poses shifted by 0.5 m) gets no votes: unknown.
TEST(Gate, FarMotionIsUnknownKnownMotionStaysCorrect) {
  const FeatureDatabase& db = small_db();
  const ClassMap classes = class_map(db);
  const index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  const auto who = retrieval::identity_of(db, 0);
  const index::RowRanges excluded = retrieval::excluded_rows(db, retrieval::Exclude::kSameSubject, who);
  RecognizerOptions o;
  o.k = 32;
  o.graph.window = 6;
  // Two horses: with H1 hidden only leave-one-trial-out is possible, so the radius is
  // calibrated on both horses leaving out the other subject (H1 never sees its own rows).
  o.radius = calibrate_radius(db, index, retrieval::Exclude::kSameSubject, 0.99);
  ASSERT_GT(o.radius, 0);
  const auto& t = db.trials[0];
  const int truth = classes.trial_class[0];
  Recognizer rec(db, index, classes, o, excluded);
  int knn_correct = 0, lng_correct = 0;
  for (int64_t r = t.first_row; r < t.first_row + t.num_rows; ++r) {
    const FrameResult& fr = rec.push(db.row(r));
    const auto nb =
        index::brute_force_knn(db.values().data(), db.rows(), db.dim(), db.row(r), o.k, &excluded);
    std::vector<int32_t> counts(static_cast<size_t>(classes.size()), 0);
    int32_t within = 0;
    for (const auto& n : nb)
      if (n.distance <= o.radius)
        ++counts[static_cast<size_t>(classes.row_class[static_cast<size_t>(n.row)])], ++within;
    ASSERT_EQ(fr.votes(Method::kKnn).counts, counts);
    ASSERT_EQ(fr.votes(Method::kKnn).voters, within);
    knn_correct += fr.votes(Method::kKnn).label == truth;
    lng_correct += fr.votes(Method::kLng).label == truth;
  }
  EXPECT_GE(lng_correct, 0.9 * static_cast<double>(t.num_rows));
  EXPECT_GE(knn_correct, 0.9 * static_cast<double>(t.num_rows));
  rec.reset();
  int unknown = 0;
  for (int64_t r = t.first_row; r < t.first_row + t.num_rows; ++r) {
    std::vector<float> far(db.row(r), db.row(r) + db.dim());
    for (auto& v : far) v += 500.0f;
    const FrameResult& fr = rec.push(far.data());
    EXPECT_EQ(fr.votes(Method::kKnn).voters, 0);
    EXPECT_EQ(fr.votes(Method::kLng).voters, 0);
    unknown += fr.votes(Method::kKnn).label < 0 && fr.votes(Method::kLng).label < 0;
  }
  EXPECT_EQ(unknown, t.num_rows);
  // Without the gate the same far motion gets a confident label from every neighbour.
  o.radius = 0;
  Recognizer plain(db, index, classes, o, excluded);
  std::vector<float> far(db.row(t.first_row), db.row(t.first_row) + db.dim());
  for (auto& v : far) v += 500.0f;
  EXPECT_EQ(plain.push(far.data()).votes(Method::kKnn).voters, o.k);
}

// calibrate_gate against its definition: the Recognizer run over every stride-th trial of
// each (subject, session, class) with the trial's subject left out; per subject the quantile
// of the frames' nearest-neighbour distances and cheapest voting-path costs, and the larger
// of the two subjects' values.
TEST(Gate, CalibrateGateMatchesItsDefinition) {
  const FeatureDatabase& db = small_db();
  const ClassMap classes = class_map(db);
  const index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  RecognizerOptions o;
  o.k = 32;
  o.graph.window = 6;
  o.gate_novel_quantile = 0;        // the one-sided gate; the two-sided one is checked below
  o.graph.allow_zero_step = false;  // the paper's steps, for the path-cost bound below
  auto quantile = [](std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v[static_cast<size_t>(std::llround(q * static_cast<double>(v.size() - 1)))];
  };
  for (int stride : {1, 2}) {
    std::map<std::string, std::vector<double>> nearest, path;  // per left-out subject
    std::map<std::string, int> seen;
    size_t frames = 0;
    for (size_t ti = 0; ti < db.trials.size(); ++ti) {
      const auto& t = db.trials[ti];
      if (seen[t.subject + "/" + t.label]++ % stride != 0) continue;
      Recognizer rec(db, index, classes, o,
                     retrieval::excluded_rows(db, retrieval::Exclude::kSameSubject,
                                              retrieval::identity_of(db, static_cast<int>(ti))));
      for (int64_t r = t.first_row; r < t.first_row + t.num_rows; ++r) {
        const FrameResult& fr = rec.push(db.row(r));
        nearest[t.subject].push_back(fr.nearest);
        path[t.subject].push_back(fr.best_path);
        ++frames;
        ASSERT_TRUE(std::isfinite(fr.best_path));  // a known gait of another horse: connected paths
      }
    }
    for (double q : {0.5, 0.99}) {
      const GateRadii g =
          calibrate_gate(db, index, classes, o, retrieval::Exclude::kSameSubject, q, {}, stride);
      ASSERT_EQ(nearest.size(), 2u);
      EXPECT_EQ(g.frames, static_cast<int64_t>(frames)) << stride;
      EXPECT_DOUBLE_EQ(g.radius, std::max(quantile(nearest["H1"], q), quantile(nearest["H2"], q)))
          << stride << " " << q;
      EXPECT_DOUBLE_EQ(g.path_radius, std::max(quantile(path["H1"], q), quantile(path["H2"], q)))
          << stride << " " << q;
      const GateRadii g2 =
          calibrate_gate(db, index, classes, o, retrieval::Exclude::kSameSubject, q, {}, stride, 2);
      EXPECT_EQ(g2.radius, g.radius);
      EXPECT_EQ(g2.path_radius, g.path_radius);
      // A path's cost is a mean over its nodes, each at least its frame's nearest distance.
      EXPECT_GE(g.path_radius, g.radius);
    }
  }
  // The two-sided gate: its known side is the one-sided gate; its novel side is the same
  // recogniser with the trial's class left out too, the 10% quantile per class, the smaller
  // of the two classes; the radius is the geometric mean when the novel side lies beyond.
  {
    RecognizerOptions two = o;
    two.gate_novel_quantile = 0.1;
    const double q = 0.99;
    const GateRadii one = calibrate_gate(db, index, classes, o, retrieval::Exclude::kSameSubject, q);
    const GateRadii g = calibrate_gate(db, index, classes, two, retrieval::Exclude::kSameSubject, q);
    EXPECT_DOUBLE_EQ(g.known_radius, one.radius);
    EXPECT_DOUBLE_EQ(g.known_path_radius, one.path_radius);
    std::map<std::string, std::vector<double>> novel_nearest, novel_path;  // per left-out class
    for (size_t ti = 0; ti < db.trials.size(); ++ti) {
      const auto& t = db.trials[ti];
      index::RowRanges ex = retrieval::excluded_rows(db, retrieval::Exclude::kSameSubject,
                                                     retrieval::identity_of(db, static_cast<int>(ti)));
      for (const auto& u : db.trials)
        if (u.label == t.label) ex.add(u.first_row, u.first_row + u.num_rows);
      Recognizer rec(db, index, classes, o, ex);
      for (int64_t r = t.first_row; r < t.first_row + t.num_rows; ++r) {
        const FrameResult& fr = rec.push(db.row(r));
        novel_nearest[t.label].push_back(fr.nearest);
        novel_path[t.label].push_back(fr.best_path);
      }
    }
    ASSERT_EQ(novel_nearest.size(), 2u);
    const double nr = std::min(quantile(novel_nearest["trot"], 0.1), quantile(novel_nearest["walk"], 0.1));
    EXPECT_DOUBLE_EQ(g.novel_radius, nr);
    // Between the sides when the novel one lies beyond, else the known side alone.
    if (g.novel_radius > g.known_radius)
      EXPECT_NEAR(g.radius, std::sqrt(g.known_radius * g.novel_radius), 1e-9 * g.radius);
    else
      EXPECT_DOUBLE_EQ(g.radius, g.known_radius);
    if (g.novel_path_radius > g.known_path_radius)
      EXPECT_NEAR(g.path_radius, std::sqrt(g.known_path_radius * g.novel_path_radius), 1e-9 * g.path_radius);
    else
      EXPECT_DOUBLE_EQ(g.path_radius, g.known_path_radius);
    EXPECT_GT(g.novel_radius, 0);
    two.gate_mix = 0;
    EXPECT_DOUBLE_EQ(calibrate_gate(db, index, classes, two, retrieval::Exclude::kSameSubject, q).radius,
                     one.radius);
    two.gate_novel_quantile = 1;
    EXPECT_FALSE(two.IsValid(nullptr));
  }
  // One subject hidden: leave-one-subject-out is impossible, no gate.
  const index::RowRanges h1 =
      retrieval::excluded_rows(db, retrieval::Exclude::kSameSubject, retrieval::identity_of(db, 0));
  EXPECT_TRUE(calibrate_gate(db, index, classes, o, retrieval::Exclude::kSameSubject, 0.99, h1).empty());
  EXPECT_FALSE(calibrate_gate(db, index, classes, o, retrieval::Exclude::kSameTrial, 0.99, h1).empty());
  EXPECT_THROW(calibrate_gate(db, index, classes, o, retrieval::Exclude::kSameSubject, 1.5), InvalidArgument);
  EXPECT_THROW(calibrate_gate(db, index, classes, o, retrieval::Exclude::kSameSubject, 0.9, {}, 0),
               InvalidArgument);
  o.path_radius = -1;
  EXPECT_FALSE(o.IsValid(nullptr));
}

// The path radius gates LNG paths by their cost alone: a frame whose cheapest voting path
// costs more than path_radius has no LNG votes, and the kNN votes follow `radius` only.
TEST(Gate, PathRadiusGatesPathsByCost) {
  const FeatureDatabase& db = small_db();
  const ClassMap classes = class_map(db);
  const index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  const index::RowRanges excluded =
      retrieval::excluded_rows(db, retrieval::Exclude::kSameSubject, retrieval::identity_of(db, 0));
  RecognizerOptions o;
  o.k = 32;
  o.graph.window = 6;
  const auto& t = db.trials[0];
  std::vector<double> best;
  {
    Recognizer plain(db, index, classes, o, excluded);
    for (int64_t r = t.first_row; r < t.first_row + t.num_rows; ++r)
      best.push_back(plain.push(db.row(r)).best_path);
  }
  std::vector<double> sorted = best;
  std::sort(sorted.begin(), sorted.end());
  o.path_radius = sorted[sorted.size() / 2];  // about half the frames keep a path
  Recognizer gated(db, index, classes, o, excluded);
  int with_votes = 0;
  for (int64_t r = t.first_row; r < t.first_row + t.num_rows; ++r) {
    const FrameResult& fr = gated.push(db.row(r));
    const double b = best[static_cast<size_t>(r - t.first_row)];
    EXPECT_EQ(fr.best_path, b);  // the gate does not change the paths, only who votes
    EXPECT_EQ(fr.votes(Method::kLng).voters > 0, b <= o.path_radius) << r;
    EXPECT_EQ(fr.votes(Method::kKnn).voters, o.k);  // radius 0: no kNN gate
    with_votes += fr.votes(Method::kLng).voters > 0;
  }
  EXPECT_GE(with_votes, static_cast<int>(t.num_rows / 2));
  EXPECT_LT(with_votes, static_cast<int>(t.num_rows));
}

// The LNG votes with the time-warp bound and the path slack, against the graph's own paths
// filtered by the two definitions: a path of L frames advancing A database frames may vote
// when steps / R - 0.5 <= A <= steps R + 0.5 (steps = L - 1), and only when its cost is at most
// (1 + slack) x the cheapest such path's. Queries at the database's speed and twice it (every
// second frame): the bound removes the paths that follow the faster query at twice the rate.
std::vector<int32_t> filtered_lng(const FeatureDatabase& db, const ClassMap& classes,
                                  const retrieval::LngGraph& graph, double warp, double slack) {
  std::vector<const retrieval::LngPath*> eligible;
  double cheapest = std::numeric_limits<double>::infinity();
  for (const retrieval::LngPath& p : graph.paths()) {
    if (p.length < graph.layers()) continue;
    const double steps = p.length - 1;
    const int advance =
        db.row_frame[static_cast<size_t>(p.row)] - db.row_frame[static_cast<size_t>(p.start_row)];
    if (warp > 0 && p.length > 1 && (advance < steps / warp - 0.5 || advance > steps * warp + 0.5)) continue;
    eligible.push_back(&p);
    cheapest = std::min(cheapest, p.cost());
  }
  std::vector<int32_t> counts(static_cast<size_t>(classes.size()), 0);
  for (const retrieval::LngPath* p : eligible)
    if (slack == 0 || p->cost() <= (1 + slack) * cheapest)
      ++counts[static_cast<size_t>(classes.row_class[static_cast<size_t>(p->row)])];
  return counts;
}

TEST(Recognizer, WarpBoundAndPathSlackMatchTheirDefinitions) {
  const FeatureDatabase& db = small_db();
  const ClassMap classes = class_map(db);
  const index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  const index::RowRanges excluded =
      retrieval::excluded_rows(db, retrieval::Exclude::kSameSubject, retrieval::identity_of(db, 0));
  const auto& t = db.trials[0];
  std::map<std::tuple<int, double, double>, int64_t> voters;  // (speed, warp, slack) -> voters
  for (int speed : {1, 2})
    for (double warp : {0.0, 1.5})
      for (double slack : {0.0, 0.25}) {
        RecognizerOptions o;
        o.k = 32;
        o.graph.window = 6;
        o.max_warp = warp;
        o.path_slack = slack;
        Recognizer rec(db, index, classes, o, excluded);
        retrieval::LngGraph graph(db, o.graph);
        for (int64_t r = t.first_row; r < t.first_row + t.num_rows; r += speed) {
          const FrameResult& fr = rec.push(db.row(r));
          graph.push(
              index::brute_force_knn(db.values().data(), db.rows(), db.dim(), db.row(r), o.k, &excluded));
          ASSERT_EQ(fr.votes(Method::kLng).counts, filtered_lng(db, classes, graph, warp, slack))
              << "speed " << speed << " warp " << warp << " slack " << slack << " row " << r;
          voters[{speed, warp, slack}] += fr.votes(Method::kLng).voters;
        }
      }
  auto v = [&](int speed, double warp, double slack) { return voters.at({speed, warp, slack}); };
  // At the database's speed the bound keeps most paths; at twice it, it removes most.
  EXPECT_GT(v(1, 1.5, 0.0), v(1, 0.0, 0.0) * 8 / 10);
  EXPECT_LT(v(2, 1.5, 0.0), v(2, 0.0, 0.0) / 2);
  // The slack only removes voters.
  EXPECT_LT(v(1, 0.0, 0.25), v(1, 0.0, 0.0));
  EXPECT_GT(v(1, 0.0, 0.25), 0);
}

// posvel (the combined feature set): positions and velocities x kPosVelSeconds side by
// side, offline and in the stream.
TEST(PosVel, LayoutValuesAndStream) {
  EXPECT_EQ(features::parse_feature_set("posvel"), features::FeatureSet::kPosVel);
  EXPECT_EQ(features::feature_set_name(features::FeatureSet::kPosVel), "posvel");
  EXPECT_EQ(features::feature_dim(features::FeatureSet::kPosVel), 30);
  const features::FeatureLayout layout = features::feature_layout(features::FeatureSet::kPosVel);
  ASSERT_EQ(layout.dim, 30);
  ASSERT_EQ(layout.names.size(), 30u);
  EXPECT_EQ(layout.names[15], "head_vx");
  EXPECT_EQ(layout.names[29], "rh_vz");
  EXPECT_EQ(layout.unit, "mm");
  EXPECT_FLOAT_EQ(layout.scale[0], 1.0f);
  EXPECT_FLOAT_EQ(layout.scale[20], 0.1f);

  synth::SynthOptions so;
  so.seconds = 1.0;
  so.markerset = "horse-vhdc";
  const Motion m = synth::generate_trial(so, 0, synth::Gait::kTrot, 1).motion;
  const MarkerSet set = builtin_markerset("horse-vhdc");
  const auto pos = features::compute_features(m, set, features::FeatureSet::kPos);
  const auto vel = features::compute_features(m, set, features::FeatureSet::kVel);
  const auto pv = features::compute_features(m, set, features::FeatureSet::kPosVel);
  ASSERT_EQ(pv.dim(), 30);
  ASSERT_EQ(pv.frames, m.num_frames);
  EXPECT_EQ(pv.num_valid(), m.num_frames);
  for (int64_t f = 0; f < pv.frames; ++f)
    for (int d = 0; d < 15; ++d) {
      ASSERT_EQ(pv.row(f)[d], pos.row(f)[d]);
      ASSERT_EQ(pv.row(f)[15 + d], static_cast<float>(vel.row(f)[d] * features::kPosVelSeconds));
    }
  // Trotting hooves move at metres per second: the velocity half is of the order of the
  // position half (hundreds of mm), not ten times larger.
  double sp = 0, sv = 0;
  for (int64_t f = 0; f < pv.frames; ++f)
    for (int d = 0; d < 15; ++d) sp += std::abs(pv.row(f)[d]), sv += std::abs(pv.row(f)[15 + d]);
  EXPECT_GT(sv, 0.1 * sp);
  EXPECT_LT(sv, 3.0 * sp);

  // The stream: 120 Hz in, 30 Hz out; posvel = the pos stream next to the vel stream x 0.1.
  StreamFeatures sp_pos(set, features::FeatureSet::kPos, 120, 30),
      sp_vel(set, features::FeatureSet::kVel, 120, 30), sp_pv(set, features::FeatureSet::kPosVel, 120, 30);
  std::vector<std::vector<float>> a, b, c;
  const size_t cols = static_cast<size_t>(sp_pv.columns());
  ASSERT_EQ(cols, m.markers.size() * 3);
  for (int64_t f = 0; f < m.num_frames; ++f) {
    std::span<const float> frame(m.xyz.data() + f * static_cast<int64_t>(cols), cols);
    sp_pos.add(frame, [&](const float* x) { a.emplace_back(x, x + 15); });
    sp_vel.add(frame, [&](const float* x) { b.emplace_back(x, x + 15); });
    sp_pv.add(frame, [&](const float* x) { c.emplace_back(x, x + 30); });
  }
  ASSERT_EQ(c.size(), 30u);  // 1 s at 30 Hz
  ASSERT_EQ(a.size(), c.size());
  EXPECT_TRUE(std::isnan(c[0][0]));  // no velocity before the second frame
  for (size_t j = 1; j < c.size(); ++j)
    for (int d = 0; d < 15; ++d) {
      ASSERT_EQ(c[j][static_cast<size_t>(d)], a[j][static_cast<size_t>(d)]);
      ASSERT_NEAR(c[j][static_cast<size_t>(15 + d)], b[j][static_cast<size_t>(d)] * 0.1, 1e-2);
    }
}

}  // namespace
}  // namespace quadmotion::recognition
