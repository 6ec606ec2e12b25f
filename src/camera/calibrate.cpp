// Camera calibration from 2D-3D correspondences: normalised DLT (Hartley & Zisserman, alg.
// 7.1), RQ decomposition of P into K [R | t], then refinement of the intrinsics and the pose
// by reprojection error with Ceres (angle-axis rotation). See include/quadmotion/camera.hpp.
#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "quadmotion/camera.hpp"
#include "quadmotion/error.hpp"

namespace quadmotion::camera {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Mat34 = Eigen::Matrix<double, 3, 4>;

[[noreturn]] void fail(const std::string& what) { throw InvalidArgument("quadmotion: calibrate: " + what); }

// Hartley normalisation: a similarity moving the centroid to the origin with mean distance
// sqrt(dim) from it, so the DLT's matrix is well conditioned whatever the units.
template <int D>
Eigen::Matrix<double, D + 1, D + 1> normaliser(const std::vector<Eigen::Matrix<double, D, 1>>& pts) {
  Eigen::Matrix<double, D, 1> mean = Eigen::Matrix<double, D, 1>::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  double dist = 0;
  for (const auto& p : pts) dist += (p - mean).norm();
  dist /= static_cast<double>(pts.size());
  const double s = std::sqrt(static_cast<double>(D)) / dist;
  Eigen::Matrix<double, D + 1, D + 1> T = Eigen::Matrix<double, D + 1, D + 1>::Identity();
  T.template topLeftCorner<D, D>() *= s;
  T.template topRightCorner<D, 1>() = -s * mean;
  return T;
}

PinholeCamera to_camera(const Matrix3d& K, const Matrix3d& R, const Vector3d& t) {
  PinholeCamera cam;
  cam.intrinsics.fx = K(0, 0);
  cam.intrinsics.fy = K(1, 1);
  cam.intrinsics.cx = K(0, 2);
  cam.intrinsics.cy = K(1, 2);
  cam.intrinsics.skew = K(0, 1);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) cam.R[static_cast<size_t>(i * 3 + j)] = R(i, j);
    cam.t[static_cast<size_t>(i)] = t(i);
  }
  return cam;
}

// P = K' [R | t] with K' upper triangular with a positive diagonal and R a proper rotation
// (RQ decomposition via Householder QR of the row- and column-reversed matrix).
PinholeCamera decompose(Mat34 P) {
  Matrix3d M = P.leftCols<3>();
  // P is defined up to scale; a negative scale flips both det(M) and the depth of every point.
  if (M.determinant() < 0) {
    P = -P;
    M = -M;
  }
  Matrix3d J;
  J << 0, 0, 1, 0, 1, 0, 1, 0, 0;
  const Matrix3d A = (J * M).transpose();
  Eigen::HouseholderQR<Matrix3d> qr(A);
  const Matrix3d Q0 = qr.householderQ();
  const Matrix3d R0 = qr.matrixQR().triangularView<Eigen::Upper>();
  Matrix3d K = J * R0.transpose() * J;  // upper triangular
  Matrix3d R = J * Q0.transpose();      // orthogonal, M = K R
  // Make the diagonal of K positive: K D, D R with D = diag(+-1), D^2 = I.
  for (int i = 0; i < 3; ++i)
    if (K(i, i) < 0) {
      K.col(i) *= -1;
      R.row(i) *= -1;
    }
  const Vector3d t = K.triangularView<Eigen::Upper>().solve(Vector3d(P.col(3)));
  K /= K(2, 2);
  // det(M) > 0 and det(K) > 0 leave det(R) = +1 up to rounding.
  return to_camera(K, R, t);
}

