// The online reconstructor (DESIGN.md "Reconstruction from 2D"; the paper's section 6).
//
// Per frame: kNN of the centred F_2D10 in the multi-view index -> the neighbours' full 3D
// poses -> a local PCA prior (mean M, orthonormal basis U, variances s2) -> the PCA
// coefficients c of the pose P = M + U c minimising
//   alpha E_p + beta E_c + gamma E_s,
//   E_p = sum_i c_i^2 / s2_i / n_c,
//   E_c = || centre(project(P)) - scale * centre(p) ||^2 / (2 n_p)   (n_p points present:
//         the five F_2D10 points and, when the input has them, the root and heading points),
//   E_s = || P - 2 P_{t-1} + P_{t-2} ||^2 / D                          (D = markers * 3).
// For a fixed view and scale every term is quadratic in c, so c comes from the n_c x n_c
// normal equations (closed form). The view starts at the weighted circular mean of the
// neighbours' views (those near the nearest neighbour's view: front/back and left/right
// mirror views are not averaged together) and is refined with Ceres over (azimuth,
// elevation[, scale]) with c eliminated (variable projection: every residual evaluation
// solves the linear problem), so the refinement moves only 2-3 parameters.
#include "quadmotion/reconstruction/reconstructor.hpp"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "quadmotion/error.hpp"
#include "quadmotion/reconstruction/input2d.hpp"
#include "quadmotion/reconstruction/multiview_index.hpp"

namespace quadmotion::reconstruction {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int kMinPoints = 3;            // fewer 2D points: the frame is not reconstructed
constexpr double kViewCluster = 45.0;    // degrees: neighbours' views averaged around the nearest's
constexpr double kVarianceFloor = 1e-9;  // mm^2, absolute floor under the PCA variances
constexpr double kStaticCluster = 30.0;  // degrees: per-frame view estimates pooled for a static camera
constexpr size_t kMaxClusters = 16;

// The view whose direction toward the camera is d (any length; zero: azimuth 0, elevation 0).
View direction_view(const std::array<double, 3>& d) {
  const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  View v;
  v.azimuth = std::atan2(d[1], d[0]) / kDeg;
  if (v.azimuth < 0) v.azimuth += 360.0;
  v.elevation = n > 0 ? std::asin(std::clamp(d[2] / n, -1.0, 1.0)) / kDeg : 0.0;
  return v;
}
}  // namespace

bool ReconstructionOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (k < 1) return fail("k must be at least 1, found " + std::to_string(k));
  if (!std::isfinite(alpha) || !std::isfinite(beta) || !std::isfinite(gamma) || alpha < 0 || beta < 0 ||
      gamma < 0)
    return fail("alpha, beta and gamma must be finite and >= 0");
  if (alpha <= 0) return fail("alpha must be > 0 (the prior keeps the solve well posed)");
  if (components < 0) return fail("components must be >= 0, found " + std::to_string(components));
  if (!(variance > 0 && variance <= 1)) return fail("variance must be in (0, 1]");
  if (!(regularisation >= 0) || !std::isfinite(regularisation)) return fail("regularisation must be >= 0");
  if (!(scale >= 0) || !std::isfinite(scale)) return fail("scale must be >= 0 (0 = estimate)");
  if (!(scale_start >= 0) || !std::isfinite(scale_start))
    return fail("the start scale must be >= 0 (0 = estimate)");
  if (!(refine_range > 0) || !std::isfinite(refine_range) || refine_range > 180)
    return fail("the refinement range must lie in (0, 180] degrees");
  if (!(view_gate >= 0) || !std::isfinite(view_gate)) return fail("the view gate must be >= 0 degrees");
  if (!(placement_sigma >= 0) || !std::isfinite(placement_sigma))
    return fail("the placement sigma must be >= 0 mm (0 = off)");
  if (candidates < 1) return fail("candidates must be at least 1, found " + std::to_string(candidates));
  if (known_view && (!std::isfinite(known_view->azimuth) || !std::isfinite(known_view->elevation) ||
                     known_view->elevation < -90 || known_view->elevation > 90))
    return fail("the known view needs a finite azimuth and an elevation within [-90, 90]");
  if (camera) {
    std::string why;
    if (!camera->intrinsics.IsValid(&why)) return fail("the camera: " + why);
  }
  if (!std::isnan(withers_height_mm)) {
    if (!(withers_height_mm > 0 && std::isfinite(withers_height_mm)))
      return fail("the withers height must be > 0 mm (or not given)");
    if (!camera)
      return fail("a withers height needs a camera (--camera-file): it sets the depth of the world path");
  }
  return true;
}

struct Reconstructor::State {
  int D = 0;  // pose dimension
  std::vector<int> head;
  std::array<int, 4> hooves{};
  int root = -1, heading = -1;  // marker indices (trunk control points)
  Eigen::VectorXd global_mean;  // fills markers no neighbour has
  double db_rms = 0;            // RMS radius of the index's F_2D10 (mm), for the scale estimate

