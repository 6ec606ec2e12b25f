// Gait measures per stride and per trial, for real 3D marker data and for 2D keypoint tracks:
// stride duration and frequency, stance and swing duration and duty factor per hoof, the limb
// phase of each hoof's strike relative to a reference hoof (Hildebrand 1965), stride length,
// left/right symmetry indices, and outlier strides flagged and left out of the summary.
//
// Contacts come from retrieval::detect_cycles (include/quadmotion/cycles.hpp). The default
// cue is the hoof height alone: a hoof is in stance while its recorded height is within
// max(height_tolerance_mm, height_fraction x its swing height) of its own floor level (the
// cycles detector with no smoothing, no speed test and no strike refinement). It needs no
// ground velocity (treadmill or overground alike) and is what plain threshold analyses of
// marker data use. `ContactCue::kHeightAndSpeed` is the `cycles` command's detector
// (smoothed height, the ground-velocity test, refined strikes); docs/gait.md compares the two.
//
// A stride runs from one strike of the reference hoof to the frame before its next strike.
// For each hoof, the stride's contact is the one that starts (strikes) inside the stride:
//   stance_s = that contact's duration, swing_s = from its end to the hoof's next strike,
//   duty = stance / (stance + swing), phase = (strike - stride start) / stride duration.
// The stride length is the horizontal distance the body travels over the ground in the
// stride: the root marker's displacement minus the ground's (the estimated treadmill belt
// velocity x the stride time; zero overground), or `belt_speed_mm_s` x the stride time when
// the belt speed is given.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "quadmotion/cycles.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/motion.hpp"

namespace quadmotion::gait {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

enum class ContactCue { kHeight, kHeightAndSpeed };
std::string cue_name(ContactCue cue);           // "height", "height+speed"
ContactCue parse_cue(const std::string& name);  // throws InvalidArgument naming the choices

struct GaitOptions {
  ContactCue cue = ContactCue::kHeight;
  // Reference hoof of the strides (0..3 = lf, rf, lh, rh). Hildebrand's convention: left hind.
  int reference_hoof = 2;
  // Height cue: contact height limit above the floor, max(height_tolerance_mm,
  // height_fraction x swing height), per hoof. 10% of the swing height reproduces the duty factors of an
  // independent height-threshold analysis of the VHDC data (docs/gait.md).
  double height_tolerance_mm = 5.0;
  double height_fraction = 0.10;
  // Overground: the ground does not move (the speed cue and the stride length use zero).
  bool overground = false;
  // Treadmill belt speed when known (mm/s, > 0); NaN = estimated from the stance hooves.
  double belt_speed_mm_s = kNaN;
  // A stride is an outlier when its duration lies outside [median / r, median x r] of the
  // trial's strides (a pause, a stumble, a missed strike), or when a hoof does not strike in
  // it. Outliers are listed and flagged but left out of the summary. (A hoof whose swing
  // runs past the end of the recording has no swing or duty in that stride: NaN, not an
  // outlier.)
  double outlier_ratio = 1.4;
  // Clean-up, as in retrieval::CycleOptions: shorter swings are merged into the contact
  // around them, shorter contacts dropped; longer NaN gaps make the state unknown.
  double min_swing_seconds = 0.04;
  double min_contact_seconds = 0.04;
  double max_gap_seconds = 0.1;

