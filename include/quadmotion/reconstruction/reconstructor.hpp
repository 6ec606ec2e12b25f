// Reconstruction from 2D (the paper's section 6), per frame t (online; frame t uses frames
// <= t only): kNN (k distinct database frames, each by its nearest entry) of the frame's
// F_2D10 in the multi-view index -> the neighbours' full 3D poses -> a local PCA prior (mean
// M_t, basis U_t, variances) -> the pose minimising
//   alpha E_p + beta E_c + gamma E_s
//   E_p = Mahalanobis distance of the pose to M_t in the PCA space, / number of components;
//   E_c = || centre(project_view(P_t)) - p_t ||^2 over the 2D points present, / their count*2;
//   E_s = || P_t - 2 P_{t-1} + P_{t-2} ||^2, / (markers*3) (frames 0 and 1: gamma treated as 0).
// For a fixed orthographic view the problem is linear least squares in the PCA coefficients
// (solved in closed form); the view comes from the neighbours (a weighted mean of their
// views, pooled over the frames so far for a static camera) and is then refined with Ceres,
// which makes it non-linear. Baselines on the same input: the nearest neighbour's pose and
// the plain mean of the k neighbours' poses. Errors are mean Euclidean distances in cm
// between reconstructed and true normalised markers over head and hooves ("head+hooves": the
// head markers and the four hoof markers) and over all markers.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "quadmotion/camera.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/motion.hpp"
#include "quadmotion/reconstruction/views.hpp"

namespace quadmotion::reconstruction {
class MultiViewIndex;
class MultiViewPrior;
class NeighbourSource;
struct Input2D;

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
  // A calibrated camera (a camera file) of pinhole input in normalised image coordinates
  // (x right, y up): the direction from the animal to the camera is then known in every frame
  // from the image position of the root (the trunk root point, else the centroid of the points
  // present) as the camera's ray through it, so the view is fixed up to the animal's heading:
  // the elevation is the ray's, and with static_camera the heading (the view azimuth minus
  // the ray's world azimuth) is pooled over the frames instead of the view, so the view
  // follows the animal as it walks past the camera; refine_view then refines the scale only. reconstruct()
  // then places every valid frame in the world (place_in_world). Camera roll is not modelled: the image y
  // axis is taken as the world vertical's image.
  std::optional<camera::PinholeCamera> camera;
  // With a camera: the animal's withers height (mm, the root above the ground under the stance
  // hooves), when known. One view cannot tell a big animal far away from a small one near: the
  // depth comes from the reconstructed body, which has the database's size. Given the size,
  // place_in_world scales the poses and the depth by withers_height_mm / the reconstruction's
  // own withers height. NaN = not known (the database's size is assumed).
  double withers_height_mm = std::numeric_limits<double>::quiet_NaN();
  bool IsValid(std::string* error) const;
};

struct FrameReconstruction {
  int64_t frame = 0;
  bool valid = false;            // false: too few 2D points; pose is NaN and a warning was recorded
  std::vector<float> pose;       // markers x 3, normalised, mm
  std::vector<float> nn_pose;    // baseline: the nearest neighbour's pose
  std::vector<float> mean_pose;  // baseline: plain mean of the k neighbours
  View view;                     // estimated view
  View frame_view;               // this frame's own estimate from its neighbours (before pooling, refinement)
  double scale = 1.0;            // mm per input unit used
  double e_prior = 0, e_control = 0, e_smooth = 0;  // the terms (each divided by its count)
  std::array<double, 3> offset{};                   // placement offset (mm; 0 when not solved)
  int points = 0;                                   // 2D points present
  int neighbours = 0;
  std::string warning;  // why the frame is invalid (empty when valid)
  // Where the fit puts the root's projection, in input units (x right, y up): the centroid of
  // the present 2D points minus that of the pose's projected control points / scale.
  std::array<double, 2> root_image{std::numeric_limits<double>::quiet_NaN(),
                                   std::numeric_limits<double>::quiet_NaN()};
  // With a known camera (place_in_world): the root in world coordinates (mm, Z up) and the
  // animal's heading (degrees about Z, 0 = facing world +X); NaN otherwise.
  std::array<double, 3> root_world{std::numeric_limits<double>::quiet_NaN(),
                                   std::numeric_limits<double>::quiet_NaN(),
                                   std::numeric_limits<double>::quiet_NaN()};
  double heading = std::numeric_limits<double>::quiet_NaN();
};

class Reconstructor {
 public:
  // `mv` must outlive the reconstructor; `excluded` entries are never used (a query's own
  // trial, session or subject: retrieval::excluded_rows(mv.entries(), ...)).
  Reconstructor(const MultiViewIndex& mv, const ReconstructionOptions& options,
                index::RowRanges excluded = {});
  // The neighbours from `source` (e.g. the entries sharded over other processes) instead of
  // an index in this process; poses, views and entry rows from `prior`, which must describe
  // the same entries (MultiViewPrior::build with the index's arguments). Both must outlive
  // the reconstructor. With mv.prior() and IndexNeighbours(mv.index()) it is the one above.
  Reconstructor(const MultiViewPrior& prior, const NeighbourSource& source,
                const ReconstructionOptions& options, index::RowRanges excluded = {});
  // Reconstructs the next frame from its 10 input values (x, y per point; NaN = missing)
  // and, optionally, the 4 trunk values (root x, y; heading x, y; NaN = missing) in the
  // same image units.
  const FrameReconstruction& push(const float* points2d, const float* trunk2d = nullptr);
  void reset();
  const ReconstructionOptions& options() const { return options_; }

