// Pose search, the lazy neighbourhood graph and LNG motion search (see lng.hpp for the
// algorithm and the project's reading of its dynamic programme).
#include "quadmotion/lng.hpp"

#include <algorithm>
#include <chrono>
#include <map>

#include "quadmotion/error.hpp"

namespace quadmotion::retrieval {

using features::FeatureDatabase;
using index::Neighbour;

std::string exclude_name(Exclude e) {
  switch (e) {
    case Exclude::kNone:
      return "none";
    case Exclude::kSameTrial:
      return "same-trial";
    case Exclude::kSameSession:
      return "same-session";
    case Exclude::kSameSubject:
      return "same-subject";
  }
  return "none";
}

Exclude parse_exclude(const std::string& name) {
  if (name == "none" || name.empty()) return Exclude::kNone;
  if (name == "same-trial") return Exclude::kSameTrial;
  if (name == "same-session") return Exclude::kSameSession;
  if (name == "same-subject") return Exclude::kSameSubject;
  throw InvalidArgument(
      "quadmotion: exclude: expected none, same-trial, same-session or same-subject, found '" + name + "'");
}

index::RowRanges excluded_rows(const features::RowMap& db, Exclude exclude, const QueryIdentity& who) {
  index::RowRanges out;
  if (exclude == Exclude::kNone) return out;
  for (const auto& t : db.trials) {
    bool drop = who.trial >= 0 && t.id == who.trial;
    // A session belongs to a subject: "M1" of another horse is another session.
    if (exclude == Exclude::kSameSession && !who.session.empty())
      drop = drop || (t.session == who.session && t.subject == who.subject);
    if (exclude == Exclude::kSameSubject && !who.subject.empty()) drop = drop || t.subject == who.subject;
    if (drop) out.add(t.first_row, t.first_row + t.num_rows);
  }
  return out;
}

QueryIdentity identity_of(const features::RowMap& db, int trial_index) {
  const auto& t = db.trials.at(static_cast<size_t>(trial_index));
  return {t.id, t.session, t.subject};
}

std::vector<PoseMatch> search_pose(const features::RowMap& db, const index::KnnIndex& index,
                                   const float* feature, int k, const index::RowRanges* excluded) {
  std::vector<PoseMatch> out;
  for (const Neighbour& n : index.knn(feature, k, excluded)) {
    const int ti = db.row_trial[static_cast<size_t>(n.row)];
    const auto& t = db.trials[static_cast<size_t>(ti)];
    out.push_back({t.id, ti, t.source_frame(db.row_frame[static_cast<size_t>(n.row)]), n.row, n.distance});
  }
  return out;
}

// ---- the graph ----

bool LngGraphOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (s_max < 1) return fail("s_max must be >= 1, found " + std::to_string(s_max));
  if (window < 0) return fail("window must be >= 0 (0 = unbounded), found " + std::to_string(window));
  if (max_gap < 0) return fail("max_gap must be >= 0, found " + std::to_string(max_gap));
  return true;
}

LngGraph::LngGraph(const features::RowMap& db, const LngGraphOptions& options) : db_(&db), options_(options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: LNG: " + error);
}

void LngGraph::reset() {
  layers_.clear();
  pushed_ = 0;
}

std::span<const LngPath> LngGraph::paths() const {
  if (layers_.empty()) return {};
  return layers_.back().paths;
}

int64_t LngGraph::count_paths(int min_length) const {
  int64_t n = 0;
  for (const LngPath& p : paths()) n += p.length >= min_length;
  return n;
}

