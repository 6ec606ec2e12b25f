// Reconstruction of 3D quadruped motion from 2D input, and recognition from 2D (the paper's
// sections 4.3, 6 and 7.2-7.3; DESIGN.md "Reconstruction from 2D").
//
// Views. A view (azimuth a, elevation e, degrees) is an orthographic camera on a sphere around
// the normalised animal (root at the origin, facing +X, Z up; features.hpp). The camera sits
// in direction d = (cos e cos a, cos e sin a, sin e) and looks along -d: a = 0 is the front
// view, a = 90 the animal's left side (+Y), a = 180 the back, e = 90 the top. The image basis
// is right = (-sin a, cos a, 0), up = (-sin e cos a, -sin e sin a, cos e): image x to the
// right, image y up, mm. F_2D10 of a frame at a view = the five feature points (head, LF, RF,
// LH, RH) projected to (x, y) and centred at their 2D centroid: 10 floats, mm.
//
// Multi-view index. Every valid database frame (at the index rate, 30 Hz by default) at every
// view of a grid (default azimuth 0-350 step 10 x elevation 0-90 step 10 = 360 views) is one
// entry; all entries live in one KnnIndex (10 dimensions). The entries are laid out as a
// FeatureDatabase (dim 10) whose "trials" are (database trial, view) pairs, trial-major: all
// views of one trial are contiguous, and each pseudo-trial keeps the database trial's id,
// name, subject, session and label. So the LNG, retrieval::excluded_rows and the Recognizer
// work on it unchanged: LNG paths stay inside one trial and one view (a camera does not
// jump), and excluding a trial removes all its views. Next to it: the full normalised 3D pose
// (all markers of the marker set) of every database frame, for the reconstruction prior.
//
// 2D input. Points are given in an image plane with x right and y up: in mm for orthographic
// (synthetic) input, or in normalised camera coordinates (pixels through the intrinsics, y
// flipped) times a per-sequence weak-perspective scale for pinhole input. Missing points are
// NaN; the energy uses only the points present.
//
// Reconstruction, per frame t (online; frame t uses frames <= t only): kNN (k distinct
// database frames, each by its nearest entry) of the frame's F_2D10 in the multi-view
// index -> the neighbours' full 3D poses -> a local PCA
// prior (mean M_t, basis U_t, variances) -> the pose minimising
//   alpha E_p + beta E_c + gamma E_s
//   E_p = Mahalanobis distance of the pose to M_t in the PCA space, / number of components;
//   E_c = || centre(project_view(P_t)) - p_t ||^2 over the 2D points present, / their count*2;
//   E_s = || P_t - 2 P_{t-1} + P_{t-2} ||^2, / (markers*3) (frames 0 and 1: gamma treated as 0).
// For a fixed orthographic view the problem is linear least squares in the PCA coefficients
// (solved in closed form); the view comes from the neighbours (a weighted mean of their
// views, pooled over the frames so far for a static camera) and is then refined with Ceres,
// which makes it non-linear. Baselines on the same
// input: the nearest neighbour's pose and the plain mean of the k neighbours' poses.
// Errors are mean Euclidean distances in cm between reconstructed and true normalised
// markers (root-relative unless ErrorMetric says centroid), over head and hooves
// ("head+hooves": the head markers and the four hoof markers) and over all markers.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "quadmotion/camera.hpp"
#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/motion.hpp"
#include "quadmotion/recognition.hpp"

namespace quadmotion {
class Database;
class Progress;
namespace report {
class HtmlReport;
struct Table;
}  // namespace report
}  // namespace quadmotion