 private:
  struct State;
  // The steps of push(), in order (reconstructor.cpp).
  bool read_input(const float* points2d, const float* trunk2d, double* rms);
  double start_scale(double rms) const;
  void make_query(double scale, float* query) const;
  void find_neighbours(const float* query);
  void neighbour_poses();
  void build_prior();
  View neighbour_view();
  void refine(bool estimate_scale, View* view, double* scale);
  const FrameReconstruction& accept(View view, double scale);
  const FrameReconstruction& invalid(const std::string& why);

  const MultiViewPrior* prior_;
  const NeighbourSource* source_;
  std::shared_ptr<const NeighbourSource> own_source_;  // the in-process index's adaptor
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
  bool world = false;  // frames placed in the world by a known camera (root_world, heading)
  // Mean error (cm) against input.truth over the valid frames: {"full", "nn", "mean"} x
  // {"head+hooves", "all"}; empty when there is no truth.
  std::map<std::string, std::map<std::string, double>> errors;
  // The reconstruction as a Motion (markers in mm, Z up; the normalised frame, or the world
  // frame when `world`: each pose turned to its heading and moved to its root_world); invalid
  // frames NaN.
  Motion to_motion() const;
  // Over the valid frames: the mean view (azimuth as a circular mean; none without valid
  // frames) and the mean placement offset (mm; the reconstructor's running estimate).
  std::optional<View> mean_view() const;
  std::array<double, 3> mean_offset() const;
  // How far the views rest on agreeing evidence: over the valid frames, the angle between each
  // frame's own estimate (frame_view, from its neighbours alone) and the view used. A static
  // camera pools the estimates, so the views used agree by construction; when the frames' own
  // estimates scatter (a short input, the front/back mirror, DeepLabCut noise), the pooled view
  // rests on few of them. stable = agreeing >= 0.6 and spread_deg <= 30.
  struct ViewConfidence {
    int64_t frames = 0;         // valid frames
    double spread_deg = 0;      // RMS angle between frame_view and view
    double agreeing = 0;        // share of frames whose own estimate lies within 30 degrees of the view used
    double azimuth_sd_deg = 0;  // circular standard deviation of the frames' own azimuths
    bool stable = false;
  };
  ViewConfidence view_confidence() const;
  // The reconstruction's withers height: the median over the valid frames of the pose origin's
  // (the root's) height above the pose's lowest marker (a stance hoof), mm; NaN without valid
  // frames.
  double withers_height() const;
  // Whether the mean view puts the camera below the ground (check_camera_above_ground, views.hpp),
  // with the withers height above and, for pinhole input in normalised units (`depth_known`), the
  // median scale as the depth. `quadmotion reconstruct` and `recognize --input2d` refuse such an
  // input.
  GroundCheck ground_check(bool depth_known) const;
  // CSV: frame, time (s), <marker>_x, _y, _z ..., azimuth, elevation, scale, e_prior, e_control,
  // e_smooth, points, neighbours, offset_x, _y, _z (keys documented in docs/reconstruction.md).
  // .c3d and .trc: markers only.
  void write(const std::filesystem::path& path) const;
  std::string summary_json() const;
};

// Places the valid frames of a reconstruction of pinhole input in the world of `camera`: the
// root's camera-frame position is depth x (x, -y, 1) for its image position root_image, with
// the depth the frame's scale (mm per normalised unit: weak perspective, the reconstructed
// body size against its image size) after a centred running median over `smooth_seconds`
// (the per-frame scale varies by a few % where the animal's depth does not), then R^T (Xc - t);
// the heading is the world azimuth of the direction to the camera minus the view azimuth.
// Sets result.world. smooth_seconds 0 = no smoothing.
// With `withers_height_mm` (> 0; NaN = unknown) every pose and the depth are first scaled by
// withers_height_mm / the reconstruction's withers height (the median over the valid frames
// of the root's height above the lowest hoof): the animal's size fixes the depth.
void place_in_world(ReconstructionResult& result, const camera::PinholeCamera& camera,
                    double smooth_seconds = 1.0,
                    double withers_height_mm = std::numeric_limits<double>::quiet_NaN());

// Every frame of `input` through one Reconstructor; errors filled when input has truth.
// With options.camera the frames are placed in the world (place_in_world).
ReconstructionResult reconstruct(const MultiViewIndex& mv, const Input2D& input,
                                 const ReconstructionOptions& options, const index::RowRanges& excluded = {});
// The same with the neighbours from `source` and the poses from `prior` (as the
// Reconstructor's second constructor); the scale estimate's searches go to `source` too.
ReconstructionResult reconstruct(const MultiViewPrior& prior, const NeighbourSource& source,
                                 const Input2D& input, const ReconstructionOptions& options,
                                 const index::RowRanges& excluded = {});

}  // namespace quadmotion::reconstruction
