// 2D input to reconstruction and to recognition from 2D. Points are given in an image plane
// with x right and y up: in mm for orthographic (synthetic) input, or in normalised camera
// coordinates (pixels through the intrinsics, y flipped) times a per-sequence weak-perspective
// scale for pinhole input. Missing points are NaN; the energy uses only the points present.
// Sources: synthetic projections of a database trial (with an optional DeepLabCut-like error
// model), or 2D tracks mapped to roles by a keypoint map and a camera model.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "quadmotion/camera.hpp"
#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/reconstruction/views.hpp"

namespace quadmotion {
struct Motion;
struct Track2D;
}  // namespace quadmotion

namespace quadmotion::reconstruction {
class MultiViewIndex;
class MultiViewPrior;
class NeighbourSource;

struct Input2D {
  std::string source;  // file or "trial T @ az A el E"
  double fps = 30.0;
  int64_t frames = 0;
  std::vector<float> points;  // frames x 10 (head, LF, RF, LH, RH; x right, y up), NaN = missing
  // Optional trunk points in the same units: frames x 4 (root x, y; heading x, y), NaN =
  // missing; empty = the input has none. Not part of F_2D10; the control energy uses them.
  std::vector<float> trunk;
  std::string units = "mm";  // "mm" or "normalised" (pinhole; reconstruct estimates the scale)
  // Optional ground truth (synthetic input): frames x truth_markers x 3, normalised, mm.
  std::vector<std::string> truth_markers;
  std::vector<float> truth;
  std::optional<View> true_view;
  // Optional detector confidence per point (DeepLabCut likelihood in [0, 1]): frames x 5 in
  // point order, and frames x 2 for the trunk points; empty = none (every point counts).
  // Recognition from 2D treats a point below its threshold as missing.
  std::vector<float> likelihood;
  std::vector<float> trunk_likelihood;
  std::vector<std::string> warnings;  // e.g. "frame 12: 2 of 5 points, not reconstructed"
  const float* frame(int64_t f) const { return points.data() + f * kDim2D; }
  const float* trunk_frame(int64_t f) const { return trunk.empty() ? nullptr : trunk.data() + f * kDimTrunk; }
};

// A DeepLabCut-like error model for synthetic 2D input (docs/recognition2d.md), built from
// the measured statistics of 169 real prediction tracks of walking horses (15 fps; share of
// frames with likelihood below 0.5 / 0.9 per keypoint; ../shared/data/README.md):
// - geometry: the horse walks along its heading at `speed_mm_s` past a camera `distance_mm`
//   away in the direction of the nominal view at the track's middle frame, so a side view
//   sweeps in azimuth and a front (back) view grows (shrinks) as the horse walks towards
//   (away from) the camera; per frame an orthographic projection at the current view,
//   times pixels_per_mm x distance / current distance (weak perspective). The output is in
//   pixels of unknown scale (Input2D::units "normalised"): the recogniser estimates it.
// - jitter: Gaussian, `jitter_px` per coordinate for confident points and
//   `uncertain_jitter_px` for points with likelihood in [0.5, 0.9);
// - dropouts: per point a two-state Markov chain (mean run `dropout_run` frames) whose
//   stationary share is `low_rate` (likelihood < 0.5: the position is another leg's point
//   or lies up to `wild_px` off) and `uncertain_rate` (< 0.9, including the low ones); the
//   rates are those of the camera-side legs, and the near/far hooves trade rates when the
//   camera sees the animal's right side;
// - leg swaps: runs (mean `swap_run` frames) of a left/right exchange of the fore or the
//   hind pair, in `swap_rate` of the frames, with confident likelihoods (DeepLabCut is sure
//   of the wrong leg).
// Deterministic for a seed; the random numbers do not depend on the trial's content.
struct DlcNoiseOptions {
  bool enabled = false;
  double jitter_px = 3.0;
  double uncertain_jitter_px = 8.0;
  double wild_px = 120.0;
  double swap_rate = 0.075;
  double swap_run = 3.0;
  double dropout_run = 3.0;
  // head (Nostril/Poll), LF, RF, LH, RH hooves; then the trunk points Withers and Hip.
  std::array<double, 5> low_rate = {0.15, 0.03, 0.06, 0.08, 0.10};
  std::array<double, 5> uncertain_rate = {0.17, 0.15, 0.20, 0.36, 0.34};
  std::array<double, 2> trunk_low_rate = {0.04, 0.14};
  std::array<double, 2> trunk_uncertain_rate = {0.10, 0.45};
  double pixels_per_mm = 0.4;       // at the nominal distance (a 2.5 m horse ~ 1000 px)
  double distance_mm = 10000.0;     // camera to horse at the track's middle frame
  double speed_mm_s = 1500.0;       // walking speed past the camera
  double min_distance_mm = 2500.0;  // the walk towards the camera stops here
  double fps = 15.0;                // the tracks' rate (the trial is resampled to it)
  bool IsValid(std::string* error) const;
};

struct SyntheticInputOptions {
  View view;
  double fps = 30.0;     // the trial is resampled to this rate first; 0 = its own
  double noise_mm = 0;   // Gaussian noise per image coordinate (mm in the image plane)
  double drop_rate = 0;  // probability that a point is missing in a frame
  uint64_t seed = 1;
  bool trunk = true;    // also project the root and heading markers (Input2D::trunk)
  DlcNoiseOptions dlc;  // enabled: the DeepLabCut-like model instead of noise_mm / drop_rate
  // A track cut from the (resampled) trial: `frames` frames from `first_frame` (0 = to the end).
  int64_t first_frame = 0;
  int64_t frames = 0;
  bool IsValid(std::string* error) const;
};
// A motion (database trial) seen from `view`: the five points of every frame projected
// orthographically (not centred; the index centres), with the true normalised pose attached.
Input2D synthetic_input(const Motion& motion, const MarkerSet& markerset,
                        const SyntheticInputOptions& options);

// Keypoint names -> roles ("head", "root", "heading", "hoof_lf", ...; several names may map
// to one role: the first present one is used per frame, e.g. nose, else poll). JSON:
//   {"name": "horse-dlc", "roles": {"nose": "head", "poll": "head", "withers": "root", ...}}
struct KeypointMap {
  std::string name;
  std::vector<std::pair<std::string, Role>> keypoints;  // in priority order per role
  static KeypointMap from_json(const std::string& text, const std::string& source = "<json>");
  static KeypointMap load(const std::filesystem::path& path);
};
// Built-in maps by name ("horse-dlc" for ../shared/data/horse-dlc) or a JSON path.
KeypointMap resolve_keypoint_map(const std::string& name_or_path);

struct CameraModel {
  enum class Kind { kOrthographic, kPinhole };
  Kind kind = Kind::kOrthographic;
  camera::Intrinsics intrinsics;  // pinhole only
  // Orthographic: image units per mm of the input (pixels of an orthographic rendering);
  // the input is divided by it. 1 = the input is in mm.
  double pixels_per_mm = 1.0;
};

// 2D input from a track (io::read_track2d): the mapped keypoints per frame; image y is
// flipped to point up. Throws InvalidArgument when no keypoint name matches the map, naming
// the track's names and the map's. Frames with fewer than `min_points` of the five points
// get a warning and are left NaN (not reconstructed).
Input2D input_from_track(const Track2D& track, const KeypointMap& map, const CameraModel& camera,
                         int min_points = 3);

// The F_2D10 rows of an input (centred per frame over the points present; frames with a
// missing point or fewer than 5 points are invalid), scaled by `scale` (mm per input unit),
// as a FeatureMatrix that recognition::recognize takes against MultiViewIndex::entries().
features::FeatureMatrix features_2d(const Input2D& input, double scale = 1.0);

// mm per input unit for input of unknown scale (pixels, normalised pinhole coordinates):
// starts from the ratio of the mean F_2D10 size (RMS distance of the points to their
// centroid) of the index entries to the input's, then `iterations` times replaces it by the
// median over the complete input frames of size(nearest entry) / size(frame); then (when
// iterations > 0) picks the scale in [0.7, 1.5] x that one whose input shapes lie nearest
// to an entry relative to their size (median over up to 100 frames; docs/reconstruction.md).
// Throws InvalidArgument when the input has no complete frame.
double estimate_scale(const MultiViewIndex& mv, const Input2D& input, int iterations = 3,
                      const index::RowRanges* excluded = nullptr);
// The same with the searches sent to `source` (in batches) and the entries read from `prior`.
double estimate_scale(const MultiViewPrior& prior, const NeighbourSource& source, const Input2D& input,
                      int iterations = 3, const index::RowRanges* excluded = nullptr);

// One scale that fits, with its criterion (the median relative residual; lower is better).
struct ScaleCandidate {
  double scale = 0;
  double criterion = 0;  // NaN when iterations == 0 (no residual search)
};
// A local minimum of the criterion within this factor of the best is reported as a candidate.
inline constexpr double kScaleAmbiguity = 1.10;
// What estimate_scale finds: `scale` (= candidates.front().scale, what estimate_scale returns)
// and every scale that fits about as well (a local minimum of the coarse criterion within
// kScaleAmbiguity of the best, refined like the best): the coarse grid's best first, then
// the others by their criterion. More than one candidate
// means the input's shape fits animals of different sizes in the database: one uncalibrated
// view cannot tell which (give the scale or a camera file).
struct ScaleEstimate {
  double scale = 0;
  std::vector<ScaleCandidate> candidates;
  bool ambiguous(double spread = 0.05) const;  // two candidates differ by more than `spread`
};
// The warning for an ambiguous estimate: the candidates and the options that fix the scale.
std::string scale_ambiguity_warning(const Input2D& input, const ScaleEstimate& estimate);
ScaleEstimate estimate_scale_candidates(const MultiViewIndex& mv, const Input2D& input, int iterations = 3,
                                        const index::RowRanges* excluded = nullptr);
ScaleEstimate estimate_scale_candidates(const MultiViewPrior& prior, const NeighbourSource& source,
                                        const Input2D& input, int iterations = 3,
                                        const index::RowRanges* excluded = nullptr);

}  // namespace quadmotion::reconstruction