  // per frame
  std::vector<index::Neighbour> knn, candidates;
  std::vector<uint32_t> seen;  // per pose row: the stamp of the last frame that took it
  uint32_t stamp = 0;
  Eigen::MatrixXd X;  // k x D, centred neighbour poses
  Eigen::VectorXd M;  // D
  Eigen::MatrixXd C;  // D x D covariance
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig;
  Eigen::MatrixXd U;    // D x nc
  Eigen::VectorXd s2;   // nc
  Eigen::MatrixXd UtU;  // nc x nc
  // Control points: the five F_2D10 points, then root and heading (kControl in all).
  static constexpr int kControl = 7;
  Eigen::MatrixXd FU;  // 21 x nc: the control points of U's columns
  Eigen::Matrix<double, 3 * kControl, 1> FM;
  int nc = 0;
  double p5[10];  // the five points centred over the present ones (input units): query, scale
  bool present5[5];
  int np5 = 0;
  double p[2 * kControl];       // control points centred over all present ones (input units)
  double centroid[2] = {0, 0};  // their centroid (input units)
  // Known camera: world azimuth and elevation of the direction from the root to the camera.
  double cam_az = 0, cam_el = 0;
  bool present[kControl];
  int np = 0;
  Eigen::VectorXd rs;  // 2 P_{t-1} - P_{t-2} - M
  bool smooth = false;
  // the linear solve's buffers
  Eigen::MatrixXd A, H;
  Eigen::VectorXd b, g, c;
  Eigen::LLT<Eigen::MatrixXd> llt;

