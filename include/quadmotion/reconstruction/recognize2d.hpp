// Recognition from real 2D keypoints (DeepLabCut tracks; the paper's section 7.2 on the
// multi-view index; docs/recognition2d.md).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "quadmotion/index.hpp"
#include "quadmotion/recognition.hpp"

namespace quadmotion::reconstruction {
class MultiViewIndex;
class MultiViewPrior;
class NeighbourSource;
struct Input2D;

// Robust recognition from real 2D keypoints (DeepLabCut tracks; docs/recognition2d.md):
// - a point whose likelihood is below `min_likelihood` is missing;
// - a frame with at least `min_points` of the five points is usable; with a point missing
//   its neighbours are the k entries nearest under the distance over the points present,
//   both sides re-centred on those points (= the full distance minimised over the missing
//   points' positions), found exactly by a scan of every entry (missing_search);
// - swap_invariant: the distance to an entry is the least over the input and its left/right
//   swaps of the fore pair, the hind pair and both, so a swapped leg pair in a frame finds
//   the same neighbours as the right labels (the kNN under that distance, exact);
// - scale (input of unknown scale): a trend of the frames' size over time (log size linear
//   in t: the horse walking towards or away from the camera) is divided out, then
//   estimate_scale on the result; per frame scale = that x the trend;
// - kNN and LNG voting as recognition::Recognizer does (LNG paths of length min(t, w) over
//   the merged neighbours; an unusable frame restarts the graph), with s_max scaled by the
//   index rate over the input rate (the database may still play up to s_max times faster);
// - temporal smoothing: a frame's label is the class with the largest sum of vote shares
//   over the usable frames within smooth_seconds / 2 of it (a tie or no votes: unknown).
// The recognizer's defaults for 2D input: those of RecognizerOptions without LNG zero steps,
// chosen on the DeepLabCut-like stand-in (VHDC M1 -> M2, LNG: 93.3% walk / 4.1% trot without
// them, 91.1% / 6.2% with them; docs/recognition2d.md). `recognize --input2d --zero-step
// true` and `eval recognition-2d --zero-step true` turn them on. No time-warp bound
// (max_warp 0): it was cross-validated on 3D features only, and recognize_2d does not use it.
inline recognition::RecognizerOptions recognizer_2d_defaults() {
  recognition::RecognizerOptions o;
  o.graph.allow_zero_step = false;
  o.max_warp = 0;
  return o;
}

struct Recognition2DOptions {
  // k, window (input frames), s_max, min_votes, margin; the distance gate is not used.
  recognition::RecognizerOptions recognizer = recognizer_2d_defaults();
  double min_likelihood = 0.5;
  int min_points = 4;
  bool missing_search = true;
  bool swap_invariant = true;
  // Track-level identity repair before matching (unswap_track): per leg pair, the labelling
  // (as given or exchanged) in every frame that minimises the pair's frame-to-frame motion
  // plus unswap_cost x (frames exchanged), both in units of the track's median size (RMS
  // distance of the five points to their centroid). A short left/right swap is two jumps
  // of a hoof to its partner and back, which costs more than exchanging it back.
  bool unswap = true;
  double unswap_cost = 0.1;
  bool size_trend = true;
  // Input of unknown scale with trunk points: the scale from the height of the withers
  // (root) over the lowest hoof, against the database's median (a gait-independent length;
  // at most 3.5% low for elevations up to 15 degrees), with its trend over time; needs 8
  // frames with the withers and three hooves kept, else the shape-based estimate_scale.
  // Off: on the DeepLabCut stand-in it made front and back views trot (walk 50% kNN, 66%
  // LNG against 99% and 91% with the shape-based scale; docs/recognition2d.md).
  bool withers_scale = false;
  double smooth_seconds = 1.0;  // 0 = per-frame decisions
  double scale = 0;             // mm per input unit; 0 = estimate (1 for "mm" input)
  bool IsValid(std::string* error) const;
};
struct Recognition2DResult {
  recognition::RecognitionResult result;  // labels after smoothing; votes as counted per frame
  recognition::RecognitionResult raw;     // per-frame decisions (no smoothing)
  double scale = 0;                       // mm per input unit at the track's middle
  double size_trend_per_s = 0;            // d log(size) / dt divided out (0 = none)
  int64_t usable = 0, complete = 0;       // usable frames, and those with all five points
  int64_t swapped = 0;                    // frames whose nearest neighbour came through a swap
  int64_t unswapped = 0;                  // (frame, leg pair) labels exchanged by unswap_track
};
// The identity repair of Recognition2DOptions::unswap on `points` (frames x 10, NaN =
// missing; exchanged in place, with `likelihood` frames x 5 when not empty). Returns the
// number of (frame, pair) exchanges. A Viterbi pass per pair (fore: LF, RF; hind: LH, RH).
int64_t unswap_track(std::vector<float>& points, std::vector<float>& likelihood, int64_t frames, double cost);
// Throws InvalidArgument naming input.source when no frame is usable.
Recognition2DResult recognize_2d(const MultiViewIndex& mv, const Input2D& input,
                                 const Recognition2DOptions& options, const index::RowRanges& excluded = {});
// The same with the kNN searches sent to `source` (e.g. the entries sharded over other
// processes), the poses and the subset scans (frames with a missing point) from `prior`, and
// `entries` the entries' row map (prior.entry_map() or MultiViewIndex::entries(): the LNG
// and the classes need a trial and frame per entry). The same answer as above when the
// source answers as the index does.
Recognition2DResult recognize_2d(const MultiViewPrior& prior, const features::RowMap& entries,
                                 const NeighbourSource& source, const Input2D& input,
                                 const Recognition2DOptions& options, const index::RowRanges& excluded = {});

// The exact k nearest entries of `query` (10 floats, NaN = missing point; at least two
// points present, not necessarily centred) under the distance over the points present,
// both sides centred on them. With swap_invariant the least distance over the four swap
// variants. A scan of every entry; sorted by (distance, row).
std::vector<index::Neighbour> subset_knn(const MultiViewIndex& mv, const float* query, int k,
                                         bool swap_invariant, const index::RowRanges* excluded = nullptr);
// The same scan over the prior's poses and views (it needs no entries).
std::vector<index::Neighbour> subset_knn(const MultiViewPrior& prior, const float* query, int k,
                                         bool swap_invariant, const index::RowRanges* excluded = nullptr);

}  // namespace quadmotion::reconstruction
