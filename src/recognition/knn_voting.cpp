// kNN voting: each of the frame's k nearest database frames within the gate's radius votes
// for its trial's class.
#include "voting.hpp"

namespace quadmotion::recognition {

void vote_knn(const VoteContext& context, Votes& votes, FrameResult& /*frame*/) {
  // The neighbours are sorted by distance: the first beyond the radius ends the votes.
  for (const index::Neighbour& n : context.knn) {
    if (n.distance > context.radius) break;
    ++votes.counts[static_cast<size_t>(context.row_class[n.row])];
    ++votes.voters;
  }
}

}  // namespace quadmotion::recognition