// Fills layers_[i].paths from its nodes and the previous layers' paths. Predecessors of row
// n in layer i-1-g (g = 0..max_gap skipped frames) are the rows of that kNN set in
// [n - (g+1) s_max, n - (g+1) min_step], found by binary search; of those in the same trial
// and within the step bounds the longest path wins, then the smallest total, then the
// fewest skipped frames (smaller g), then the smallest row.
void LngGraph::extend(size_t i) {
  Layer& layer = layers_[i];
  const int s_max = options_.s_max;
  const int min_step = options_.allow_zero_step ? 0 : 1;
  const auto& row_trial = db_->row_trial;
  const auto& row_frame = db_->row_frame;
  layer.paths.resize(layer.nodes.size());
  for (size_t j = 0; j < layer.nodes.size(); ++j) {
    const Neighbour& node = layer.nodes[j];
    const int32_t trial = row_trial[static_cast<size_t>(node.row)];
    const int32_t frame = row_frame[static_cast<size_t>(node.row)];
    const LngPath* best = nullptr;
    int best_length = 0;
    double best_total = 0;
    double skipped = 0;  // the farthest distances of the layers a gap skips
    for (int g = 0; g <= options_.max_gap; ++g) {
      if (i < 1 + static_cast<size_t>(g)) break;
      const Layer& previous = layers_[i - 1 - static_cast<size_t>(g)];
      if (g > 0) skipped += layers_[i - static_cast<size_t>(g)].farthest;
      if (previous.nodes.empty()) continue;
      const auto& prev = previous.nodes;
      const int lo_step = (g + 1) * min_step, hi_step = (g + 1) * s_max;
      const int64_t lo = node.row - hi_step, hi = node.row - lo_step;
      auto it = std::lower_bound(prev.begin(), prev.end(), lo,
                                 [](const Neighbour& a, int64_t r) { return a.row < r; });
      for (; it != prev.end() && it->row <= hi; ++it) {
        const size_t m = static_cast<size_t>(it->row);
        if (row_trial[m] != trial) continue;
        const int step = frame - row_frame[m];
        if (step < lo_step || step > hi_step) continue;
        const LngPath& cand = previous.paths[static_cast<size_t>(it - prev.begin())];
        const int length = cand.length + g;
        const double total = cand.total + skipped;
        // Rows ascend and g grows, so a tie keeps the smaller g, then the smaller row.
        if (!best || length > best_length || (length == best_length && total < best_total)) {
          best = &cand;
          best_length = length;
          best_total = total;
        }
      }
    }
    LngPath& p = layer.paths[j];
    p.row = node.row;
    p.distance = node.distance;
    if (best) {
      p.total = best_total + node.distance;
      p.length = best_length + 1;
      p.start_row = best->start_row;
    } else {
      p.total = node.distance;
      p.length = 1;
      p.start_row = node.row;
    }
  }
}

void LngGraph::push(std::span<const Neighbour> knn) {
  const int window = options_.window;
  const bool slide = window > 0 && static_cast<int>(layers_.size()) == window;
  if (slide)
    std::rotate(layers_.begin(), layers_.begin() + 1, layers_.end());  // reuse the oldest storage
  else
    layers_.emplace_back();
  Layer& layer = layers_.back();
  layer.nodes.assign(knn.begin(), knn.end());
  layer.farthest = 0;
  for (const Neighbour& n : layer.nodes) layer.farthest = std::max(layer.farthest, n.distance);
  std::sort(layer.nodes.begin(), layer.nodes.end(),
            [](const Neighbour& a, const Neighbour& b) { return a.row < b.row; });
  // Duplicate rows in one kNN set would be the same node twice; keep the first.
  layer.nodes.erase(std::unique(layer.nodes.begin(), layer.nodes.end(),
                                [](const Neighbour& a, const Neighbour& b) { return a.row == b.row; }),
                    layer.nodes.end());
  ++pushed_;
  if (slide) {
    // Dropping the oldest set changes every path: rerun the programme over the window.
    for (size_t i = 0; i < layers_.size(); ++i) extend(i);
  } else {
    extend(layers_.size() - 1);
  }
}

// ---- motion search ----

bool LngOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (k < 1) return fail("k must be >= 1, found " + std::to_string(k));
  if (!graph.IsValid(error)) return false;
  if (graph.window != 0)
    return fail("graph.window must be 0 for a motion search (it keeps the whole query), found " +
                std::to_string(graph.window));
  if (top < 0) return fail("top must be >= 0 (0 = all), found " + std::to_string(top));
  if (min_length < 0)
    return fail("min_length must be >= 0 (0 = the whole query), found " + std::to_string(min_length));
  if (merge_gap < -1)
    return fail("merge_gap must be >= -1 (-1 = merge overlapping matches only), found " +
                std::to_string(merge_gap));
  return true;
}

