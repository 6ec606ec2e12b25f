// LNG voting: the end poses of the lazy-neighbourhood-graph paths that reach back over the
// window vote (recognition.hpp has the rule and its tolerances).
#include <algorithm>
#include <cmath>

#include "voting.hpp"

namespace quadmotion::recognition {

namespace {

// The voting length: paths of length min(t, w) (the graph holds min(t, w) layers since the
// last reset); else the longest present when they cover path_fraction of it.
int voting_length(const retrieval::LngGraph& graph, double path_fraction) {
  int need = graph.layers();
  int longest = 0;
  for (const retrieval::LngPath& p : graph.paths()) longest = std::max(longest, p.length);
  if (longest < need && longest >= std::ceil(path_fraction * need - 1e-9)) need = longest;
  return need;
}

// The time-warp bound: could the path's net advance over its length - 1 steps come from a
// rate in [1 / max_warp, max_warp]? Half a frame of rounding either side, since the advance
// is a whole number of frames (a path of two frames may then advance 1 or 2 at max_warp 1.5).
bool within_warp(const retrieval::LngPath& p, const std::vector<int32_t>& row_frame, double max_warp) {
  if (max_warp <= 0 || p.length < 2) return true;
  const double steps = p.length - 1;
  const double advance = row_frame[static_cast<size_t>(p.row)] - row_frame[static_cast<size_t>(p.start_row)];
  return advance >= steps / max_warp - 0.5 && advance <= steps * max_warp + 0.5;
}

// distinct_paths: voting paths as database segments [start_row, row] (rows of a trial are
// contiguous, so overlapping segments are in one trial when their trials agree); a sweep by
// start joins the overlapping ones, and each join casts one vote.
void vote_distinct(const VoteContext& c, Votes& votes) {
  auto& segments = c.segments;
  std::sort(segments.begin(), segments.end());
  for (size_t i = 0; i < segments.size();) {
    const int32_t trial = c.row_trial[static_cast<size_t>(segments[i].first)];
    int64_t end = segments[i].second;
    size_t j = i + 1;
    while (j < segments.size() && segments[j].first <= end &&
           c.row_trial[static_cast<size_t>(segments[j].first)] == trial)
      end = std::max(end, segments[j++].second);
    ++votes.counts[static_cast<size_t>(c.row_class[segments[i].first])];
    ++votes.voters;
    i = j;
  }
}

}  // namespace

void vote_lng(const VoteContext& c, Votes& votes, FrameResult& frame) {
  const int need = voting_length(c.graph, c.options.path_fraction);
  const bool distinct = c.options.distinct_paths;
  if (distinct) c.segments.clear();
  const double max_warp = c.options.max_warp;
  const auto& row_frame = c.graph.db().row_frame;
  auto eligible = [&](const retrieval::LngPath& p) {
    // Outside the warp bound a path does not exist for the vote or for the gate's statistics.
    return p.length >= need && within_warp(p, row_frame, max_warp);
  };
  for (const retrieval::LngPath& p : c.graph.paths())
    if (eligible(p)) frame.best_path = std::min(frame.best_path, p.cost());
  // The gate, and with path_slack only the paths nearly as cheap as the cheapest vote.
  const double slack = c.options.path_slack;
  const double limit = slack > 0 ? std::min(c.path_radius, (1 + slack) * frame.best_path) : c.path_radius;
  for (const retrieval::LngPath& p : c.graph.paths()) {
    if (!eligible(p) || !(p.cost() <= limit)) continue;
    if (distinct) {
      c.segments.push_back({p.start_row, p.row});
    } else {
      ++votes.counts[static_cast<size_t>(c.row_class[p.row])];
      ++votes.voters;
    }
  }
  if (distinct) vote_distinct(c, votes);
}

}  // namespace quadmotion::recognition