namespace quadmotion::reconstruction {

inline constexpr int kDim2D = 10;    // F_2D10
inline constexpr int kDimTrunk = 4;  // root and heading 2D points (x, y each), not part of F_2D10

// ---- views ----

struct View {
  double azimuth = 0;    // degrees
  double elevation = 0;  // degrees
};

// A rectangular grid of views: every azimuth x every elevation (azimuth-major: view index =
// ia * elevations.size() + ie).
struct ViewGrid {
  std::vector<double> azimuths = {0,   10,  20,  30,  40,  50,  60,  70,  80,  90,  100, 110,
                                  120, 130, 140, 150, 160, 170, 180, 190, 200, 210, 220, 230,
                                  240, 250, 260, 270, 280, 290, 300, 310, 320, 330, 340, 350};
  std::vector<double> elevations = {0, 10, 20, 30, 40, 50, 60, 70, 80, 90};

  int size() const { return static_cast<int>(azimuths.size() * elevations.size()); }
  View view(int index) const;
  // Parses "first:step:last" (inclusive, e.g. "0:10:350"), a single value "90" or a comma list
  // "0,45,90" for each axis. Throws InvalidArgument for an empty grid, a zero or negative step
  // or a non-number, naming the text.
  static ViewGrid parse(const std::string& azimuths, const std::string& elevations);
  bool IsValid(std::string* error) const;  // non-empty, finite, elevations within [-90, 90]
};

struct ViewBasis {
  std::array<double, 3> right, up, toward_camera;  // unit vectors, world (normalised animal) frame
};
ViewBasis view_basis(const View& view);
// Angle between two views' directions toward the camera, degrees in [0, 180].
double view_angle_deg(const View& a, const View& b);

// F_2D10 of five normalised 3D points (15 floats: head, LF, RF, LH, RH) at `view`: out[10].
// NaN in, NaN out.
void project_f2d10(const float* points15, const View& view, float* out10);
// Orthographic projection of any 3D point at `view` (not centred): (x, y) in mm.
std::array<double, 2> project_point(const std::array<double, 3>& p, const View& view);

// ---- multi-view index ----

struct MultiViewOptions {
  ViewGrid grid;
  double fps = 30.0;      // index rate (database trials are resampled); 0 = own rate
  std::string markerset;  // empty = each trial's own (all trials must share one marker set)
  index::IndexOptions index;
  bool IsValid(std::string* error) const;
};

// The full normalised 3D poses of a database: one row per valid frame (the same frames and
// row order as `points`), markers x 3 floats, mm, normalised like features::normalised_points
// (root at the origin, facing +X). Frames whose feature markers are missing are left out (as
// in the FeatureDatabase); other missing markers are NaN in the row.
struct PoseDatabase {
  MarkerSet markerset;
  std::vector<std::string> markers;    // marker names, row layout order
  std::vector<int> head_hoof_markers;  // indices into markers: head markers and the four hooves
  features::FeatureDatabase points;    // pos features (the five normalised points), mm
  std::vector<float> poses;            // rows x markers.size() x 3
  int num_markers() const { return static_cast<int>(markers.size()); }
  int pose_dim() const { return num_markers() * 3; }
  const float* pose(int64_t row) const { return poses.data() + row * pose_dim(); }
};

// Normalised full pose of every frame of one motion (frames x markers x 3; NaN rows where the
// feature markers are missing), markers in `set` order.
std::vector<float> normalised_pose(const Motion& motion, const MarkerSet& set);

class MultiViewIndex {
 public:
  MultiViewIndex();
  MultiViewIndex(MultiViewIndex&&) noexcept;
  MultiViewIndex& operator=(MultiViewIndex&&) noexcept;
  ~MultiViewIndex();

  // Every trial of `db` (or the in-memory motions, trial ids 1..n). Throws InvalidArgument
  // on invalid options, trials with different marker sets or a database without frames.
  static MultiViewIndex build(const Database& db, const MultiViewOptions& options,
                              Progress* progress = nullptr);
  static MultiViewIndex build(std::span<const Motion> motions, const MarkerSet& markerset,
                              const MultiViewOptions& options, Progress* progress = nullptr);