  // history
  Eigen::VectorXd prev1, prev2;
  int history = 0;  // valid consecutive reconstructed frames
  int64_t next_frame = 0;
  View prev_view;
  // Static camera: clusters of the per-frame view estimates (sum of unit directions, count).
  struct ViewCluster {
    std::array<double, 3> sum{};
    double count = 0;
  };
  std::vector<ViewCluster> clusters;
  std::vector<std::array<double, 3>> grid_dirs;  // per index view: unit direction
  std::vector<uint8_t> view_ok;                  // per index view: within the gate this frame
  // The mean view of the largest cluster and its count (0 = none yet).
  View top_view(double* count) const {
    if (clusters.empty()) {
      *count = 0;
      return View{};
    }
    const ViewCluster& top =
        *std::max_element(clusters.begin(), clusters.end(),
                          [](const ViewCluster& l, const ViewCluster& r) { return l.count < r.count; });
    *count = top.count;
    return direction_view(top.sum);
  }
  // Adds a per-frame estimate and returns the mean view of the largest cluster.
  View pool_view(const View& v) {
    const std::array<double, 3> d = view_basis(v).toward_camera;
    const double cos_limit = std::cos(kStaticCluster * kDeg);
    int best = -1;
    double best_cos = -2;
    for (size_t i = 0; i < clusters.size(); ++i) {
      const auto& sum = clusters[i].sum;
      const double n = std::sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]);
      const double cs = n > 0 ? (sum[0] * d[0] + sum[1] * d[1] + sum[2] * d[2]) / n : -2;
      if (cs > best_cos) {
        best_cos = cs;
        best = static_cast<int>(i);
      }
    }
    if (best < 0 || best_cos < cos_limit) {
      if (clusters.size() >= kMaxClusters) {  // replace the smallest cluster
        best = static_cast<int>(
            std::min_element(clusters.begin(), clusters.end(),
                             [](const ViewCluster& l, const ViewCluster& r) { return l.count < r.count; }) -
            clusters.begin());
        clusters[static_cast<size_t>(best)] = ViewCluster{};
      } else {
        clusters.emplace_back();
        best = static_cast<int>(clusters.size()) - 1;
      }
    }
    ViewCluster& cluster = clusters[static_cast<size_t>(best)];
    for (int j = 0; j < 3; ++j) cluster.sum[static_cast<size_t>(j)] += d[static_cast<size_t>(j)];
    cluster.count += 1;
    double count = 0;
    return top_view(&count);
  }
  // A new stamp for `seen` (a frame's distinct database frames); on wrap-around every stamp
  // is cleared.
  void next_stamp() {
    if (++stamp == 0) {
      std::fill(seen.begin(), seen.end(), 0);
      stamp = 1;
    }
  }
  double scale_sum = 0;
  int scale_count = 0;
  // Marker placement offset (mm, normalised frame): the translation of every marker but the
  // root against the database's placement, estimated online as the running mean of the
  // per-frame estimates (placement_sigma > 0 and trunk points present).
  std::array<double, 3> offset_sum{};
  int offset_count = 0;
  int n_offset = 0;  // 3 when the offset is solved for this frame, else 0

  FrameReconstruction out;

  // Feature points (15) of a pose vector.
  template <class Vec>
  void feature_points(const Vec& P, double* f15) const {
    for (int d = 0; d < 3; ++d) {
      double h = 0;
      for (int m : head) h += P(m * 3 + d);
      f15[d] = head.empty() ? 0.0 : h / static_cast<double>(head.size());
      for (int j = 0; j < 4; ++j) f15[(j + 1) * 3 + d] = P(hooves[static_cast<size_t>(j)] * 3 + d);
    }
  }
  // Control points (21): the feature points, then root and heading.
  template <class Vec>
  void control_points(const Vec& P, double* f21) const {
    feature_points(P, f21);
    for (int d = 0; d < 3; ++d) {
      f21[15 + d] = P(root * 3 + d);
      f21[18 + d] = P(heading * 3 + d);
    }
  }

  // Builds A (2 np x nc) and b for the view and scale; returns nothing.
  void build_control(const View& v, double scale) {
    const double a = v.azimuth * kDeg, e = v.elevation * kDeg;
    const double ca = std::cos(a), sa = std::sin(a), ce = std::cos(e), se = std::sin(e);
    const double r[3] = {-sa, ca, 0.0}, u[3] = {-se * ca, -se * sa, ce};
    assert(np >= 1 && np <= kControl && nc >= 1);
    A.resize(2 * np, nc);
    b.resize(2 * np);
    // Projections of the mean and basis feature points, then centred over the present points.
    double mx = 0, my = 0;
    Eigen::RowVectorXd ax = Eigen::RowVectorXd::Zero(nc), ay = Eigen::RowVectorXd::Zero(nc);
    int row = 0;
    for (int j = 0; j < kControl; ++j) {
      if (!present[j]) continue;
      const double x = r[0] * FM(j * 3) + r[1] * FM(j * 3 + 1) + r[2] * FM(j * 3 + 2);
      const double y = u[0] * FM(j * 3) + u[1] * FM(j * 3 + 1) + u[2] * FM(j * 3 + 2);
      A.row(row) = r[0] * FU.row(j * 3) + r[1] * FU.row(j * 3 + 1) + r[2] * FU.row(j * 3 + 2);
      A.row(row + 1) = u[0] * FU.row(j * 3) + u[1] * FU.row(j * 3 + 1) + u[2] * FU.row(j * 3 + 2);
      b(row) = scale * p[j * 2] - x;
      b(row + 1) = scale * p[j * 2 + 1] - y;
      mx += x;
      my += y;
      ax += A.row(row);
      ay += A.row(row + 1);
      row += 2;
    }
    assert(row == 2 * np);  // np counts the present control points
    mx /= np;
    my /= np;
    ax /= np;
    ay /= np;
    for (int i = 0; i < np; ++i) {
      A.row(2 * i) -= ax;
      A.row(2 * i + 1) -= ay;
      b(2 * i) += mx;
      b(2 * i + 1) += my;
    }
  }

  // The closed-form coefficients for the view and scale; returns the total energy and
  // stores the terms.
  double solve(const View& v, double scale, const ReconstructionOptions& o, double* ep, double* ec,
               double* es) {
    build_control(v, scale);
    const double wp = o.alpha / nc, wc = o.beta / (2.0 * np), ws = smooth ? o.gamma / D : 0.0;
    H.noalias() = wc * A.transpose() * A;
    if (ws > 0) H.noalias() += ws * UtU;  // U^T U: the identity unless offset columns were added
    for (int i = 0; i < nc; ++i) H(i, i) += wp / s2(i);
    g.noalias() = wc * A.transpose() * b;
    if (ws > 0) g.noalias() += ws * U.transpose() * rs;
    llt.compute(H);
    c = llt.solve(g);
    const double e_p = (c.array().square() / s2.array()).sum() / nc;
    const double e_c = (A * c - b).squaredNorm() / (2.0 * np);
    double e_s = 0;
    if (smooth) e_s = (U * c - rs).squaredNorm() / D;
    if (ep) *ep = e_p;
    if (ec) *ec = e_c;
    if (es) *es = e_s;
    return o.alpha * e_p + o.beta * e_c + (smooth ? o.gamma * e_s : 0.0);
  }

  // The weighted residual vector of the variable-projection problem.
  int num_residuals() const { return nc + 2 * np + (smooth ? D : 0); }
  void residuals(const View& v, double scale, const ReconstructionOptions& o, double* res) {
    solve(v, scale, o, nullptr, nullptr, nullptr);
    const double wp = std::sqrt(o.alpha / nc), wc = std::sqrt(o.beta / (2.0 * np));
    int i = 0;
    for (int j = 0; j < nc; ++j) res[i++] = wp * c(j) / std::sqrt(s2(j));
    const Eigen::VectorXd rc = A * c - b;
    for (int j = 0; j < 2 * np; ++j) res[i++] = wc * rc(j);
    if (smooth) {
      const double ws = std::sqrt(o.gamma / D);
      const Eigen::VectorXd r = U * c - rs;
      for (int j = 0; j < D; ++j) res[i++] = ws * r(j);
    }
  }

  // Ceres functor over (azimuth, elevation) and the scale.
  struct ViewCost {
    State* s;
    const ReconstructionOptions* o;
    bool operator()(const double* view, const double* scale, double* residuals) const {
      s->residuals(View{view[0], view[1]}, scale[0], *o, residuals);
      return true;
    }
  };
  // The same with the elevation held (a known camera).
  struct AzimuthCost {
    ViewCost view;
    double elevation;
    bool operator()(const double* azimuth, const double* scale, double* residuals) const {
      const double v[2] = {azimuth[0], elevation};
      return view(v, scale, residuals);
    }
  };
};

