// Labelled segments from per-frame votes: temporal consistency for recognition.
//
// Per-frame decisions flicker where a segment-level decision would not: a walk of a new
// animal has a few frames whose paths break, or whose best class leads by one vote. A
// segmentation decodes the whole sequence at once with a hidden Markov model whose states
// are the classes and `unknown`, and then forbids segments shorter than a minimum duration.
//
//   emission   p(votes_t | class c) = (n_c + a) / (n + a C) * (1 - u_t), and
//              p(votes_t | unknown) = u_t, with n_c the frame's votes for c, n its voters,
//              C the classes, a = `vote_prior`, u_t = `unknown_empty` for a frame with no
//              voters (or no features) and `unknown_voted` otherwise;
//   transition stay with 1 - p, switch to any other state with p / C, p = 1 / (expected
//              segment length in frames), from `mean_segment_seconds`;
//   decoding   Viterbi (the most probable state sequence), then every segment shorter than
//              `min_segment_seconds` is merged into the neighbour that the votes over its
//              frames support more (repeated until none is left, shortest first).
// A segment's confidence is the mean over its frames of n_label / n (for `unknown`: the
// share of its frames without voters). The result depends on the votes only: the same
// votes give the same segments, offline, after a stream, or from a saved JSON.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "quadmotion/recognition.hpp"

namespace quadmotion::recognition {

// The model's settings (above).
struct SegmentOptions {
  double min_segment_seconds = 0.5;   // shorter segments are merged into a neighbour
  double mean_segment_seconds = 5.0;  // expected length of a segment (switching probability)
  double vote_prior = 0.5;            // a: pseudo-votes per class
  double unknown_empty = 0.9;         // u_t for a frame without voters
  double unknown_voted = 0.02;        // u_t for a frame with voters
  bool IsValid(std::string* error) const;
};

struct Segment {
  int64_t first = 0, last = 0;  // feature frames, inclusive
  int label = -1;               // ClassMap index, -1 = unknown
  double confidence = 0;        // see above, in [0, 1]
  int64_t frames() const { return last - first + 1; }
};

// Segments of frames[0..n) (consecutive feature frames at `fps`) for method `m`. Throws
// InvalidArgument on invalid options or fps <= 0.
std::vector<Segment> segment_votes(std::span<const FrameResult> frames, Method m, int classes, double fps,
                                   const SegmentOptions& options = {});

// The per-frame labels a segmentation gives (frames.size() entries, -1 = unknown).
std::vector<int> segment_labels(std::span<const Segment> segments, int64_t frames);

// {"segments": [{"first", "last", "label", "confidence"}...]} as a JSON array text, and the
// CSV form with the header "first,last,label,confidence".
std::string segments_json(std::span<const Segment> segments, const std::vector<std::string>& classes);
std::string segments_csv(std::span<const Segment> segments, const std::vector<std::string>& classes);

}  // namespace quadmotion::recognition
