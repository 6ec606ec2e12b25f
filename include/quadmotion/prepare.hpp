// Preparing motions for the database and the algorithms: gap filling, resampling to another
// frame rate and the data-quality check (gaps, spikes, rigid distances, left/right swaps).
#pragma once

#include <string>
#include <vector>

#include "quadmotion/markerset.hpp"
#include "quadmotion/motion.hpp"

namespace quadmotion::prepare {

struct GapFillOptions {
  double max_gap_seconds = 0.1;  // gaps up to this long are filled
  bool IsValid(std::string* error) const;
};

struct MarkerGaps {
  std::string marker;
  int filled = 0;            // gaps filled
  int left = 0;              // gaps longer than the limit, left as NaN
  int64_t frames_left = 0;   // NaN frames remaining
  int64_t longest_left = 0;  // frames of the longest remaining gap
};

struct GapFillSummary {
  std::vector<MarkerGaps> markers;  // one entry per marker that had any gap
  int64_t samples_filled = 0;
};

// Fills interior gaps of at most max_gap by cubic (Catmull-Rom / Hermite) interpolation from
// the two valid samples on each side (linear when only one is available on a side). Gaps
// touching the start or end are never extrapolated.
GapFillSummary fill_gaps(Motion& motion, const GapFillOptions& options = {});

struct ResampleOptions {
  double target_fps = 30.0;
  bool IsValid(std::string* error) const;
};

// Resamples to target_fps with an anti-aliasing low-pass (Blackman-windowed sinc FIR with its
// cut-off at 0.9 x the new Nyquist frequency and its stopband from the new Nyquist on, only
// when downsampling) and Catmull-Rom cubic interpolation at the new time base: output frame j
// is at time j / target_fps of the input's time axis (input frame 0 at t = 0); there are
// resampled_frame_count(...) output frames. Each run of present samples of a marker is
// resampled on its own, extended past its ends by odd reflection (x[-k] = 2 x[0] - x[k]) so
// the filter does not ring at the ends; an output time inside a gap (or outside every run)
// is NaN. Fill short gaps first (fill_gaps) to keep them from growing. Marker names and
// metadata are kept, fps becomes target_fps. Throws InvalidArgument on invalid options or
// an invalid motion.
Motion resample(const Motion& motion, const ResampleOptions& options);

// The same for 2D keypoint tracks: x, y and the likelihood (1 where the track has none) of
// each point are resampled as resample() does a marker's three axes, so a run of present
// samples is resampled on its own and a gap stays a gap; the likelihood is clamped to [0, 1]
// and kept only when the track had one. Frame names are dropped (output frames are new
// times). Throws InvalidArgument when track.fps is not > 0.
Track2D resample_track(const Track2D& track, const ResampleOptions& options);

// Output frames of resample(): floor((frames - 1) * target_fps / fps) + 1 (0 for no frames),
// i.e. every output time j / target_fps that lies within the input's time span.
int64_t resampled_frame_count(int64_t frames, double fps, double target_fps);

// A stretch of frames in which the labels of two markers are exchanged. Frames are 0-based
// and inclusive; marker_a is the marker labelled left (HFL of HFL/HFR).
struct SwapEvent {
  std::string marker_a, marker_b;  // the pair whose labels are exchanged
  int64_t first_frame = 0, last_frame = 0;
  double confidence = 0.0;  // 0..1: share of the stretch's decided frames that are mirrored
};

// Distance statistics of two markers that should stay nearly rigid (head to root, root to
// heading); marker_a of several head markers is their names joined by '+', the distance is
// to their centroid. NaN when no frame has both.
struct RigidPair {
  std::string marker_a, marker_b;
  double mean_mm = 0, sd_mm = 0, min_mm = 0, max_mm = 0;
};

// A step no body can make: reported at the frame after the step (or at a one-frame outlier).
struct Spike {
  std::string marker;
  int64_t frame = 0;   // 0-based
  double jump_mm = 0;  // length of the step into `frame`
};

struct QualityReport {
  std::string trial;
  GapFillSummary gaps;  // gaps per marker (nothing filled: the report only counts)
  std::vector<Spike> spikes;
  std::vector<RigidPair> rigid;
  std::vector<SwapEvent> swaps;
  // JSON object with keys trial, clean, gaps, spikes, rigid, swaps (docs/prepare.md).
  std::string to_json() const;
};

struct QualityOptions {
  double max_speed_mm_s = 15000.0;  // a marker moving faster than this between frames is a spike
  double min_swap_seconds = 0.05;   // shorter swapped stretches are ignored
  bool IsValid(std::string* error) const;
};

// The quality report of one trial. Gaps and spikes are checked for every marker; rigid
// distances and swaps for the roles of `set` found in the motion (by name, a Vicon
// "Subject:" prefix allowed), so a partial marker set still gets a report. Swaps are found
// from the motion itself: left/right pairs (hooves by role, names like HeadL/HeadR or
// LeftX/RightX) seen in a body frame (origin root, x heading -> root horizontally, z up,
// y left), in stretches bounded by position exchanges, gaps and the trial ends; see
// docs/prepare.md for the thresholds.
QualityReport check_quality(const Motion& motion, const MarkerSet& set, const QualityOptions& options = {});
// Exchanges the samples of each event's two markers over its frames, in place. All events
// are checked first (names exist, frames in range); a bad one throws InvalidArgument and
// leaves the motion untouched. Applying the same events twice restores the original.
void fix_swaps(Motion& motion, const std::vector<SwapEvent>& swaps);

}  // namespace quadmotion::prepare