Reconstructor::Reconstructor(const MultiViewIndex& mv, const ReconstructionOptions& options,
                             index::RowRanges excluded)
    : Reconstructor(mv.prior(), IndexNeighbours(mv.index()), options, std::move(excluded)) {}

// The temporary IndexNeighbours of the delegating constructor is copied into own_source_
// there; a caller's source is kept by pointer.
Reconstructor::Reconstructor(const MultiViewPrior& mv, const NeighbourSource& source,
                             const ReconstructionOptions& options, index::RowRanges excluded)
    : prior_(&mv),
      source_(&source),
      options_(options),
      excluded_(std::move(excluded)),
      state_(std::make_shared<State>()) {
  if (const auto* local = dynamic_cast<const IndexNeighbours*>(&source)) {
    own_source_ = std::make_shared<IndexNeighbours>(*local);
    source_ = own_source_.get();
  }
  std::string error;
  if (!options_.IsValid(&error)) throw InvalidArgument("quadmotion: reconstruction: " + error);
  const PoseDatabase& pdb = mv.poses();
  State& s = *state_;
  s.D = pdb.pose_dim();
  if (s.D == 0 || mv.size() == 0)
    throw InvalidArgument("quadmotion: reconstruction: the multi-view index is empty");
  bool hoof_found[4] = {false, false, false, false};
  for (int m = 0; m < pdb.num_markers(); ++m) {
    Role r = Role::kOther;
    for (const auto& [name, role] : pdb.markerset.markers)
      if (name == pdb.markers[static_cast<size_t>(m)]) r = role;
    if (r == Role::kHead) s.head.push_back(m);
    if (r == Role::kRoot) s.root = m;
    if (r == Role::kHeading) s.heading = m;
    for (int j = 0; j < 4; ++j)
      if (r == kHoofRoles[static_cast<size_t>(j)]) {
        s.hooves[static_cast<size_t>(j)] = m;
        hoof_found[j] = true;
      }
  }
  if (s.head.empty() || !hoof_found[0] || !hoof_found[1] || !hoof_found[2] || !hoof_found[3] || s.root < 0 ||
      s.heading < 0)
    throw InvalidArgument("quadmotion: reconstruction: marker set " + pdb.markerset.name +
                          " lacks the head, root, heading or a hoof role");
  // Global per-coordinate mean (over present values) fills markers none of the k neighbours has.
  s.global_mean = Eigen::VectorXd::Zero(s.D);
  Eigen::VectorXd count = Eigen::VectorXd::Zero(s.D);
  const int64_t rows = pdb.points.rows();
  for (int64_t r = 0; r < rows; ++r) {
    const float* q = pdb.pose(r);
    for (int d = 0; d < s.D; ++d)
      if (std::isfinite(q[d])) {
        s.global_mean(d) += q[d];
        count(d) += 1;
      }
  }
  for (int d = 0; d < s.D; ++d) s.global_mean(d) = count(d) > 0 ? s.global_mean(d) / count(d) : 0.0;
  // RMS radius of the entries (a sample), for the weak-perspective scale's first guess.
  const int64_t step = std::max<int64_t>(1, mv.size() / 4096);
  double sum = 0;
  int64_t n = 0;
  for (int64_t r = 0; r < mv.size(); r += step) {
    const std::array<float, kDim2D> entry = mv.entry(r);
    const float* q = entry.data();
    double ss = 0;
    for (int d = 0; d < kDim2D; ++d) ss += static_cast<double>(q[d]) * q[d];
    sum += std::sqrt(ss / 5.0);
    ++n;
  }
  s.db_rms = n > 0 ? sum / static_cast<double>(n) : 1.0;
  s.knn.reserve(static_cast<size_t>(options_.k));
  s.clusters.reserve(kMaxClusters);
  for (int v = 0; v < mv.grid().size(); ++v)
    s.grid_dirs.push_back(view_basis(mv.grid().view(v)).toward_camera);
  s.view_ok.assign(s.grid_dirs.size(), 1);
  if (options_.distinct_frames) s.seen.assign(static_cast<size_t>(rows), 0);
  s.X.resize(options_.k, s.D);
  s.M.resize(s.D);
  s.C.resize(s.D, s.D);
  s.rs = Eigen::VectorXd::Zero(s.D);
  s.prev1 = s.prev2 = Eigen::VectorXd::Zero(s.D);
  s.out.pose.assign(static_cast<size_t>(s.D), 0.0f);
  s.out.nn_pose.assign(static_cast<size_t>(s.D), 0.0f);
  s.out.mean_pose.assign(static_cast<size_t>(s.D), 0.0f);
}

void Reconstructor::reset() {
  State& s = *state_;
  s.history = 0;
  s.next_frame = 0;
  s.scale_sum = 0;
  s.scale_count = 0;
  s.offset_sum = {};
  s.offset_count = 0;
  s.clusters.clear();
}