  const MultiViewOptions& options() const { return options_; }
  const ViewGrid& grid() const { return options_.grid; }
  const PoseDatabase& poses() const { return poses_; }
  // The entries (dim 10, one pseudo-trial per (trial, view)) and the kd-tree over them.
  // entries() is the row map (trials and per-row maps; no values): the index keeps the only
  // copy of the values, read one entry back with entry(row). This keeps the index within 2x
  // the raw features.
  const features::RowMap& entries() const { return entries_; }
  std::array<float, kDim2D> entry(int64_t row) const;
  const index::KnnIndex& index() const { return index_; }
  int64_t size() const { return entries_.rows(); }
  // Pose row (into poses()) and view index (into grid()) of an entry.
  int64_t pose_row(int64_t entry) const;
  int view_of(int64_t entry) const;
  // Bytes of the entries, the per-entry maps and the index (what the 3D data does not count).
  size_t memory_bytes() const;
  double build_seconds() const { return build_seconds_; }

 private:
  MultiViewOptions options_;
  PoseDatabase poses_;
  features::RowMap entries_;
  std::vector<int32_t> entry_view_;        // per pseudo-trial: view index
  std::vector<int32_t> entry_pose_trial_;  // per pseudo-trial: index into poses_.points.trials
  index::KnnIndex index_;
  double build_seconds_ = 0;
};

// ---- 2D input ----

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

// ---- reconstruction ----

struct ReconstructionOptions {
  // Defaults chosen by cross-validation between the VHDC sessions (tuned on M1 -> M2,
  // checked on M2 -> M1; docs/reconstruction.md). E_p is unitless, E_c and E_s are mm^2, so
  // beta = 0.01 weighs a 10 mm 2D residual like one standard deviation of the prior.
  int k = 64;          // neighbours from the multi-view index
  double alpha = 1.0;  // prior weight
  double beta = 0.01;  // 2D control weight (per mm^2)
  // Smoothness weight (per mm^2): with trunk points and the placement offset, 0.0001 is as
  // good as 0 on side views and keeps the front views from running away (0.0003 made the
  // trot front view at elevation 0 19 cm against the k-mean's 14; docs/reconstruction.md).
  double gamma = 0.0001;
  int components = 0;  // PCA components; 0 = explain `variance` of the neighbours
  double variance = 0.99;
  double regularisation = 1e-6;  // added to the PCA variances (relative), so none is singular
  bool refine_view = true;       // Ceres refinement of the view (and the weak-perspective scale)
  double refine_range = 20.0;    // degrees the refinement may move azimuth and elevation
  double scale = 0;              // mm per input unit; 0 = estimate (1 for "mm" input)
  // With scale = 0: the first frame's scale (mm per input unit) before the per-frame
  // refinement; 0 = the ratio of the index's mean F_2D10 size to the first frame's.
  // reconstruct() sets it from estimate_scale() when the input has complete frames.
  double scale_start = 0;
  // Neighbours are k distinct database frames (each by its nearest view): the index holds
  // every frame at ~360 views, so the k nearest entries are otherwise a few frames seen from
  // neighbouring views, and the prior's mean and covariance describe far fewer poses than k.
  // Up to `candidates` x k entries are searched to find them. On by default (VHDC M1 -> M2,
  // the tuning direction: side views 9.08 -> 8.96 cm; docs/reconstruction.md).
  bool distinct_frames = true;
  int candidates = 8;
  // A known view (an oracle in the evaluation, a calibrated camera): replaces the estimate
  // from the neighbours; refine_view still refines around it.
  std::optional<View> known_view;
  // The camera does not move relative to the animal during the sequence (a treadmill, a
  // tripod; the evaluation's synthetic input): the view is the mean of the per-frame
  // estimates so far (online: frames <= t), taken over the largest cluster of estimates
  // (those within 30 degrees of one another), so front/back mirror estimates are not
  // averaged into a view between them. Off: every frame's own estimate (a moving camera).
  bool static_camera = true;
  // Static camera with distinct_frames: once 5 frames are pooled, only index entries whose
  // view lies within view_gate degrees of the pooled view are neighbours (the others are the
  // animal seen from elsewhere, e.g. the mirror view); 0 = no gate.
  double view_gate = 0;
  // Use the root and heading 2D points (Input2D::trunk: withers and croup in DeepLabCut
  // labels) in E_c when the input has them. The kNN query stays F_2D10 (the index holds the
  // five points), but the control energy then sees where the five points lie relative to the
  // trunk, which the centred five points alone do not carry (docs/reconstruction.md).
  bool trunk_points = true;
  // Marker placement: with trunk points, the pose may also translate every marker but the root
  // by an offset d (mm, normalised frame), a prior N(d_bar, placement_sigma^2) per axis around
  // the running mean d_bar of the earlier frames' estimates (a placement is constant over a
  // sequence). Another session, subject or a DeepLabCut labeller puts the withers marker
  // elsewhere against the hooves than the database did; 0 = off.
  double placement_sigma = 30.0;
  bool IsValid(std::string* error) const;
};

struct FrameReconstruction {
  int64_t frame = 0;
  bool valid = false;            // false: too few 2D points; pose is NaN and a warning was recorded
  std::vector<float> pose;       // markers x 3, normalised, mm
  std::vector<float> nn_pose;    // baseline: the nearest neighbour's pose
  std::vector<float> mean_pose;  // baseline: plain mean of the k neighbours
  View view;                     // estimated view
  double scale = 1.0;            // mm per input unit used
  double e_prior = 0, e_control = 0, e_smooth = 0;  // the terms (each divided by its count)
  std::array<double, 3> offset{};                   // placement offset (mm; 0 when not solved)
  int points = 0;                                   // 2D points present
  int neighbours = 0;
  std::string warning;  // why the frame is invalid (empty when valid)
};

class Reconstructor {
 public:
  // `mv` must outlive the reconstructor; `excluded` entries are never used (a query's own
  // trial, session or subject: retrieval::excluded_rows(mv.entries(), ...)).
  Reconstructor(const MultiViewIndex& mv, const ReconstructionOptions& options,
                index::RowRanges excluded = {});
  // Reconstructs the next frame from its 10 input values (x, y per point; NaN = missing)
  // and, optionally, the 4 trunk values (root x, y; heading x, y; NaN = missing) in the
  // same image units.
  const FrameReconstruction& push(const float* points2d, const float* trunk2d = nullptr);
  void reset();
  const ReconstructionOptions& options() const { return options_; }