namespace {
void check(const LngOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: motion search: " + error);
}
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

namespace {

// One match per database stretch, greedily by cost: a candidate whose segment overlaps an
// accepted match of its trial, or lies at most merge_gap frames (at the search rate) before or
// after it, merges into the cheapest such match; otherwise it is accepted while fewer than
// `top` are. Candidates after the top are still merged, so `merged` counts every
// near-duplicate of a returned match. Accepted segments of a trial are disjoint and kept by
// start, so the ones within reach of a candidate are found by one map lookup.
void merge_near_duplicates(const features::RowMap& db, const std::vector<MotionMatch>& candidates,
                           const LngOptions& options, MotionSearchResult& result) {
  struct Accepted {
    int64_t last = 0;  // search-rate frame of the segment's end
    size_t match = 0;  // index into result.matches
  };
  const int64_t gap = options.merge_gap;
  std::map<int, std::map<int64_t, Accepted>> accepted;  // trial index -> first frame -> segment
  auto frame_of = [&](int64_t row) { return static_cast<int64_t>(db.row_frame[static_cast<size_t>(row)]); };
  for (const MotionMatch& c : candidates) {
    const int64_t first = frame_of(c.first_row), last = frame_of(c.last_row);
    auto& segs = accepted[c.trial_index];
    // Segments in reach start at most last + gap + 1 and end at least first - gap - 1.
    MotionMatch* into = nullptr;
    bool overlaps = false;
    for (auto it = segs.upper_bound(last + gap + 1); it != segs.begin();) {
      --it;
      if (it->second.last < first - gap - 1) break;  // disjoint accepted segments: earlier ones end earlier
      MotionMatch& m = result.matches[it->second.match];
      if (!into || m.cost < into->cost) {
        into = &m;
        overlaps = it->first <= last && first <= it->second.last;
      }
    }
    if (into) {
      ++into->merged;
      into->merged_adjacent += !overlaps;
      ++result.merged;
      continue;
    }
    if (options.top > 0 && static_cast<int>(result.matches.size()) >= options.top) continue;
    segs.emplace(first, Accepted{last, result.matches.size()});
    result.matches.push_back(c);
  }
}

}  // namespace

MotionSearchResult search_motion(const features::RowMap& db, std::span<const std::vector<Neighbour>> knn_sets,
                                 const LngOptions& options) {
  check(options);
  const auto t0 = std::chrono::steady_clock::now();
  MotionSearchResult result;
  const int64_t m = static_cast<int64_t>(knn_sets.size());
  result.query_frames = m;
  if (m == 0) return result;
  const int need = options.min_length > 0 ? static_cast<int>(std::min<int64_t>(options.min_length, m))
                                          : static_cast<int>(m);
  LngGraph graph(db, options.graph);
  for (const auto& set : knn_sets) graph.push(set);

  std::vector<MotionMatch> candidates;
  for (const LngPath& p : graph.paths()) {
    if (p.length < need) continue;
    const int ti = db.row_trial[static_cast<size_t>(p.row)];
    const auto& t = db.trials[static_cast<size_t>(ti)];
    MotionMatch mm;
    mm.trial = t.id;
    mm.trial_index = ti;
    mm.first_row = p.start_row;
    mm.last_row = p.row;
    mm.start = t.source_frame(db.row_frame[static_cast<size_t>(p.start_row)]);
    mm.end = t.source_frame(db.row_frame[static_cast<size_t>(p.row)]);
    mm.length = p.length;
    mm.cost = p.cost();
    candidates.push_back(mm);
  }
  result.full_paths = static_cast<int64_t>(candidates.size());
  std::sort(candidates.begin(), candidates.end(), [](const MotionMatch& a, const MotionMatch& b) {
    if (a.cost != b.cost) return a.cost < b.cost;
    if (a.trial_index != b.trial_index) return a.trial_index < b.trial_index;
    if (a.start != b.start) return a.start < b.start;
    return a.end < b.end;
  });
  merge_near_duplicates(db, candidates, options, result);
  result.graph_seconds = seconds_since(t0);
  return result;
}

MotionSearchResult search_motion(const FeatureDatabase& db, const index::KnnIndex& index,
                                 const features::FeatureMatrix& query, const LngOptions& options,
                                 const QueryIdentity& who) {
  check(options);
  if (query.dim() != db.dim())
    throw InvalidArgument("quadmotion: motion search: the query has " + std::to_string(query.dim()) +
                          " feature dimensions, the database " + std::to_string(db.dim()));
  if (query.frames < 1) throw InvalidArgument("quadmotion: motion search: the query has no frames");
  for (int64_t f = 0; f < query.frames; ++f)
    if (!query.valid[static_cast<size_t>(f)])
      throw InvalidArgument("quadmotion: motion search: query frame " + std::to_string(f) +
                            " has no feature vector (a feature marker is missing)");
  const auto t0 = std::chrono::steady_clock::now();
  const index::RowRanges excluded = excluded_rows(db, options.exclude, who);
  std::vector<std::vector<Neighbour>> sets(static_cast<size_t>(query.frames));
  for (int64_t f = 0; f < query.frames; ++f)
    index.knn(query.row(f), options.k, sets[static_cast<size_t>(f)], excluded.empty() ? nullptr : &excluded);
  const double knn_seconds = seconds_since(t0);
  MotionSearchResult result = search_motion(db, sets, options);
  result.knn_seconds = knn_seconds;
  return result;
}

}  // namespace quadmotion::retrieval