const FrameReconstruction& Reconstructor::invalid(const std::string& why) {
  State& s = *state_;
  FrameReconstruction& out = s.out;
  out.valid = false;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::fill(out.pose.begin(), out.pose.end(), nan);
  std::fill(out.nn_pose.begin(), out.nn_pose.end(), nan);
  std::fill(out.mean_pose.begin(), out.mean_pose.end(), nan);
  out.e_prior = out.e_control = out.e_smooth = std::numeric_limits<double>::quiet_NaN();
  out.offset = {0, 0, 0};
  out.root_image = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  out.warning = "frame " + std::to_string(out.frame) + ": " + why;
  s.history = 0;  // the smoothness term needs two consecutive reconstructed frames
  return out;
}

bool Reconstructor::read_input(const float* points2d, const float* trunk2d, double* rms) {
  State& s = *state_;
  const ReconstructionOptions& o = options_;
  FrameReconstruction& out = s.out;
  s.np5 = 0;
  double cx = 0, cy = 0;
  for (int j = 0; j < 5; ++j) {
    s.present5[j] = std::isfinite(points2d[j * 2]) && std::isfinite(points2d[j * 2 + 1]);
    if (s.present5[j]) {
      cx += points2d[j * 2];
      cy += points2d[j * 2 + 1];
      ++s.np5;
    }
  }
  out.points = s.np5;
  out.neighbours = 0;
  if (s.np5 < kMinPoints) return false;
  double ss = 0;
  {
    const double mx = cx / s.np5, my = cy / s.np5;
    for (int j = 0; j < 5; ++j) {
      s.p5[j * 2] = s.present5[j] ? points2d[j * 2] - mx : 0.0;
      s.p5[j * 2 + 1] = s.present5[j] ? points2d[j * 2 + 1] - my : 0.0;
      ss += s.p5[j * 2] * s.p5[j * 2] + s.p5[j * 2 + 1] * s.p5[j * 2 + 1];
    }
  }
  s.np = s.np5;
  double raw[2 * State::kControl];
  for (int j = 0; j < 5; ++j) {
    s.present[j] = s.present5[j];
    raw[j * 2] = points2d[j * 2];
    raw[j * 2 + 1] = points2d[j * 2 + 1];
  }
  for (int j = 0; j < 2; ++j) {
    const bool ok =
        o.trunk_points && trunk2d && std::isfinite(trunk2d[j * 2]) && std::isfinite(trunk2d[j * 2 + 1]);
    s.present[5 + j] = ok;
    raw[10 + j * 2] = ok ? trunk2d[j * 2] : 0.0;
    raw[11 + j * 2] = ok ? trunk2d[j * 2 + 1] : 0.0;
    if (ok) {
      cx += trunk2d[j * 2];
      cy += trunk2d[j * 2 + 1];
      ++s.np;
    }
  }
  assert(s.np >= s.np5 && s.np <= State::kControl);
  cx /= s.np;
  cy /= s.np;
  s.centroid[0] = cx;
  s.centroid[1] = cy;
  if (o.camera) {
    // The camera's ray through the root's image (the trunk root point, else the centroid):
    // normalised (x, y up) -> camera frame (x, -y, 1) -> world R^T; toward the camera = -ray.
    const double ix = s.present[5] ? raw[10] : cx, iy = s.present[5] ? raw[11] : cy;
    const double rc[3] = {ix, -iy, 1.0};
    const auto& R = o.camera->R;
    double w[3];
    for (int a = 0; a < 3; ++a)
      w[a] = -(R[static_cast<size_t>(a)] * rc[0] + R[static_cast<size_t>(3 + a)] * rc[1] +
               R[static_cast<size_t>(6 + a)] * rc[2]);
    s.cam_az = std::atan2(w[1], w[0]) / kDeg;
    s.cam_el = std::atan2(w[2], std::hypot(w[0], w[1])) / kDeg;
  }
  for (int j = 0; j < State::kControl; ++j) {
    s.p[j * 2] = s.present[j] ? raw[j * 2] - cx : 0.0;
    s.p[j * 2 + 1] = s.present[j] ? raw[j * 2 + 1] - cy : 0.0;
  }
  *rms = std::sqrt(ss / s.np5);
  return true;
}

double Reconstructor::start_scale(double rms) const {
  const State& s = *state_;
  const ReconstructionOptions& o = options_;
  if (o.scale > 0) return o.scale;
  if (s.scale_count > 0) return s.scale_sum / s.scale_count;
  if (o.scale_start > 0) return o.scale_start;
  return rms > 0 ? s.db_rms / rms : 1.0;
}

void Reconstructor::make_query(double scale, float* query) const {
  const State& s = *state_;
  double q[10];
  for (int j = 0; j < 10; ++j) q[j] = s.p5[j] * scale;
  if (s.np5 < 5) {
    if (s.history > 0) {
      double f15[15];
      s.feature_points(s.prev1, f15);
      double xy[10], ox = 0, oy = 0;
      const ViewBasis vb = view_basis(s.prev_view);
      for (int j = 0; j < 5; ++j) {
        xy[j * 2] = vb.right[0] * f15[j * 3] + vb.right[1] * f15[j * 3 + 1] + vb.right[2] * f15[j * 3 + 2];
        xy[j * 2 + 1] = vb.up[0] * f15[j * 3] + vb.up[1] * f15[j * 3 + 1] + vb.up[2] * f15[j * 3 + 2];
        if (s.present5[j]) {
          ox += xy[j * 2];
          oy += xy[j * 2 + 1];
        }
      }
      ox /= s.np5;
      oy /= s.np5;
      for (int j = 0; j < 5; ++j)
        if (!s.present5[j]) {
          q[j * 2] = xy[j * 2] - ox;
          q[j * 2 + 1] = xy[j * 2 + 1] - oy;
        }
    }
    double mx = 0, my = 0;
    for (int j = 0; j < 5; ++j) {
      mx += q[j * 2];
      my += q[j * 2 + 1];
    }
    for (int j = 0; j < 5; ++j) {
      q[j * 2] -= mx / 5;
      q[j * 2 + 1] -= my / 5;
    }
  }
  for (int j = 0; j < 10; ++j) query[j] = static_cast<float>(q[j]);
}

