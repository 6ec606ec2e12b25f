// The lazy neighbourhood graph against an exhaustive dynamic programme over all database
// frames (explicit edges, no binary search), against full path enumeration on tiny data,
// and on the real VHDC trials.
#include "quadmotion/lng.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "quadmotion/error.hpp"
#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/markerset.hpp"
#include "test_support.hpp"

namespace qf = quadmotion::features;
namespace qi = quadmotion::index;
namespace qr = quadmotion::retrieval;

namespace {

constexpr int kDim = 15;

// A smooth random walk of `frames` feature rows (a stand-in for one trial's features).
qf::FeatureMatrix walk(int64_t frames, uint32_t seed, double step = 10.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, step);
  qf::FeatureMatrix fm;
  fm.layout = qf::feature_layout(qf::FeatureSet::kPos);
  fm.fps = 30;
  fm.frames = frames;
  fm.values.resize(static_cast<size_t>(frames * kDim));
  fm.valid.assign(static_cast<size_t>(frames), 1);
  double x[kDim] = {}, v[kDim] = {};
  for (int64_t f = 0; f < frames; ++f)
    for (int d = 0; d < kDim; ++d) {
      v[d] = 0.8 * v[d] + n(rng);
      x[d] += v[d];
      fm.values[static_cast<size_t>(f * kDim + d)] = static_cast<float>(x[d]);
    }
  return fm;
}

qf::FeatureDatabase make_db(int trials, int64_t frames, uint32_t seed) {
  qf::FeatureDatabase db;
  for (int t = 0; t < trials; ++t) {
    qf::FeatureTrial info;
    info.id = 100 + t;
    info.name = "t" + std::to_string(t);
    info.session = t % 2 ? "S2" : "S1";
    info.subject = t < 2 ? "A" : "B";
    info.label = t % 2 ? "trot" : "walk";
    db.add(walk(frames, seed + static_cast<uint32_t>(t)), info, frames, 30);
  }
  return db;
}

// A query made of database rows [first, first + stride * m) of one trial, every
// `stride`-th row, plus Gaussian noise.
qf::FeatureMatrix query_from(const qf::FeatureDatabase& db, int64_t first, int m, int stride, double noise,
                             uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise);
  qf::FeatureMatrix q;
  q.layout = db.layout();
  q.fps = 30;
  q.frames = m;
  q.valid.assign(static_cast<size_t>(m), 1);
  for (int i = 0; i < m; ++i)
    for (int d = 0; d < kDim; ++d)
      q.values.push_back(db.row(first + static_cast<int64_t>(i) * stride)[d] +
                         static_cast<float>(noise > 0 ? n(rng) : 0));
  return q;
}

// ---- the exhaustive reference ----
struct RefPath {
  double total = 0;
  int length = 0;
  int64_t start = 0;
};

// Node sets per query frame (each sorted by row), with their distances. Predecessors are
// found by scanning every node of the previous layer and testing the edge definition
// directly; the choice rule is the documented one (longest, then smallest total, then row).
std::vector<std::map<int64_t, RefPath>> exhaustive(const qf::FeatureDatabase& db,
                                                   const std::vector<std::vector<qi::Neighbour>>& sets,
                                                   int s_max, bool zero) {
  std::vector<std::map<int64_t, RefPath>> layers;
  for (size_t i = 0; i < sets.size(); ++i) {
    std::map<int64_t, RefPath> cur;
    for (const auto& node : sets[i]) {
      const RefPath* best = nullptr;
      int64_t best_row = -1;
      if (i > 0)
        for (const auto& [m, path] : layers[i - 1]) {
          if (db.row_trial[m] != db.row_trial[node.row]) continue;
          const int step = db.row_frame[node.row] - db.row_frame[m];
          if (step > s_max || step < (zero ? 0 : 1)) continue;
          if (!best || path.length > best->length ||
              (path.length == best->length && path.total < best->total) ||
              (path.length == best->length && path.total == best->total && m < best_row)) {
            best = &path;
            best_row = m;
          }
        }
      RefPath p;
      if (best) {
        p = {best->total + node.distance, best->length + 1, best->start};
      } else {
        p = {node.distance, 1, node.row};
      }
      cur[node.row] = p;
    }
    layers.push_back(std::move(cur));
  }
  return layers;
}