// Reprojection residual of one correspondence; parameters split into blocks so that the
// options can hold some constant (skew) or shared (square pixels: one focal length).
struct ReprojectionError {
  ReprojectionError(const Vector3d& point, const Eigen::Vector2d& pixel, bool square_pixels)
      : X(point), x(pixel), square(square_pixels) {}
  template <typename T>
  bool operator()(const T* focal, const T* principal, const T* skew, const T* rotation, const T* translation,
                  T* residual) const {
    const T Xw[3] = {T(X(0)), T(X(1)), T(X(2))};
    T Xc[3];
    ceres::AngleAxisRotatePoint(rotation, Xw, Xc);
    for (int i = 0; i < 3; ++i) Xc[i] += translation[i];
    const T xn = Xc[0] / Xc[2], yn = Xc[1] / Xc[2];
    const T fx = focal[0], fy = square ? focal[0] : focal[1];
    residual[0] = fx * xn + skew[0] * yn + principal[0] - T(x(0));
    residual[1] = fy * yn + principal[1] - T(x(1));
    return true;
  }
  Vector3d X;
  Eigen::Vector2d x;
  bool square;
};

void residuals(const PinholeCamera& cam, std::span<const Correspondence> c, std::vector<double>& out,
               double& rms, double& max) {
  out.clear();
  double sum = 0;
  max = 0;
  for (const Correspondence& k : c) {
    const auto p = cam.project(k.world);
    const double e = std::hypot(p[0] - k.pixel[0], p[1] - k.pixel[1]);
    const double ev = std::isfinite(e) ? e : std::numeric_limits<double>::infinity();
    out.push_back(ev);
    sum += ev * ev;
    max = std::max(max, ev);
  }
  rms = c.empty() ? 0 : std::sqrt(sum / static_cast<double>(c.size()));
}

// The refinement's parameter blocks, filled from and written back to a camera.
struct Parameters {
  double focal[2], principal[2], skew[1], rotation[3], translation[3];
  explicit Parameters(const PinholeCamera& c)
      : focal{c.intrinsics.fx, c.intrinsics.fy},
        principal{c.intrinsics.cx, c.intrinsics.cy},
        skew{c.intrinsics.skew},
        translation{c.t[0], c.t[1], c.t[2]} {
    // Ceres wants column-major for RotationMatrixToAngleAxis by default; R is row-major.
    ceres::RotationMatrixToAngleAxis(ceres::RowMajorAdapter3x3(static_cast<const double*>(c.R.data())),
                                     rotation);
  }
  PinholeCamera camera(bool square_pixels) const {
    PinholeCamera c;
    c.intrinsics.fx = focal[0];
    c.intrinsics.fy = square_pixels ? focal[0] : focal[1];
    c.intrinsics.cx = principal[0];
    c.intrinsics.cy = principal[1];
    c.intrinsics.skew = skew[0];
    ceres::AngleAxisToRotationMatrix(rotation, ceres::RowMajorAdapter3x3(c.R.data()));
    for (int i = 0; i < 3; ++i) c.t[static_cast<size_t>(i)] = translation[i];
    return c;
  }
};

// The reprojection problem over every correspondence at `p`.
void build_problem(ceres::Problem& problem, Parameters& p, const std::vector<Vector3d>& X,
                   const std::vector<Eigen::Vector2d>& x, const CalibrationOptions& options) {
  for (size_t i = 0; i < X.size(); ++i) {
    auto* cost = options.square_pixels
                     ? static_cast<ceres::CostFunction*>(
                           new ceres::AutoDiffCostFunction<ReprojectionError, 2, 1, 2, 1, 3, 3>(
                               new ReprojectionError(X[i], x[i], true)))
                     : new ceres::AutoDiffCostFunction<ReprojectionError, 2, 2, 2, 1, 3, 3>(
                           new ReprojectionError(X[i], x[i], false));
    problem.AddResidualBlock(cost, nullptr, p.focal, p.principal, p.skew, p.rotation, p.translation);
  }
  if (options.zero_skew) problem.SetParameterBlockConstant(p.skew);
}