void Reconstructor::find_neighbours(const float* query) {
  State& s = *state_;
  const ReconstructionOptions& o = options_;
  const MultiViewPrior& mv = *prior_;
  const index::RowRanges* excluded = excluded_.empty() ? nullptr : &excluded_;
  if (!o.distinct_frames) {
    s.knn = std::move(source_->knn_batch(query, 1, o.k, excluded).at(0));
    return;
  }
  const int64_t want = std::min<int64_t>(mv.size(), static_cast<int64_t>(o.k) * o.candidates);
  s.candidates = std::move(source_->knn_batch(query, 1, static_cast<int>(want), excluded).at(0));
  s.next_stamp();
  s.knn.clear();
  // The view gate: entries seen from a view far from the static camera's are not used.
  double pooled = 0;
  View cam = s.top_view(&pooled);
  if (o.camera) cam = View{cam.azimuth + s.cam_az, s.cam_el};  // pooled as heading (neighbour_view)
  const bool gate = o.static_camera && o.view_gate > 0 && !o.known_view && pooled >= 5;
  if (gate || o.known_view) {
    const std::array<double, 3> d = view_basis(o.known_view ? *o.known_view : cam).toward_camera;
    const double lim = std::cos((o.view_gate > 0 ? o.view_gate : 180.0) * kDeg) - 1e-12;
    for (size_t v = 0; v < s.grid_dirs.size(); ++v) {
      const auto& g = s.grid_dirs[v];
      s.view_ok[v] = g[0] * d[0] + g[1] * d[1] + g[2] * d[2] >= lim ? 1 : 0;
    }
  }
  const bool gated = (gate || (o.known_view && o.view_gate > 0));
  auto take = [&](bool use_gate) {
    for (const index::Neighbour& n : s.candidates) {
      if (use_gate && !s.view_ok[static_cast<size_t>(mv.view_of(n.row))]) continue;
      uint32_t& seen = s.seen[static_cast<size_t>(mv.pose_row(n.row))];
      if (seen == s.stamp) continue;
      seen = s.stamp;
      s.knn.push_back(n);
      if (static_cast<int>(s.knn.size()) == o.k) break;
    }
  };
  take(gated);
  if (gated && s.knn.empty()) {  // nothing within the gate among the candidates: ungated
    s.next_stamp();
    take(false);
  }
}

void Reconstructor::neighbour_poses() {
  State& s = *state_;
  const MultiViewPrior& mv = *prior_;
  FrameReconstruction& out = s.out;
  const int k = static_cast<int>(s.knn.size());
  assert(k >= 1 && k <= s.X.rows());  // X holds options.k rows
  const PoseDatabase& pdb = mv.poses();
  const int D = s.D;
  s.M.setZero();
  Eigen::VectorXd& cnt = s.b;  // reuse as a counter
  cnt = Eigen::VectorXd::Zero(D);
  for (int i = 0; i < k; ++i) {
    const float* q = pdb.pose(mv.pose_row(s.knn[static_cast<size_t>(i)].row));
    for (int d = 0; d < D; ++d)
      if (std::isfinite(q[d])) {
        s.M(d) += q[d];
        cnt(d) += 1;
      }
  }
  for (int d = 0; d < D; ++d) s.M(d) = cnt(d) > 0 ? s.M(d) / cnt(d) : s.global_mean(d);
  for (int i = 0; i < k; ++i) {
    const float* q = pdb.pose(mv.pose_row(s.knn[static_cast<size_t>(i)].row));
    for (int d = 0; d < D; ++d) s.X(i, d) = std::isfinite(q[d]) ? q[d] - s.M(d) : 0.0;
  }
  const float* q = pdb.pose(mv.pose_row(s.knn[0].row));
  for (int d = 0; d < D; ++d) {
    out.nn_pose[static_cast<size_t>(d)] = std::isfinite(q[d]) ? q[d] : static_cast<float>(s.M(d));
    out.mean_pose[static_cast<size_t>(d)] = static_cast<float>(s.M(d));
  }
}