// Every database row as a node of every layer ("all database frames").
std::vector<std::vector<qi::Neighbour>> all_rows(const qf::FeatureDatabase& db, const qf::FeatureMatrix& q) {
  std::vector<std::vector<qi::Neighbour>> sets(static_cast<size_t>(q.frames));
  for (int64_t i = 0; i < q.frames; ++i)
    for (int64_t r = 0; r < db.rows(); ++r)
      sets[i].push_back({r, std::sqrt(qi::squared_distance(q.row(i), db.row(r), kDim))});
  return sets;
}

std::vector<std::vector<qi::Neighbour>> knn_sets(const qf::FeatureDatabase& db, const qf::FeatureMatrix& q,
                                                 int k) {
  std::vector<std::vector<qi::Neighbour>> sets;
  for (int64_t i = 0; i < q.frames; ++i) {
    auto s = qi::brute_force_knn(db.values().data(), db.rows(), kDim, q.row(i), k);
    std::sort(s.begin(), s.end(), [](auto& a, auto& b) { return a.row < b.row; });
    sets.push_back(s);
  }
  return sets;
}

// Matches from the reference: full-length paths at the last layer, by cost; a path within
// `gap` frames of (or overlapping) a kept match of its trial merges into the cheapest such.
std::vector<qr::MotionMatch> reference_matches(const qf::FeatureDatabase& db,
                                               const std::vector<std::map<int64_t, RefPath>>& layers, int top,
                                               int gap = qr::LngOptions{}.merge_gap) {
  std::vector<qr::MotionMatch> cands;
  const int m = static_cast<int>(layers.size());
  for (const auto& [row, p] : layers.back()) {
    if (p.length < m) continue;
    qr::MotionMatch mm;
    mm.trial_index = db.row_trial[row];
    mm.trial = db.trials[mm.trial_index].id;
    mm.start = db.row_frame[p.start];
    mm.end = db.row_frame[row];
    mm.cost = p.total / p.length;
    mm.length = p.length;
    cands.push_back(mm);
  }
  std::sort(cands.begin(), cands.end(), [](auto& a, auto& b) {
    return std::tie(a.cost, a.trial_index, a.start, a.end) < std::tie(b.cost, b.trial_index, b.start, b.end);
  });
  std::vector<qr::MotionMatch> out;
  for (const auto& c : cands) {
    qr::MotionMatch* into = nullptr;  // `out` is by cost: the first one in reach is the cheapest
    for (auto& o : out)
      if (!into && o.trial_index == c.trial_index && o.start <= c.end + gap + 1 && c.start <= o.end + gap + 1)
        into = &o;
    if (into) {
      ++into->merged;
      into->merged_adjacent += !(into->start <= c.end && c.start <= into->end);
    } else if (top == 0 || static_cast<int>(out.size()) < top) {
      out.push_back(c);
    }
  }
  return out;
}

void expect_same_matches(const std::vector<qr::MotionMatch>& got, const std::vector<qr::MotionMatch>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].trial, want[i].trial) << i;
    EXPECT_EQ(got[i].start, want[i].start) << i;
    EXPECT_EQ(got[i].end, want[i].end) << i;
    EXPECT_EQ(got[i].length, want[i].length) << i;
    EXPECT_DOUBLE_EQ(got[i].cost, want[i].cost) << i;
    EXPECT_EQ(got[i].merged, want[i].merged) << i;
    EXPECT_EQ(got[i].merged_adjacent, want[i].merged_adjacent) << i;
  }
}

}  // namespace

TEST(Lng, AllFramesAsNodesEqualsExhaustiveProgramme) {
  const auto db = make_db(4, 80, 1);
  for (int stride : {1, 2, 3}) {
    const auto q = query_from(db, 80 + 10, 12, stride, 3.0, 7);  // trial 1 from frame 10
    const auto sets = all_rows(db, q);
    const auto ref = exhaustive(db, sets, 3, false);
    qr::LngOptions o;
    o.k = static_cast<int>(db.rows());
    o.top = 0;
    const auto res = qr::search_motion(db, sets, o);
    expect_same_matches(res.matches, reference_matches(db, ref, 0));
    ASSERT_FALSE(res.matches.empty());
    // The best match is the segment the query was cut from.
    EXPECT_EQ(res.matches[0].trial, 101);
    EXPECT_EQ(res.matches[0].start, 10);
    EXPECT_EQ(res.matches[0].end, 10 + 11 * stride);
    EXPECT_LT(res.matches[0].cost, 3.0 * std::sqrt(15.0) * 1.5);
    // Every path of the graph equals the reference node by node.
    qr::LngGraph g(db, {3, false, 0});
    for (const auto& s : sets) g.push(s);
    ASSERT_EQ(g.paths().size(), ref.back().size());
    for (const auto& p : g.paths()) {
      const auto& r = ref.back().at(p.row);
      ASSERT_EQ(p.length, r.length) << p.row;
      ASSERT_EQ(p.start_row, r.start) << p.row;
      ASSERT_DOUBLE_EQ(p.total, r.total) << p.row;
    }
  }
}