// Levenberg-Marquardt from `start`; the start itself when the solve does not improve on it.
PinholeCamera refine(const PinholeCamera& start, std::span<const Correspondence> cs,
                     const std::vector<Vector3d>& X, const std::vector<Eigen::Vector2d>& x,
                     const CalibrationOptions& options) {
  Parameters p(start);
  ceres::Problem problem;
  build_problem(problem, p, X, x, options);
  ceres::Solver::Options so;
  so.max_num_iterations = options.max_iterations;
  so.linear_solver_type = ceres::DENSE_QR;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.gradient_tolerance = 1e-12;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  const PinholeCamera refined = p.camera(options.square_pixels);
  // Keep the refinement only when it produced a usable camera (it cannot do worse in
  // theory, but a diverged solve must not replace a good linear estimate).
  std::vector<double> res;
  double rms = 0, mx = 0, base_rms = 0, base_max = 0;
  residuals(refined, cs, res, rms, mx);
  residuals(start, cs, res, base_rms, base_max);
  if (refined.intrinsics.IsValid(nullptr) && std::isfinite(rms) && !(rms > base_rms)) return refined;
  return start;
}

// One standard deviation of the intrinsics of `cam`: sigma^2 (J^T J)^-1 with sigma^2 the
// residual variance per coordinate. J's columns are first scaled to unit length (focal
// lengths in pixels, the rotation in radians and t in mm differ by orders of magnitude), so
// the conditioning test sees the geometry, not the units. Fails (a clear message) when the
// scaled J is rank deficient or so ill-conditioned that its inverse means nothing.
IntrinsicsUncertainty uncertainty(const PinholeCamera& cam, const std::vector<Vector3d>& X,
                                  const std::vector<Eigen::Vector2d>& x, const CalibrationOptions& options,
                                  double sum_squares, double* sigma) {
  Parameters p(cam);
  ceres::Problem problem;
  build_problem(problem, p, X, x, options);
  const int nf = options.square_pixels ? 1 : 2;
  // The free blocks in column order: focal, principal, [skew], rotation, translation.
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = {p.focal, p.principal};
  if (!options.zero_skew) eo.parameter_blocks.push_back(p.skew);
  eo.parameter_blocks.push_back(p.rotation);
  eo.parameter_blocks.push_back(p.translation);
  const int free = nf + 2 + (options.zero_skew ? 0 : 1) + 6;
  const int dof = 2 * static_cast<int>(X.size()) - free;
  if (dof < 1) fail(fmt::format("{} correspondences leave no redundancy for {} parameters", X.size(), free));
  *sigma = std::sqrt(sum_squares / dof);
  ceres::CRSMatrix crs;
  double cost = 0;
  problem.Evaluate(eo, &cost, nullptr, nullptr, &crs);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int k = crs.rows[static_cast<size_t>(r)]; k < crs.rows[static_cast<size_t>(r) + 1]; ++k)
      J(r, crs.cols[static_cast<size_t>(k)]) = crs.values[static_cast<size_t>(k)];
  assert(J.cols() == free);
  Eigen::VectorXd scale = J.colwise().norm().transpose();
  for (Eigen::Index c = 0; c < scale.size(); ++c) scale(c) = scale(c) > 0 ? 1.0 / scale(c) : 0.0;
  const Eigen::MatrixXd Js = J * scale.asDiagonal();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Js, Eigen::ComputeThinV);
  const Eigen::VectorXd sv = svd.singularValues();
  if (!(scale.minCoeff() > 0) || !(sv(sv.size() - 1) > 1e-8 * sv(0)))
    fail(fmt::format(
        "the solution is degenerate: the reprojection error does not determine every camera parameter "
        "(column-scaled Jacobian: reciprocal condition number {:.2g}; use frames with different poses and "
        "depths)",
        sv(0) > 0 ? sv(sv.size() - 1) / sv(0) : 0.0));
  const Eigen::MatrixXd V = svd.matrixV();
  const Eigen::MatrixXd cov = (*sigma) * (*sigma) * scale.asDiagonal() * V *
                              sv.cwiseInverse().cwiseAbs2().asDiagonal() * V.transpose() * scale.asDiagonal();
  IntrinsicsUncertainty u;
  u.fx = std::sqrt(std::max(0.0, cov(0, 0)));
  u.fy = options.square_pixels ? u.fx : std::sqrt(std::max(0.0, cov(1, 1)));
  u.cx = std::sqrt(std::max(0.0, cov(nf, nf)));
  u.cy = std::sqrt(std::max(0.0, cov(nf + 1, nf + 1)));
  u.skew = options.zero_skew ? 0.0 : std::sqrt(std::max(0.0, cov(nf + 2, nf + 2)));
  return u;
}