 private:
  struct State;
  const MultiViewIndex* mv_;
  ReconstructionOptions options_;
  index::RowRanges excluded_;
  std::shared_ptr<State> state_;
};

struct ReconstructionResult {
  std::vector<std::string> markers;
  double fps = 30.0;
  std::vector<FrameReconstruction> frames;
  std::vector<std::string> warnings;
  double seconds = 0;
  // Mean error (cm) against input.truth over the valid frames: {"full", "nn", "mean"} x
  // {"head+hooves", "all"}; empty when there is no truth.
  std::map<std::string, std::map<std::string, double>> errors;
  // The reconstruction as a Motion (markers in mm, normalised frame, Z up); invalid frames NaN.
  Motion to_motion() const;
  // Over the valid frames: the mean view (azimuth as a circular mean; none without valid
  // frames) and the mean placement offset (mm; the reconstructor's running estimate).
  std::optional<View> mean_view() const;
  std::array<double, 3> mean_offset() const;
  // CSV: frame, time (s), <marker>_x, _y, _z ..., azimuth, elevation, scale, e_prior, e_control,
  // e_smooth, points, neighbours, offset_x, _y, _z (keys documented in docs/reconstruction.md).
  // .c3d and .trc: markers only.
  void write(const std::filesystem::path& path) const;
  std::string summary_json() const;
};

// Every frame of `input` through one Reconstructor; errors filled when input has truth.
ReconstructionResult reconstruct(const MultiViewIndex& mv, const Input2D& input,
                                 const ReconstructionOptions& options, const index::RowRanges& excluded = {});

// ---- evaluation (the paper's figure 6) ----

// How a reconstructed (or baseline) pose is compared with the truth. Both are normalised
// (root at the origin, facing +X, mm); the error is the mean Euclidean distance (cm) over the
// head markers and the four hooves (plus the root marker with include_root).
struct ErrorMetric {
  enum class Align {
    kRoot,      // as they are: root-relative (a rigid offset of the markers against the root counts)
    kCentroid,  // the pose translated so that the centroid of the compared markers matches the truth's
                // (centred 2D input carries no translation, so this offset is unobservable)
  };
  Align align = Align::kRoot;
  bool include_root = false;  // count the root marker (Withers) too: 0 under kRoot
};
std::string align_name(ErrorMetric::Align align);         // "root", "centroid"
ErrorMetric::Align parse_align(const std::string& name);  // throws InvalidArgument

struct EvalOptions {
  // The input views: paper grid azimuth 0-180 step 5 x elevation 0-60 step 10.
  ViewGrid views = ViewGrid::parse("0:5:180", "0:10:60");
  MultiViewOptions index;  // the index's own grid (360 views by default)
  ReconstructionOptions reconstruction;
  retrieval::Exclude exclude = retrieval::Exclude::kSameTrial;
  double noise_mm = 0;
  // Per query trial and view, at most this many consecutive frames from the trial's middle
  // (0 = all); keeps a full grid affordable.
  int frames_per_query = 0;
  int max_queries_per_class = 0;  // 0 = every labelled trial
  int threads = 0;                // 0 = hardware concurrency; results do not depend on it
  ErrorMetric metric;
  // Diagnostics (oracles, not methods): oracle_view gives the reconstructor each input's true
  // view (ReconstructionOptions::known_view); oracle adds the method "oracle", the database
  // frame nearest to the truth under the metric (among the frames the query may use): the
  // lower bound of any method that returns a database pose.
  bool oracle_view = false;
  bool oracle = false;
  bool IsValid(std::string* error) const;
};

struct EvalResult {
  std::string split;  // "trial", "session", "subject" or "test"
  ViewGrid views;
  std::vector<std::string> classes;  // query gaits
  ReconstructionOptions reconstruction;
  ErrorMetric metric;
  bool oracle_view = false;
  std::vector<std::string> methods;  // "full", "nn", "mean" (and "oracle")
  // error_cm[method][class][view index]: mean error over head+hooves (cm, options.metric);
  // methods as listed; class "all" included. error_all_cm the same over all markers.
  std::map<std::string, std::map<std::string, std::vector<double>>> error_cm, error_all_cm;
  // view_error_deg[class][view index]: mean angle (degrees) between the estimated and the true view.
  std::map<std::string, std::vector<double>> view_error_deg;
  int64_t query_trials = 0, frames = 0;
  std::vector<std::string> figures;
  double seconds = 0;
  std::string to_json() const;  // reconstruction.json, keys in docs/reconstruction.md
  std::vector<report::Table> tables() const;
  // Mean over the cells with azimuth in [az0, az1] and elevation in [el0, el1].
  double mean_error(const std::string& method, const std::string& cls, double az0, double az1, double el0,
                    double el1) const;
  double mean_view_error(const std::string& cls, double az0, double az1, double el0, double el1) const;
};

// Reconstructs every labelled query trial (of `test`, else of `db` with options.exclude) at
// every view of options.views from its synthetic 2D projection, with the full method and both
// baselines on the same input.
EvalResult evaluate(const Database& db, const Database* test, const EvalOptions& options,
                    Progress* progress = nullptr);
// Heat maps (azimuth x elevation, blue low to red high), one per gait and method, SVG + PNG.
void write_figures(EvalResult& result, const std::filesystem::path& dir);
// The demo's step: a coarse grid on the synthetic default (leave-one-horse-out), the JSON,
// the figures and a table in `report`.
EvalResult run_demo_evaluation(const Database& db, const std::filesystem::path& dir,
                               const std::string& figure_prefix, report::HtmlReport& report,
                               const EvalOptions& options = {});

// ---- recognition from 2D ----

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
// true` and `eval recognition-2d --zero-step true` turn them on.
inline recognition::RecognizerOptions recognizer_2d_defaults() {
  recognition::RecognizerOptions o;
  o.allow_zero_step = false;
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

// The exact k nearest entries of `query` (10 floats, NaN = missing point; at least two
// points present, not necessarily centred) under the distance over the points present,
// both sides centred on them. With swap_invariant the least distance over the four swap
// variants. A scan of every entry; sorted by (distance, row).
std::vector<index::Neighbour> subset_knn(const MultiViewIndex& mv, const float* query, int k,
                                         bool swap_invariant, const index::RowRanges* excluded = nullptr);

struct Recognition2DEvalOptions {
  recognition::EvalOptions recognition;                      // methods, k, window, exclude
  ViewGrid views = ViewGrid::parse("60:10:120", "0:10:40");  // input views (the side half)
  MultiViewOptions index;
  double noise_mm = 0;
  // Per query trial and view, at most this many consecutive frames from the trial's middle
  // (0 = all); keeps a large grid affordable.
  int frames_per_query = 0;
  int threads = 0;  // 0 = hardware concurrency; results do not depend on it
  // The stand-in for real DeepLabCut tracks: with dlc.enabled every (query, view) is cut into
  // consecutive tracks of log-normal length (median track_median_frames, sigma 0.5, within
  // [track_min_frames, track_max_frames]) at dlc.fps, each with its own noise, camera
  // distance and pixel scale (x 0.7-1.4 of dlc's); noise_mm and frames_per_query are unused.
  DlcNoiseOptions dlc;
  double track_median_frames = 56;
  int track_min_frames = 11, track_max_frames = 128;
  // robust: recognize_2d with `robust2d` per track (likelihoods, missing points, swaps,
  // smoothing; every frame is scored, an unusable or refused one as its label or unknown);
  // else the plain path: features_2d (scale estimated for pixel input) and
  // recognition::recognize, scoring the frames with all five points.
  bool robust = false;
  Recognition2DOptions robust2d;
  uint64_t seed = 1;  // of the noise (per job and track derived from it)
  bool IsValid(std::string* error) const;
};
struct Recognition2DEvalResult {
  std::string split;  // "trial", "session", "subject" or "test"
  ViewGrid views;
  std::vector<std::string> classes;  // database classes
  int64_t entries = 0, query_trials = 0, query_frames = 0, invalid_frames = 0;
  double index_seconds = 0, seconds = 0;
  // accuracy[method][view index] over all query frames of that view; per class in per_class.
  std::map<std::string, std::vector<double>> accuracy;
  std::map<std::string, std::map<std::string, recognition::Score>> per_class;  // method -> class
  std::map<std::string, recognition::Score> overall;                           // method
  // per_view_class[method][view index][query class]: correct / unknown / wrong frames.
  std::map<std::string, std::vector<std::map<std::string, recognition::Score>>> per_view_class;
  int64_t tracks = 0, refused_tracks = 0;  // DeepLabCut stand-in: tracks, and those without a usable frame
  std::string to_json() const;
  std::vector<report::Table> tables() const;
};
// Every labelled query trial at every view through recognition::recognize over mv.entries().
Recognition2DEvalResult evaluate_recognition_2d(const Database& db, const Database* test,
                                                const Recognition2DEvalOptions& options,
                                                Progress* progress = nullptr);

}  // namespace quadmotion::reconstruction