TEST(Lng, KnnGraphEqualsExhaustiveOnTheSameNodes) {
  const auto db = make_db(5, 120, 11);
  for (int k : {1, 8, 64, 256}) {
    for (bool zero : {false, true}) {
      const auto q = query_from(db, 2 * 120 + 30, 20, 2, 8.0, 3);
      const auto sets = knn_sets(db, q, k);
      qr::LngOptions o;
      o.k = k;
      o.top = 20;
      o.graph.allow_zero_step = zero;
      const auto res = qr::search_motion(db, sets, o);
      const auto ref = exhaustive(db, sets, 3, zero);
      expect_same_matches(res.matches, reference_matches(db, ref, 20));
      // search_motion with the index computes the same kNN sets itself.
      qi::KnnIndex index(db.values().data(), db.rows(), kDim);
      expect_same_matches(qr::search_motion(db, index, q, o).matches, res.matches);
      // Other merge distances, with and without a top.
      for (int gap : {-1, 0, 12})
        for (int top : {0, 5}) {
          o.merge_gap = gap;
          o.top = top;
          expect_same_matches(qr::search_motion(db, sets, o).matches, reference_matches(db, ref, top, gap));
        }
    }
  }
}

TEST(Lng, DynamicProgrammeFindsTheCheapestFullPath) {
  // Tiny: 2 trials x 6 frames, 4 query frames; enumerate all 12^4 row sequences.
  const auto db = make_db(2, 6, 21);
  const auto q = query_from(db, 1, 4, 1, 15.0, 5);
  const auto sets = all_rows(db, q);
  qr::LngGraph g(db, {2, false, 0});
  for (const auto& s : sets) g.push(s);
  const int64_t n = db.rows();
  std::map<int64_t, double> best;  // end row -> cheapest total of a 4-frame path
  for (int64_t a = 0; a < n; ++a)
    for (int64_t b = 0; b < n; ++b)
      for (int64_t c = 0; c < n; ++c)
        for (int64_t d = 0; d < n; ++d) {
          const int64_t p[4] = {a, b, c, d};
          bool ok = true;
          double total = 0;
          for (int i = 0; i < 4 && ok; ++i) {
            total += sets[i][p[i]].distance;
            if (i > 0) {
              const int step = db.row_frame[p[i]] - db.row_frame[p[i - 1]];
              ok = db.row_trial[p[i]] == db.row_trial[p[i - 1]] && step >= 1 && step <= 2;
            }
          }
          if (ok && (!best.count(d) || total < best[d])) best[d] = total;
        }
  int full = 0;
  for (const auto& p : g.paths()) {
    if (p.length == 4) {
      ++full;
      ASSERT_TRUE(best.count(p.row));
      EXPECT_NEAR(p.total, best[p.row], 1e-9) << p.row;
    } else {
      EXPECT_FALSE(best.count(p.row)) << p.row;
    }
  }
  EXPECT_EQ(full, static_cast<int>(best.size()));
  EXPECT_GT(full, 4);
}