// The 3D points span 3D: coincident, collinear or coplanar points leave the DLT a family of
// solutions.
void check_spread(const std::vector<Vector3d>& X) {
  const size_t n = X.size();
  Vector3d mean = Vector3d::Zero();
  for (const auto& p : X) mean += p;
  mean /= static_cast<double>(n);
  Matrix3d C = Matrix3d::Zero();
  for (const auto& p : X) C += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Matrix3d> es(C);
  const Vector3d ev = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();  // ascending spreads
  if (!(ev(2) > 0)) fail(fmt::format("the {} 3D points all coincide", n));
  if (ev(0) < 1e-3 * ev(2))
    fail(
        fmt::format("the 3D points are coplanar or collinear (spread {:.3g} mm across their best plane, "
                    "{:.3g} mm along "
                    "it): the DLT needs points that span 3D (use frames with different poses)",
                    ev(0) / std::sqrt(static_cast<double>(n)), ev(2) / std::sqrt(static_cast<double>(n))));
}

// The normalised DLT: P (3x4) and the reciprocal condition number of the system.
Mat34 dlt(const std::vector<Vector3d>& X, const std::vector<Eigen::Vector2d>& x, double* condition) {
  const size_t n = X.size();
  const Eigen::Matrix4d T3 = normaliser<3>(X);
  const Matrix3d T2 = normaliser<2>(x);
  Eigen::MatrixXd A(2 * n, 12);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector4d Xn = T3 * X[i].homogeneous();
    const Vector3d xn = T2 * x[i].homogeneous();
    const Eigen::RowVector4d Xt = Xn.transpose();
    const auto r = static_cast<Eigen::Index>(2 * i);
    A.row(r) << Eigen::RowVector4d::Zero(), -xn(2) * Xt, xn(1) * Xt;
    A.row(r + 1) << xn(2) * Xt, Eigen::RowVector4d::Zero(), -xn(0) * Xt;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::VectorXd s = svd.singularValues();
  *condition = s(0) > 0 ? s(10) / s(0) : 0;
  // Rank 11 expected; a second (near) null vector means the configuration does not fix P.
  if (!(s(10) > 1e-9 * s(0)))
    fail(
        "the correspondences do not determine the camera (degenerate configuration: points on a plane or a "
        "twisted cubic through the camera centre)");
  const Eigen::VectorXd p = svd.matrixV().col(11);
  Mat34 Pn;
  Pn << p.segment<4>(0).transpose(), p.segment<4>(4).transpose(), p.segment<4>(8).transpose();
  return T2.inverse() * Pn * T3;
}

}  // namespace

bool CalibrationOptions::IsValid(std::string* error) const {
  if (max_iterations < 1) {
    if (error) *error = "max_iterations must be >= 1, found " + std::to_string(max_iterations);
    return false;
  }
  if (!(max_focal_uncertainty > 0)) {
    if (error) *error = fmt::format("max_focal_uncertainty must be > 0, found {}", max_focal_uncertainty);
    return false;
  }
  return true;
}