  bool IsValid(std::string* error) const;
  // The cycles detector's options for this cue.
  retrieval::CycleOptions cycle_options() const;
};

struct HoofStride {
  int64_t strike = -1;  // frame of the hoof's strike inside the stride, -1 = none
  double stance_s = kNaN;
  double swing_s = kNaN;
  double duty = kNaN;
  double phase = kNaN;  // (strike - stride first frame) / stride frames, in [0, 1)
};

struct Stride {
  int64_t first = 0, last = 0;  // frames [first, last] of the analysed motion
  double start_s = 0;           // first / fps
  double duration_s = 0;
  double frequency_hz = 0;
  double length_mm = kNaN;           // NaN when the body's displacement is unknown
  std::array<HoofStride, 4> hooves;  // lf, rf, lh, rh
  // A hoof's strike would lie beyond either end of the recording: its values are NaN, the
  // stride is not an outlier for that.
  bool truncated = false;
  bool outlier = false;
  std::string outlier_reason;  // "duration 2.610 s outside [...] s (...)", "hoof rf: no strike in the stride"
};

// Mean, sample standard deviation and coefficient of variation of the finite values.
struct Stat {
  int n = 0;
  double mean = kNaN, sd = kNaN, cv = kNaN;
};
Stat stat(const std::vector<double>& values);

struct GaitSummary {
  int strides = 0;  // all strides
  int used = 0;     // strides not flagged as outliers (the statistics below are over them)
  Stat duration_s, frequency_hz, length_mm;
  std::array<Stat, 4> stance_s, swing_s, duty, phase;  // per hoof
  // Robinson symmetry index 100 x (L - R) / ((L + R) / 2), fore and hind pairs, of the mean
  // stance duration and of the mean duty factor; 0 = symmetric.
  double si_stance_fore = kNaN, si_stance_hind = kNaN;
  double si_duty_fore = kNaN, si_duty_hind = kNaN;
  // Phase of the right hoof's strike after the left one's, fore and hind pair (fractions of a
  // stride, mean over the used strides); 0.5 = evenly spaced (symmetric walk and trot).
  double rf_after_lf = kNaN, rh_after_lh = kNaN;
};

struct GaitAnalysis {
  std::string trial, label, source;
  std::string input = "3d";  // "3d" or "2d"
  double fps = 0;
  int64_t frames = 0;
  int reference_hoof = 2;
  ContactCue cue = ContactCue::kHeight;
  bool overground = false;
  double belt_speed_mm_s = kNaN;   // used for the stride length (given or estimated)
  std::string length_unit = "mm";  // "mm", or "px" for 2D input in image units
  // The contacts were detected the noise-adapted way (retrieval::CycleOptions::noise_ratio:
  // hoof heights noisier than the contact band), with this stride period (s); 3D input only.
  bool noise_adapted = false;
  double period_s = 0;
  std::array<std::vector<retrieval::FrameSpan>, 4> contacts;  // all contacts per hoof
  std::vector<Stride> strides;
  GaitSummary summary;

  // JSON (keys in docs/gait.md).
  std::string to_json() const;
  // One row per stride and hoof: trial,stride,first,last,start_s,duration_s,frequency_hz,
  // length_mm,outlier,outlier_reason,hoof,strike,stance_s,swing_s,duty,phase
  std::string to_csv(bool header = true) const;
};

// Gait of one 3D motion; `roles` must give the four hooves (and the root for the stride
// length). Throws InvalidArgument for invalid options or a motion without a frame rate.
GaitAnalysis analyse_gait(const Motion& motion, const RoleIndices& roles, const GaitOptions& options = {});

// Gait from 2D hoof tracks, `points` frames x 10 (head, LF, RF, LH, RH; x right, y up, any
// image unit) and optional `root` frames x 2, at `fps`. The view (camera azimuth and
// elevation relative to the animal, as in reconstruction::View; nullopt = a side view) is
// taken into account: the image height of a hoof is corrected for the image motion along the
// ground at that view (in a view along the animal's axis, front or back, the image x carries
// no ground motion and is not used). Stances are found by the hoof's image velocity against
// the ground's (estimated: the densest cluster of the low hooves' image velocities; zero with
// `overground`), and each hoof's image height is measured above the level of its own current
// stance, so that the lateral offsets between stances, which an elevated camera sees in the
// image height, do not shift the contact threshold. Then the height cue of analyse_gait with
// only the relative threshold (no absolute mm tolerance). Stride lengths are in image units.
struct Gait2DView {
  double azimuth = 90, elevation = 0;  // degrees
};
struct Gait2DOptions {
  // A stance core is a run of frames where the hoof's image speed relative to the ground is at
  // most speed_fraction x its 95th percentile and its image height above a running floor (2 s
  // window) at most low_fraction x the 95th percentile of that; breaks of at most
  // core_merge_seconds where the hoof stays low are bridged, then cores shorter than
  // min_core_seconds dropped.
  double speed_fraction = 0.2;
  double low_fraction = 0.75;
  double core_merge_seconds = 0.1;
  double min_core_seconds = 0.1;
  // A contact frame moves against the ground at most contact_speed_fraction x the hoof's 95th
  // percentile speed relative to it (the height alone decides below that).
  double contact_speed_fraction = 0.5;

  bool IsValid(std::string* error) const;
};
GaitAnalysis analyse_gait_2d(const std::vector<float>& points, const std::vector<float>& root, double fps,
                             std::optional<Gait2DView> view, const GaitOptions& options = {},
                             const std::string& name = "2d", const Gait2DOptions& options_2d = {});

// Summary statistics and outlier flags of a list of strides (used by both analyses).
void summarise(GaitAnalysis& analysis, double outlier_ratio);

}  // namespace quadmotion::gait