void Reconstructor::build_prior() {
  State& s = *state_;
  const ReconstructionOptions& o = options_;
  const int k = static_cast<int>(s.knn.size());
  const int D = s.D;
  s.C.noalias() = s.X.topRows(k).transpose() * s.X.topRows(k);
  s.C /= std::max(1, k - 1);
  s.eig.compute(s.C);  // ascending eigenvalues
  const Eigen::VectorXd& ev = s.eig.eigenvalues();
  double total = 0;
  for (int d = 0; d < D; ++d) total += std::max(0.0, ev(d));
  int nc = o.components > 0 ? std::min(o.components, D) : 0;
  if (nc == 0) {
    double acc = 0;
    for (int i = D - 1; i >= 0; --i) {
      acc += std::max(0.0, ev(i));
      ++nc;
      if (acc >= o.variance * total) break;
    }
  }
  nc = std::max(1, std::min(nc, D));
  // The placement offset needs the trunk points: the five centred points alone do not see a
  // translation of all of them against the root.
  s.n_offset = (o.placement_sigma > 0 && (s.present[5] || s.present[6])) ? 3 : 0;
  const int ncp = nc + s.n_offset;
  s.U.resize(D, ncp);
  s.U.leftCols(nc) = s.eig.eigenvectors().rightCols(nc);
  s.s2.resize(ncp);
  const double floor = o.regularisation * (total / D) + kVarianceFloor;
  for (int i = 0; i < nc; ++i) s.s2(i) = std::max(0.0, ev(D - nc + i)) + floor;
  if (s.n_offset > 0) {
    // Columns translating every marker but the root by one mm along X, Y, Z; the mean moves
    // by the offset estimated so far and the frame solves for its deviation from it.
    s.U.rightCols(3).setZero();
    for (int m = 0; m < D / 3; ++m) {
      if (m == s.root) continue;
      for (int a = 0; a < 3; ++a) s.U(m * 3 + a, nc + a) = 1.0;
    }
    for (int a = 0; a < 3; ++a) s.s2(nc + a) = o.placement_sigma * o.placement_sigma;
    if (s.offset_count > 0)
      for (int m = 0; m < D / 3; ++m) {
        if (m == s.root) continue;
        for (int a = 0; a < 3; ++a) s.M(m * 3 + a) += s.offset_sum[static_cast<size_t>(a)] / s.offset_count;
      }
  }
  nc = ncp;
  s.nc = nc;
  s.UtU.noalias() = s.U.transpose() * s.U;
  s.FU.resize(3 * State::kControl, nc);
  double f21[3 * State::kControl];
  s.control_points(s.M, f21);
  for (int j = 0; j < 3 * State::kControl; ++j) s.FM(j) = f21[j];
  for (int i = 0; i < nc; ++i) {
    s.control_points(s.U.col(i), f21);
    for (int j = 0; j < 3 * State::kControl; ++j) s.FU(j, i) = f21[j];
  }
  s.smooth = o.gamma > 0 && s.history >= 2;
  if (s.smooth) s.rs = 2.0 * s.prev1 - s.prev2 - s.M;
}

View Reconstructor::neighbour_view() {
  State& s = *state_;
  const ReconstructionOptions& o = options_;
  const MultiViewPrior& mv = *prior_;
  const int k = static_cast<int>(s.knn.size());
  View view = mv.grid().view(mv.view_of(s.knn[0].row));
  if (o.known_view) {
    s.out.frame_view = *o.known_view;
    return *o.known_view;
  }
  const View ref = view;
  double sx = 0, sy = 0, se = 0, sw = 0;
  for (int i = 0; i < k; ++i) {
    const View v = mv.grid().view(mv.view_of(s.knn[static_cast<size_t>(i)].row));
    if (view_angle_deg(v, ref) > kViewCluster) continue;
    const double w = 1.0 / (s.knn[static_cast<size_t>(i)].distance + 1.0);
    sx += w * std::cos(v.azimuth * kDeg);
    sy += w * std::sin(v.azimuth * kDeg);
    se += w * v.elevation;
    sw += w;
  }
  if (sw > 0) {
    view.azimuth = std::atan2(sy, sx) / kDeg;
    if (view.azimuth < 0) view.azimuth += 360.0;
    view.elevation = se / sw;
  }
  s.out.frame_view = view;
  if (o.camera) {
    // The camera fixes the view up to the heading: pool the view azimuth relative to the
    // ray's world azimuth (a constant heading for a straight path), take the ray's elevation.
    View rel{view.azimuth - s.cam_az, s.cam_el};
    if (o.static_camera) rel = s.pool_view(rel);
    return View{rel.azimuth + s.cam_az, s.cam_el};
  }
  if (o.static_camera) view = s.pool_view(view);
  return view;
}

