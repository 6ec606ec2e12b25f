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

// Output frames of resample(): floor((frames - 1) * target_fps / fps) + 1 (0 for no frames),
// i.e. every output time j / target_fps that lies within the input's time span.
int64_t resampled_frame_count(int64_t frames, double fps, double target_fps);

struct SwapEvent {
  std::string marker_a, marker_b;  // the pair whose labels are exchanged
  int64_t first_frame = 0, last_frame = 0;
  double confidence = 0.0;  // 0..1
};

struct RigidPair {
  std::string marker_a, marker_b;
  double mean_mm = 0, sd_mm = 0, min_mm = 0, max_mm = 0;
};

struct Spike {
  std::string marker;
  int64_t frame = 0;
  double jump_mm = 0;
};

struct QualityReport {
  std::string trial;
  GapFillSummary gaps;  // gaps per marker (nothing filled: the report only counts)
  std::vector<Spike> spikes;
  std::vector<RigidPair> rigid;
  std::vector<SwapEvent> swaps;
  std::string to_json() const;
};

struct QualityOptions {
  double max_speed_mm_s = 15000.0;  // a marker moving faster than this between frames is a spike
  double min_swap_seconds = 0.05;   // shorter swapped stretches are ignored
};

QualityReport check_quality(const Motion& motion, const MarkerSet& set, const QualityOptions& options = {});
// Exchanges the labels of the swapped stretches in place.
void fix_swaps(Motion& motion, const std::vector<SwapEvent>& swaps);

}  // namespace quadmotion::prepare