// Gap tolerance: a layer whose kNN set lacks the continuation is bridged with max_gap >= 1;
// the skipped frame counts in the length and adds that layer's farthest distance.
TEST(Lng, GapBridgesAMissingContinuation) {
  const auto db = make_db(2, 20, 5);
  // Layers 0..4 hold frames 2..6 of trial 0 (rows 2..6), except layer 2, which holds only
  // two rows of trial 1 (20 + 3 and 20 + 9).
  std::vector<std::vector<qi::Neighbour>> sets(5);
  for (int i = 0; i < 5; ++i) {
    if (i == 2)
      sets[i] = {{23, 4.0f}, {29, 7.5f}};
    else
      sets[i] = {{2 + i, 1.0f + i}};
  }
  auto newest = [&](int gap) {
    qr::LngGraphOptions o;
    o.s_max = 3;
    o.max_gap = gap;
    qr::LngGraph g(db, o);
    for (const auto& set : sets) g.push(set);
    EXPECT_EQ(g.paths().size(), 1u);
    return g.paths()[0];
  };
  const auto plain = newest(0);
  EXPECT_EQ(plain.length, 2);  // layers 3 and 4 only
  EXPECT_EQ(plain.start_row, 5);
  const auto bridged = newest(1);
  EXPECT_EQ(bridged.length, 5);
  EXPECT_EQ(bridged.start_row, 2);
  EXPECT_DOUBLE_EQ(bridged.total, 1.0 + 2.0 + 7.5 + 4.0 + 5.0);  // layer 2 adds its farthest, 7.5
  // A gap of two frames needs max_gap 2.
  sets[3] = {{25, 3.0f}};
  EXPECT_EQ(newest(1).length, 1);
  const auto two = newest(2);
  EXPECT_EQ(two.length, 5);
  EXPECT_DOUBLE_EQ(two.total, 1.0 + 2.0 + 7.5 + 3.0 + 5.0);
  qr::LngGraphOptions bad;
  bad.max_gap = -1;
  EXPECT_THROW(qr::LngGraph(db, bad), quadmotion::InvalidArgument);
}

// With every row a node a path never needs a gap: max_gap changes no path.
TEST(Lng, GapChangesNothingWhenEveryRowIsANode) {
  const auto db = make_db(4, 80, 1);
  const auto q = query_from(db, 80 + 10, 12, 2, 3.0, 7);
  const auto sets = all_rows(db, q);
  const auto ref = exhaustive(db, sets, 3, false);
  for (int gap : {1, 2}) {
    qr::LngGraphOptions o;
    o.max_gap = gap;
    qr::LngGraph g(db, o);
    for (const auto& s : sets) g.push(s);
    ASSERT_EQ(g.paths().size(), ref.back().size());
    for (const auto& p : g.paths()) {
      const auto& r = ref.back().at(p.row);
      ASSERT_EQ(p.length, r.length) << p.row;
      ASSERT_EQ(p.start_row, r.start) << p.row;
      ASSERT_DOUBLE_EQ(p.total, r.total) << p.row;
    }
  }
}

TEST(Lng, SkippedFramesWidenStepsButNeverJoinTrials) {
  // One trial with frames 5 and 6 missing: an edge 4 -> 7 is a step of 3 frames (allowed
  // with s_max 3, not with 2) although the rows are adjacent.
  qf::FeatureMatrix fm = walk(12, 3);
  fm.valid[5] = fm.valid[6] = 0;
  qf::FeatureDatabase db;
  db.add(fm, {.id = 1, .name = "gappy"}, 12, 30);
  db.add(walk(12, 4), {.id = 2, .name = "other"}, 12, 30);
  ASSERT_EQ(db.rows(), 22);
  ASSERT_EQ(db.trials[0].skipped, 2);
  // Query: frames 3, 4, 7, 8 of the gappy trial exactly.
  qf::FeatureMatrix q;
  q.layout = db.layout();
  q.frames = 4;
  q.valid.assign(4, 1);
  for (int f : {3, 4, 7, 8})
    q.values.insert(q.values.end(), db.row(db.row_of(0, f)), db.row(db.row_of(0, f)) + kDim);
  const auto sets = all_rows(db, q);
  qr::LngOptions o;
  o.k = 22;
  o.graph.s_max = 3;
  auto res = qr::search_motion(db, sets, o);
  ASSERT_FALSE(res.matches.empty());
  EXPECT_EQ(res.matches[0].trial, 1);
  EXPECT_EQ(res.matches[0].start, 3);
  EXPECT_EQ(res.matches[0].end, 8);
  EXPECT_DOUBLE_EQ(res.matches[0].cost, 0.0);
  o.graph.s_max = 2;
  res = qr::search_motion(db, sets, o);
  for (const auto& m : res.matches) EXPECT_FALSE(m.trial == 1 && m.start == 3 && m.end == 8);
  // Rows 9 (last of trial 0) and 10 (first of trial 1) are adjacent but never connected.
  qr::LngGraph g(db, {3, false, 0});
  g.push(std::vector<qi::Neighbour>{{9, 0.f}});
  g.push(std::vector<qi::Neighbour>{{10, 0.f}});
  ASSERT_EQ(g.paths().size(), 1u);
  EXPECT_EQ(g.paths()[0].length, 1);
}

