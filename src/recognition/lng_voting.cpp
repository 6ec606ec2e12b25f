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
  for (const retrieval::LngPath& p : c.graph.paths()) {
    if (p.length < need) continue;
    const double cost = p.cost();
    frame.best_path = std::min(frame.best_path, cost);
    if (!(cost <= c.path_radius)) continue;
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