void Reconstructor::refine(bool estimate_scale, View* view, double* scale) {
  State& s = *state_;
  const ReconstructionOptions& o = options_;
  double vp[2] = {view->azimuth, view->elevation};
  double sp[1] = {*scale};
  ceres::Problem::Options po;
  ceres::Problem problem(po);
  if (o.camera) {
    // The view is the camera's ray and the pooled heading: refine the scale only (a per-frame
    // azimuth refinement pulls the view back to the frame's own estimate, which follows only
    // part of the sweep of a walk past the camera).
    auto* cost = new ceres::NumericDiffCostFunction<State::AzimuthCost, ceres::CENTRAL, ceres::DYNAMIC, 1, 1>(
        new State::AzimuthCost{{&s, &o}, view->elevation}, ceres::TAKE_OWNERSHIP, s.num_residuals());
    problem.AddResidualBlock(cost, nullptr, vp, sp);
    problem.SetParameterBlockConstant(vp);
  } else {
    auto* cost = new ceres::NumericDiffCostFunction<State::ViewCost, ceres::CENTRAL, ceres::DYNAMIC, 2, 1>(
        new State::ViewCost{&s, &o}, ceres::TAKE_OWNERSHIP, s.num_residuals());
    problem.AddResidualBlock(cost, nullptr, vp, sp);
    problem.SetParameterLowerBound(vp, 1, std::max(-90.0, view->elevation - o.refine_range));
    problem.SetParameterUpperBound(vp, 1, std::min(90.0, view->elevation + o.refine_range));
  }
  if (!o.camera) {
    problem.SetParameterLowerBound(vp, 0, view->azimuth - o.refine_range);
    problem.SetParameterUpperBound(vp, 0, view->azimuth + o.refine_range);
  }
  if (estimate_scale) {
    problem.SetParameterLowerBound(sp, 0, *scale * 0.5);
    problem.SetParameterUpperBound(sp, 0, *scale * 2.0);
  } else {
    problem.SetParameterBlockConstant(sp);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 10;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (std::isfinite(vp[0]) && std::isfinite(vp[1]) && std::isfinite(sp[0])) {
    *view = View{vp[0], vp[1]};
    *scale = sp[0];
  }
}

const FrameReconstruction& Reconstructor::accept(View view, double scale) {
  State& s = *state_;
  const ReconstructionOptions& o = options_;
  FrameReconstruction& out = s.out;
  const int D = s.D;
  double ep = 0, ec = 0, es = 0;
  s.solve(view, scale, o, &ep, &ec, &es);
  Eigen::VectorXd P = s.M + s.U * s.c;
  if (!P.allFinite()) return invalid("the solve gave a non-finite pose (singular prior)");
  if (s.n_offset > 0) {
    for (int a = 0; a < 3; ++a) {
      const double prev = s.offset_count > 0 ? s.offset_sum[static_cast<size_t>(a)] / s.offset_count : 0.0;
      out.offset[static_cast<size_t>(a)] = prev + s.c(s.nc - 3 + a);
      s.offset_sum[static_cast<size_t>(a)] += out.offset[static_cast<size_t>(a)];
    }
    s.offset_count += 1;
  } else {
    out.offset = {0, 0, 0};
  }
  view.azimuth = std::fmod(view.azimuth, 360.0);
  if (view.azimuth < 0) view.azimuth += 360.0;
  out.valid = true;
  for (int d = 0; d < D; ++d) out.pose[static_cast<size_t>(d)] = static_cast<float>(P(d));
  out.view = view;
  out.scale = scale;
  out.e_prior = ep;
  out.e_control = ec;
  out.e_smooth = es;
  {
    // The root's image position implied by the fit: the present points' centroid minus the
    // projected control points' centroid (mm at the view) / scale; the root projects to 0.
    double f21[3 * State::kControl];
    s.control_points(P, f21);
    double mx = 0, my = 0;
    for (int j = 0; j < State::kControl; ++j) {
      if (!s.present[j]) continue;
      const auto xy = project_point({f21[j * 3], f21[j * 3 + 1], f21[j * 3 + 2]}, view);
      mx += xy[0];
      my += xy[1];
    }
    out.root_image = {s.centroid[0] - mx / s.np / scale, s.centroid[1] - my / s.np / scale};
  }
  s.prev2 = s.prev1;
  s.prev1 = P;
  s.prev_view = view;
  s.history = std::min(s.history + 1, 2);
  return out;
}

// One frame, in steps: 1. read_input (the five points centred over those present, and the
// control points), the start scale; 2. make_query (F_2D10 in mm, missing points filled);
// 3. find_neighbours, neighbour_poses; 4. build_prior (the local PCA); 5. neighbour_view;
// 6. refine (Ceres over the view and scale); 7. accept (the closed-form pose, the history).
const FrameReconstruction& Reconstructor::push(const float* points2d, const float* trunk2d) {
  assert(points2d != nullptr);
  State& s = *state_;
  s.out.frame = s.next_frame++;
  s.out.warning.clear();
  double rms = 0;
  if (!read_input(points2d, trunk2d, &rms))
    return invalid(std::to_string(s.np5) + " of 5 points, not reconstructed (at least " +
                   std::to_string(kMinPoints) + " needed)");
  const bool estimate_scale = options_.scale <= 0;
  double scale = start_scale(rms);
  float query[kDim2D];
  make_query(scale, query);
  find_neighbours(query);
  s.out.neighbours = static_cast<int>(s.knn.size());
  if (s.knn.empty()) return invalid("no neighbours (every entry excluded)");
  neighbour_poses();
  build_prior();
  View view = neighbour_view();
  if (options_.refine_view) refine(estimate_scale, &view, &scale);
  if (estimate_scale) {
    s.scale_sum += scale;
    s.scale_count += 1;
  }
  return accept(view, scale);
}

}  // namespace quadmotion::reconstruction
