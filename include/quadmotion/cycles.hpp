// Gait events and stride cycles from hoof marker trajectories.
//
// A hoof is in ground contact while its height is near its own floor level and its horizontal
// velocity is near the velocity of the ground under it: the treadmill belt (the stance hoof is
// carried backwards at belt speed) or zero overground. Floor level (per hoof) and belt velocity
// (one horizontal vector per trial, pooled over the four hooves) are estimated from the data:
// no calibration is needed and the same code serves treadmill and overground recordings.
// Heights and velocities come from a local linear fit over a short window, so measurement noise
// of a few millimetres does not flicker the contact state; short NaN gaps are bridged by linear
// interpolation, longer gaps make the state unknown and no event is placed at or across them.
// A strike is the first frame of a contact that follows an observed swing (refined to where the
// hoof reaches its stance level); a cycle (stride) of
// a hoof runs from one of its strikes to the frame before its next strike.
//
// Events can be stored as annotations (kinds "strike", "contact", "cycle", label = hoof name
// "lf", "rf", "lh", "rh", source "cycles"); storing replaces earlier "cycles" annotations of the
// trial and leaves those of other sources (e.g. the synthetic ground truth, source "synth").
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "quadmotion/database.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/motion.hpp"

namespace quadmotion::retrieval {

// Hoof names in the order of kHoofRoles: 0 = "lf", 1 = "rf", 2 = "lh", 3 = "rh".
inline constexpr std::array<const char*, 4> kHoofNames = {"lf", "rf", "lh", "rh"};
// Index 0..3 of a hoof name ("lf", "rf", "lh", "rh", case-insensitive); throws InvalidArgument.
int parse_hoof(const std::string& name);

struct CycleOptions {
  // Hoof whose strikes delimit the strides reported in TrialCycles::stride (0..3 = lf, rf, lh,
  // rh). Cycles are detected and stored for all four hooves regardless.
  int reference_hoof = 0;
  // Overground recordings: the ground does not move, the belt velocity is fixed at zero instead
  // of being estimated (estimation also finds about zero there; this only removes the guess).
  bool overground = false;
  // Window (seconds) of the local linear fit that gives smoothed height and velocity; 0 = the
  // contact test reads the recorded heights (velocities from a 3-frame fit).
  double smoothing_seconds = 0.05;
  // Contact when height - floor <= max(height_tolerance_mm, height_fraction * swing height);
  // the swing height is the 95th percentile of height above the floor.
  double height_tolerance_mm = 5.0;
  double height_fraction = 0.15;
  // ... and |v - v_belt| <= max(speed_tolerance_mm_s, speed_fraction * swing speed); the swing
  // speed is the 95th percentile of |v - v_belt| (horizontal, mm/s).
  double speed_tolerance_mm_s = 100.0;
  double speed_fraction = 0.1;
  // Clean-up of the contact state: swing phases shorter than min_swing_seconds are merged into
  // the surrounding contact, then contacts shorter than min_contact_seconds are dropped.
  double min_swing_seconds = 0.04;
  double min_contact_seconds = 0.04;
  // NaN gaps up to this long are bridged by linear interpolation; longer gaps are unknown.
  double max_gap_seconds = 0.1;
  // The loose height and speed limits above find contacts; the strike (first contact frame)
  // is then placed where the lightly smoothed height (3-frame mean) first comes within
  // strike_tolerance_mm of the contact's own stance level (median height over the first half
  // of the contact), searching back from the loose start over the preceding descent. This
  // keeps strikes within a frame of touch-down for hooves that land fast.
  double strike_tolerance_mm = 3.0;
  // false: no refinement, a contact is exactly the frames within the loose limits (what a
  // plain height-threshold analysis gives; the gait measures' default, include/quadmotion/gait.hpp).
  bool refine_strikes = true;
  // Noisy hoof trajectories (reconstructions from one camera, keypoint-derived 3D, jittery
  // markers; docs/gait.md "Noisy trajectories"). A hoof's per-frame height noise is a robust
  // standard deviation of its second differences (their 20% quantile / (0.2533 sqrt 6): the
  // stance frames, where a clean hoof is still). When for some hoof it exceeds noise_ratio x
  // its contact height limit, the stride period T is estimated from the hooves' velocities
  // (normalised autocorrelation averaged over the hooves, the smallest local maximum within 0.9
  // of the highest over lags 0.2-4 s). When the trial is periodic (that autocorrelation >=
  // min_periodicity) and the plain answer contradicts T (a hoof strikes twice within T / 2, or
  // its strikes account for fewer than half the strides), the trial is analysed again, the
  // noise-adapted way (TrialCycles::noise_adapted):
  //  - heights and velocities smoothed over max(smoothing_seconds, smoothing_period x T);
  //  - each hoof's floor follows the height's trend: the mean height over one period around the
  //    frame plus the 5% quantile of the height minus that mean (the hooves of a reconstruction
  //    drift by 100-150 mm as its body size changes along the way);
  //  - the height limit max(height_tolerance_mm, noisy_height_fraction x the swing height,
  //    noise_sigmas x the smoothed noise), the speed limit at least noise_sigmas x the smoothed
  //    velocity noise, the strike tolerance at least the noise term of the height limit;
  //  - swings shorter than min_swing_period x T merged, contacts shorter than
  //    min_contact_period x T dropped;
  //  - one strike per period: of two strikes closer than min_stride_period x T the one whose
  //    intervals to its neighbours lie further from T is dropped; an interval longer than
  //    max_stride_period x T (a missed strike) is not a cycle.
  // noise_ratio 0 = never adapt. On the shared data's clean recordings (VHDC, the MANN dog) the
  // plain answer stands: VHDC noise is at most 0.067 x the limit; the dog clips above 0.1 are
  // aperiodic or agree with their period (docs/gait.md).
  double noise_ratio = 0.1;
  double noise_sigmas = 3.0;
  double smoothing_period = 0.15;
  double min_swing_period = 0.2;
  double min_contact_period = 0.1;
  double min_periodicity = 0.5;
  double noisy_height_fraction = 0.5;
  double min_stride_period = 0.7;
  double max_stride_period = 1.5;

