// What a recognition method's vote function sees at one frame (internal to the module; the
// methods' table is recognition.hpp's kMethods). One vote function per source file:
// knn_voting.cpp, lng_voting.cpp.
#pragma once

#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "quadmotion/index.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/recognition.hpp"

namespace quadmotion::recognition {

struct VoteContext {
  std::span<const index::Neighbour> knn;  // the frame's kNN set, sorted by distance
  const retrieval::LngGraph& graph;       // this frame already pushed (methods with uses_graph)
  const int32_t* row_class;               // ClassMap::row_class
  const std::vector<int32_t>& row_trial;  // the database's row -> trial
  const RecognizerOptions& options;
  double radius, path_radius;                          // the gate (infinity: none)
  std::vector<std::pair<int64_t, int64_t>>& segments;  // scratch for the vote functions
};

// Each fills `votes` (counts zeroed, one per class; voters 0) and may record the frame's
// gate statistics in `frame` (best_path); the Recognizer then decides the label.
void vote_knn(const VoteContext& context, Votes& votes, FrameResult& frame);
void vote_lng(const VoteContext& context, Votes& votes, FrameResult& frame);

}  // namespace quadmotion::recognition