CalibrationResult calibrate(std::span<const Correspondence> cs, const CalibrationOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) fail(error);
  const size_t n = cs.size();
  if (n < 6)
    fail(fmt::format("need at least 6 2D-3D correspondences (11 unknowns of the projection matrix), found {}",
                     n));
  std::vector<Vector3d> X(n);
  std::vector<Eigen::Vector2d> x(n);
  for (size_t i = 0; i < n; ++i) {
    const auto& c = cs[i];
    for (double v : {c.world[0], c.world[1], c.world[2], c.pixel[0], c.pixel[1]})
      if (!std::isfinite(v))
        fail(fmt::format("correspondence {} ({}) has a non-finite coordinate", i,
                         c.name.empty() ? "unnamed" : c.name));
    X[i] = Vector3d(c.world[0], c.world[1], c.world[2]);
    x[i] = Eigen::Vector2d(c.pixel[0], c.pixel[1]);
  }
  check_spread(X);
  CalibrationResult result;
  result.correspondences = static_cast<int>(n);
  result.dlt = decompose(dlt(X, x, &result.dlt_condition));
  double dmax = 0;
  residuals(result.dlt, cs, result.residuals_px, result.dlt_rms_px, dmax);
  result.camera = result.dlt;
  if (options.zero_skew) result.camera.intrinsics.skew = 0;
  if (options.square_pixels)
    result.camera.intrinsics.fx = result.camera.intrinsics.fy =
        0.5 * (result.camera.intrinsics.fx + result.camera.intrinsics.fy);
  if (options.refine) result.camera = refine(result.camera, cs, X, x, options);
  residuals(result.camera, cs, result.residuals_px, result.rms_px, result.max_px);
  if (!std::isfinite(result.rms_px)) {
    const auto behind = std::count_if(result.residuals_px.begin(), result.residuals_px.end(),
                                      [](double e) { return !std::isfinite(e); });
    fail(fmt::format(
        "the solution is degenerate: {} of {} points lie behind the estimated camera (reprojection error "
        "not finite); the correspondences do not determine the camera (check the point names and frames)",
        behind, n));
  }
  const Intrinsics& k = result.camera.intrinsics;
  if (!k.IsValid(&error)) fail("the solution is degenerate: " + error);
  double sum_squares = 0;
  for (double e : result.residuals_px) sum_squares += e * e;
  result.uncertainty = uncertainty(result.camera, X, x, options, sum_squares, &result.sigma_px);
  const auto& u = result.uncertainty;
  const double rel = std::max(u.fx / k.fx, u.fy / k.fy);
  if (!(rel <= options.max_focal_uncertainty))
    fail(fmt::format(
        "the focal length is not determined: fx {:.1f} +- {:.1f} px, fy {:.1f} +- {:.1f} px ({:.1f}% > the "
        "limit of {:g}%, --max-focal-uncertainty); use more frames, with points spread over more depth",
        k.fx, u.fx, k.fy, u.fy, 100 * rel, 100 * options.max_focal_uncertainty));
  return result;
}

std::string CalibrationResult::to_json() const {
  auto camera_json = [](const PinholeCamera& c) {
    nlohmann::json j;
    j["fx"] = c.intrinsics.fx;
    j["fy"] = c.intrinsics.fy;
    j["cx"] = c.intrinsics.cx;
    j["cy"] = c.intrinsics.cy;
    j["skew"] = c.intrinsics.skew;
    j["R"] = {{c.R[0], c.R[1], c.R[2]}, {c.R[3], c.R[4], c.R[5]}, {c.R[6], c.R[7], c.R[8]}};
    j["t"] = c.t;
    j["centre"] = c.centre();
    return j;
  };
  nlohmann::json j = camera_json(camera);
  j["correspondences"] = correspondences;
  j["rms_px"] = rms_px;
  j["max_px"] = max_px;
  j["dlt"] = camera_json(dlt);
  j["dlt"]["rms_px"] = dlt_rms_px;
  j["residuals_px"] = residuals_px;
  j["uncertainty"] = {{"fx", uncertainty.fx},
                      {"fy", uncertainty.fy},
                      {"cx", uncertainty.cx},
                      {"cy", uncertainty.cy},
                      {"skew", uncertainty.skew}};
  j["sigma_px"] = sigma_px;
  j["dlt_condition"] = dlt_condition;
  return j.dump(2);
}

}  // namespace quadmotion::camera