  bool IsValid(std::string* error) const;
};

// Duration statistics of a list of cycles.
struct StrideStats {
  int strides = 0;
  double mean_s = 0, sd_s = 0;  // sd with n - 1 (0 for a single stride)
  double cv = 0;                // sd / mean
  double frequency_hz = 0;      // 1 / mean, 0 without strides
};

// A frame interval [first, last], inclusive, in frames of the analysed motion.
struct FrameSpan {
  int64_t first = 0, last = 0;
  int64_t length() const { return last - first + 1; }
};

struct HoofCycles {
  std::string hoof;                 // "lf", "rf", "lh", "rh"
  std::string marker;               // marker name the hoof was read from
  double floor_mm = 0;              // estimated floor level (height of the marker in stance), mm;
                                    // noise-adapted: the median of the trend-following floor
  double height_threshold_mm = 0;   // contact height limit above the floor actually used
  double noise_mm = 0;              // per-frame height noise (robust sd of second differences)
  double speed_threshold_mm_s = 0;  // contact speed limit actually used
  std::vector<FrameSpan> contacts;
  std::vector<int64_t> strikes;   // first frames of contacts that follow an observed swing
  std::vector<FrameSpan> cycles;  // strike .. next strike - 1, no unknown frames inside
  StrideStats stats;
};

struct TrialCycles {
  int64_t trial_id = 0;  // database id, 0 for a motion not from a database
  std::string trial;     // trial name
  std::string label;     // class label of the trial (e.g. "walk")
  double fps = 0;
  int64_t frames = 0;
  std::array<double, 2> belt_velocity_mm_s{};  // horizontal (x, y) ground velocity under stance
  std::array<HoofCycles, 4> hooves;            // lf, rf, lh, rh
  int reference_hoof = 0;
  StrideStats stride;  // = hooves[reference_hoof].stats
  // The noise-adapted analysis ran (CycleOptions::noise_ratio). period_s and periodicity: the
  // stride period estimate (s; 0 = not periodic) and its autocorrelation (0..1), set when some
  // hoof's noise passed the gate (0 otherwise).
  bool noise_adapted = false;
  double period_s = 0;
  double periodicity = 0;

  // Annotations for this trial (kinds "contact", "strike", "cycle"; source "cycles").
  std::vector<Annotation> to_annotations() const;
  // JSON object: {"trial_id","trial","label","fps","frames","belt_velocity_mm_s":[x,y],
  //  "reference_hoof","strides","mean_s","sd_s","cv","frequency_hz","noise_adapted","period_s",
  //  "periodicity",
  //  "hooves":[{"hoof","marker","floor_mm","height_threshold_mm","speed_threshold_mm_s","noise_mm",
  //             "contacts":[[first,last],...],"strikes":[...],
  //             "cycles":[[first,last],...],"strides","mean_s","sd_s","cv","frequency_hz"}]}
  std::string to_json() const;
};

// Detects contacts, strikes and cycles of the four hooves of one motion.
TrialCycles detect_cycles(const Motion& motion, const RoleIndices& roles, const CycleOptions& options = {});

// Statistics of cycle durations at `fps`.
StrideStats stride_stats(const std::vector<FrameSpan>& cycles, double fps);

// Runs detect_cycles on trials of a database (all when `trial_ids` is empty) with the marker
// set recorded for each trial (falling back to the built-in template that fits its markers).
// With `store`, each trial's earlier "cycles" annotations of the kinds strike/contact/cycle are
// replaced by the new ones, all trials in one transaction.
std::vector<TrialCycles> detect_cycles(Database& db, const CycleOptions& options,
                                       const std::vector<int64_t>& trial_ids = {}, bool store = true);

// Cycles of the given hoof stored in the database (kind "cycle", label = hoof), preferring
// source "cycles" and otherwise any source, per trial: what the evaluation uses as its units.
std::vector<Annotation> stored_cycles(const Database& db, int64_t trial_id, const std::string& hoof = "lf");

}  // namespace quadmotion::retrieval