TEST(Lng, ZeroStepFindsSlowerPlayback) {
  const auto db = make_db(3, 60, 31);
  // The query plays trial 2 at half speed: every frame twice.
  qf::FeatureMatrix q;
  q.layout = db.layout();
  q.frames = 16;
  q.valid.assign(16, 1);
  for (int i = 0; i < 16; ++i) {
    const float* r = db.row(120 + 20 + i / 2);
    q.values.insert(q.values.end(), r, r + kDim);
  }
  qi::KnnIndex index(db.values().data(), db.rows(), kDim);
  qr::LngOptions o;
  o.k = 8;
  auto res = qr::search_motion(db, index, q, o);
  const bool found_without = !res.matches.empty() && res.matches[0].cost == 0.0;
  EXPECT_FALSE(found_without);
  o.graph.allow_zero_step = true;
  res = qr::search_motion(db, index, q, o);
  ASSERT_FALSE(res.matches.empty());
  EXPECT_EQ(res.matches[0].trial, 102);
  EXPECT_EQ(res.matches[0].start, 20);
  EXPECT_EQ(res.matches[0].end, 27);
  EXPECT_DOUBLE_EQ(res.matches[0].cost, 0.0);
}

TEST(Lng, OverlapSuppressionTopAndOrder) {
  const auto db = make_db(4, 200, 41);
  const auto q = query_from(db, 200 + 50, 15, 1, 20.0, 9);
  qi::KnnIndex index(db.values().data(), db.rows(), kDim);
  qr::LngOptions o;
  o.k = 256;
  o.top = 0;
  const auto all = qr::search_motion(db, index, q, o);
  ASSERT_GT(all.matches.size(), 1u);
  EXPECT_GT(all.full_paths, static_cast<int64_t>(all.matches.size()));  // overlapping paths were merged
  // Without a top every full path is returned or merged into one that is.
  EXPECT_EQ(all.full_paths, static_cast<int64_t>(all.matches.size()) + all.merged);
  int64_t merged = 0;
  for (const auto& m : all.matches) merged += m.merged;
  EXPECT_EQ(merged, all.merged);
  for (size_t i = 0; i < all.matches.size(); ++i) {
    const auto& a = all.matches[i];
    EXPECT_EQ(a.length, 15);
    EXPECT_GE(a.end - a.start, 14);      // at least one frame per query frame
    EXPECT_LE(a.end - a.start, 14 * 3);  // at most s_max
    if (i > 0) {
      EXPECT_LE(all.matches[i - 1].cost, a.cost);
    }
    for (size_t j = 0; j < i; ++j) {
      const auto& b = all.matches[j];
      // Kept matches of one trial are more than merge_gap frames apart.
      const int gap = o.merge_gap;
      EXPECT_FALSE(a.trial == b.trial && a.start <= b.end + gap + 1 && b.start <= a.end + gap + 1)
          << i << " is within " << gap << " frames of " << j;
    }
  }
  o.top = 2;
  const auto two = qr::search_motion(db, index, q, o);
  ASSERT_EQ(two.matches.size(), 2u);
  EXPECT_EQ(two.matches[0].start, all.matches[0].start);
  EXPECT_EQ(two.matches[1].start, all.matches[1].start);
  // A shorter required length admits more (shorter) paths.
  o.top = 0;
  o.min_length = 5;
  EXPECT_GT(qr::search_motion(db, index, q, o).full_paths, all.full_paths);
}

TEST(Lng, NearAdjacentMatchesMergeIntoOneStretch) {
  // One trial holds the query's 10 rows three times: at rows 0-9, again at 12-21 (two
  // filler rows between: near-adjacent) and at 60-69 (far). Every other row is far away.
  const qf::FeatureMatrix pattern = walk(10, 61);
  const qf::FeatureMatrix filler = walk(100, 62, 40.0);
  qf::FeatureMatrix fm = filler;
  for (int64_t f = 0; f < fm.frames; ++f)
    for (int d = 0; d < kDim; ++d) fm.values[static_cast<size_t>(f * kDim + d)] += 1e5f;
  for (int64_t at : {0, 12, 60})
    std::copy(pattern.values.begin(), pattern.values.end(), fm.values.begin() + at * kDim);
  qf::FeatureDatabase db;
  db.add(fm, {.id = 7, .name = "repeats"}, fm.frames, 30);
  qi::KnnIndex index(db.values().data(), db.rows(), kDim);
  qr::LngOptions o;
  o.k = 3;  // exactly the three copies of each query row
  o.top = 0;
  o.merge_gap = -1;  // overlapping only: three matches
  auto res = qr::search_motion(db, index, pattern, o);
  ASSERT_EQ(res.full_paths, 3);
  ASSERT_EQ(res.matches.size(), 3u);
  EXPECT_EQ(res.merged, 0);
  o.merge_gap = 1;  // the gap is 2 frames: still apart
  EXPECT_EQ(qr::search_motion(db, index, pattern, o).matches.size(), 3u);
  o.merge_gap = 2;
  res = qr::search_motion(db, index, pattern, o);
  ASSERT_EQ(res.matches.size(), 2u);
  EXPECT_EQ(res.merged, 1);
  // All three are exact (cost 0); ties go by start, so the first copy absorbs the second.
  std::map<int64_t, qr::MotionMatch> by_start;
  for (const auto& m : res.matches) by_start[m.start] = m;
  ASSERT_EQ(by_start.count(0), 1u);
  ASSERT_EQ(by_start.count(60), 1u);
  EXPECT_EQ(by_start[0].end, 9);
  EXPECT_EQ(by_start[0].merged, 1);
  EXPECT_EQ(by_start[0].merged_adjacent, 1);
  EXPECT_EQ(by_start[60].merged, 0);
  EXPECT_DOUBLE_EQ(by_start[0].cost, 0.0);
  // The default (3 frames) merges them too; a negative gap below -1 is refused.
  o.merge_gap = qr::LngOptions{}.merge_gap;
  EXPECT_EQ(qr::search_motion(db, index, pattern, o).matches.size(), 2u);
  o.merge_gap = -2;
  EXPECT_THROW(qr::search_motion(db, index, pattern, o), quadmotion::InvalidArgument);
}

TEST(Lng, ExclusionsKeepTheQueryFromFindingItself) {
  const auto db = make_db(4, 100, 51);               // t0 walk S1 A, t1 trot S2 A, t2 walk S1 B, t3 trot S2 B
  const auto q = query_from(db, 10, 10, 1, 0.0, 1);  // exactly trial 0, frames 10..19
  qi::KnnIndex index(db.values().data(), db.rows(), kDim);
  qr::LngOptions o;
  o.k = 64;
  auto res = qr::search_motion(db, index, q, o, qr::identity_of(db, 0));
  ASSERT_FALSE(res.matches.empty());
  EXPECT_EQ(res.matches[0].trial, 100);
  EXPECT_DOUBLE_EQ(res.matches[0].cost, 0.0);
  auto check = [&](qr::Exclude e, std::vector<int64_t> forbidden) {
    o.exclude = e;
    o.k = 300;
    o.top = 0;
    res = qr::search_motion(db, index, q, o, qr::identity_of(db, 0));
    EXPECT_FALSE(res.matches.empty()) << qr::exclude_name(e);
    for (const auto& m : res.matches)
      for (int64_t t : forbidden) EXPECT_NE(m.trial, t) << qr::exclude_name(e);
  };
  check(qr::Exclude::kSameTrial, {100});
  check(qr::Exclude::kSameSession, {100});  // S1 of subject B (trial 102) is another session
  check(qr::Exclude::kSameSubject, {100, 101});
  // The session rule: subject A's S1 only.
  const auto ex = qr::excluded_rows(db, qr::Exclude::kSameSession, qr::identity_of(db, 0));
  ASSERT_EQ(ex.ranges.size(), 1u);
  EXPECT_EQ(ex.ranges[0], (std::pair<int64_t, int64_t>(0, 100)));
  const auto subj = qr::excluded_rows(db, qr::Exclude::kSameSubject, {-1, "", "B"});
  ASSERT_EQ(subj.ranges.size(), 1u);
  EXPECT_EQ(subj.ranges[0], (std::pair<int64_t, int64_t>(200, 400)));
  EXPECT_EQ(qr::parse_exclude("same-session"), qr::Exclude::kSameSession);
  EXPECT_THROW(qr::parse_exclude("same-horse"), quadmotion::InvalidArgument);
}

TEST(Lng, WindowedGraphEqualsAFreshGraphOverTheLastSets) {
  const auto db = make_db(3, 150, 61);
  const auto q = query_from(db, 150 + 20, 25, 2, 10.0, 2);
  const auto sets = knn_sets(db, q, 64);
  qr::LngGraph windowed(db, {3, false, 10});
  for (size_t t = 0; t < sets.size(); ++t) {
    windowed.push(sets[t]);
    EXPECT_EQ(windowed.layers(), std::min<int>(static_cast<int>(t) + 1, 10));
    qr::LngGraph fresh(db, {3, false, 0});
    for (size_t j = t >= 9 ? t - 9 : 0; j <= t; ++j) fresh.push(sets[j]);
    const auto a = windowed.paths(), b = fresh.paths();
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i].row, b[i].row);
      ASSERT_EQ(a[i].length, b[i].length);
      ASSERT_EQ(a[i].start_row, b[i].start_row);
      ASSERT_DOUBLE_EQ(a[i].total, b[i].total);
      ASSERT_LE(a[i].length, 10);
    }
    // The first frame votes like plain kNN: every node is a path of length 1.
    if (t == 0) {
      EXPECT_EQ(windowed.count_paths(1), static_cast<int64_t>(sets[0].size()));
    }
  }
  // The query is trial 1 played at double speed: full-window paths exist at the end.
  EXPECT_GT(windowed.count_paths(10), 0);
  windowed.reset();
  EXPECT_EQ(windowed.frames_pushed(), 0);
  EXPECT_TRUE(windowed.paths().empty());
}

TEST(Lng, BadInput) {
  const auto db = make_db(2, 50, 71);
  qi::KnnIndex index(db.values().data(), db.rows(), kDim);
  auto q = query_from(db, 0, 5, 1, 0.0, 1);
  qr::LngOptions o;
  o.k = 0;
  EXPECT_THROW(qr::search_motion(db, index, q, o), quadmotion::InvalidArgument);
  o.k = 10;
  o.graph.s_max = 0;
  EXPECT_THROW(qr::search_motion(db, index, q, o), quadmotion::InvalidArgument);
  o.graph.s_max = 3;
  q.valid[2] = 0;
  try {
    qr::search_motion(db, index, q, o);
    FAIL() << "an invalid query frame must throw";
  } catch (const quadmotion::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("query frame 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(qr::LngGraph(db, {3, false, -1}), quadmotion::InvalidArgument);
}

namespace {
// The VHDC trials of session M1 (sorted by name) as the database and the M2 walk1 trial as
// the query.
void load_vhdc(const std::filesystem::path& dir, std::vector<quadmotion::Motion>& motions,
               quadmotion::Motion& query_motion) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".csv") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const auto& path : files) {
    const std::string name = path.filename().string();
    auto m = quadmotion::io::read_marker_csv(path);
    m.meta.name = path.stem().string();
    m.meta.label = name.find("walk") != std::string::npos ? "walk" : "trot";
    if (name.find("_M1_") != std::string::npos) motions.push_back(m);
    if (name.find("_M2_walk1") != std::string::npos) query_motion = m;
  }
  ASSERT_EQ(motions.size(), 6u);
  ASSERT_GT(query_motion.num_frames, 0);
}
}  // namespace

TEST(Lng, RealVhdcWalkQueryFindsWalks) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  // Database: session M1 at 30 Hz; query: one stride-long second of an M2 walk.
  std::vector<quadmotion::Motion> motions;
  quadmotion::Motion query_motion;
  ASSERT_NO_FATAL_FAILURE(load_vhdc(dir, motions, query_motion));
  const auto& set = quadmotion::builtin_markerset("horse-vhdc");
  for (auto fs : {qf::FeatureSet::kPos, qf::FeatureSet::kVel}) {
    qf::FeatureOptions fo;
    fo.set = fs;
    fo.fps = 30;
    const auto db = qf::build_feature_database(motions, set, fo);
    EXPECT_NEAR(static_cast<double>(db.rows()), 1800.0, 6.0);
    qi::KnnIndex index(db.values().data(), db.rows(), db.dim());
    auto q = qf::query_features(query_motion, set, fo);
    // Frames 60..89 at 30 Hz (2 s to 3 s).
    qf::FeatureMatrix seg = q;
    seg.frames = 30;
    seg.values.assign(q.row(60), q.row(90));
    seg.valid.assign(30, 1);
    qr::LngOptions o;
    o.k = 256;
    o.top = 5;
    const auto res = qr::search_motion(db, index, seg, o);
    ASSERT_GE(res.matches.size(), 3u) << qf::feature_set_name(fs);
    for (const auto& m : res.matches) {
      EXPECT_EQ(db.trials[m.trial_index].label, "walk")
          << qf::feature_set_name(fs) << " " << db.trials[m.trial_index].name;
      // Frames are reported in the 60 Hz trial's own numbers: about 2 s of 60 Hz frames
      // for a 1 s query at 1x to 3x speed.
      EXPECT_GE(m.end - m.start, 58);
      EXPECT_LE(m.end - m.start, 29 * 3 * 2 + 1);
      EXPECT_LT(m.end, 600);
    }
  }
}

TEST(Lng, RealVhdcNearAdjacentMatchesMerge) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  // Database: session M1 at 30 Hz; query: the first 2 s (about two strides) of the M2 walk1.
  // On the treadmill walks the query matches every stride, so the matches of a trial tile it:
  // without merging, consecutive matches are 0-1 frames apart.
  std::vector<quadmotion::Motion> motions;
  quadmotion::Motion query_motion;
  ASSERT_NO_FATAL_FAILURE(load_vhdc(dir, motions, query_motion));
  qf::FeatureOptions fo;
  fo.fps = 30;
  const auto& set = quadmotion::builtin_markerset("horse-vhdc");
  const auto db = qf::build_feature_database(motions, set, fo);
  qi::KnnIndex index(db.values().data(), db.rows(), db.dim());
  auto q = qf::query_features(query_motion, set, fo);
  q.frames = 61;
  q.values.resize(static_cast<size_t>(61 * db.dim()));
  q.valid.assign(61, 1);
  qr::LngOptions o;
  o.top = 0;
  o.merge_gap = -1;
  const auto tight = qr::search_motion(db, index, q, o);
  o.merge_gap = qr::LngOptions{}.merge_gap;
  const auto merged = qr::search_motion(db, index, q, o);
  ASSERT_GT(tight.full_paths, 0);
  EXPECT_EQ(tight.full_paths, merged.full_paths);
  int64_t adjacent_tight = 0, adjacent = 0, walks_hit = 0;
  for (const auto& m : tight.matches) adjacent_tight += m.merged_adjacent;
  for (const auto& m : merged.matches) adjacent += m.merged_adjacent;
  for (const auto* r : {&tight, &merged}) {
    EXPECT_EQ(r->full_paths, static_cast<int64_t>(r->matches.size()) + r->merged);
    for (const auto& m : r->matches)
      EXPECT_EQ(db.trials[m.trial_index].label, "walk") << db.trials[m.trial_index].name;
  }
  EXPECT_EQ(adjacent_tight, 0);
  EXPECT_GT(adjacent, 0);
  EXPECT_LT(merged.matches.size(), tight.matches.size());
  // Measured: 108 full paths, 9 matches without merging, 6 with the default gap.
  EXPECT_EQ(tight.full_paths, 108);
  EXPECT_EQ(tight.matches.size(), 9u);
  EXPECT_EQ(merged.matches.size(), 6u);
  // Kept matches of one trial are more than merge_gap rows (frames at 30 Hz) apart.
  const int64_t gap = o.merge_gap;
  for (const auto& a : merged.matches)
    for (const auto& b : merged.matches)
      if (&a != &b && a.trial == b.trial) {
        EXPECT_TRUE(a.first_row > b.last_row + gap + 1 || b.first_row > a.last_row + gap + 1);
      }
  // Merging never hides a walk trial: each of the three keeps a match.
  for (const auto& t : db.trials)
    if (t.label == "walk")
      walks_hit += std::any_of(merged.matches.begin(), merged.matches.end(),
                               [&](const qr::MotionMatch& m) { return m.trial == t.id; });
  EXPECT_EQ(walks_hit, 3);
  std::printf("VHDC M2 walk1 2 s vs M1 at 30 Hz: %lld full paths, %zu matches at merge_gap -1, %zu at %d\n",
              static_cast<long long>(tight.full_paths), tight.matches.size(), merged.matches.size(),
              o.merge_gap);
}
