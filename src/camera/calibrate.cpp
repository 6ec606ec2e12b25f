// Camera calibration from 2D-3D correspondences: normalised DLT (Hartley & Zisserman, alg.
// 7.1), RQ decomposition of P into K [R | t], then refinement of the intrinsics and the pose
// by reprojection error with Ceres (angle-axis rotation). See include/quadmotion/camera.hpp.
#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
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

}  // namespace

bool CalibrationOptions::IsValid(std::string* error) const {
  if (max_iterations < 1) {
    if (error) *error = "max_iterations must be >= 1, found " + std::to_string(max_iterations);
    return false;
  }
  return true;
}

// Over 80 lines: the DLT start, the Ceres refinement and the residual statistics share one parameter block.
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
  // Coplanar (or collinear, or coincident) 3D points leave the DLT a family of solutions.
  {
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
  // Rank 11 expected; a second (near) null vector means the configuration does not fix P.
  if (!(s(10) > 1e-9 * s(0)))
    fail(
        "the correspondences do not determine the camera (degenerate configuration: points on a plane or a "
        "twisted cubic through the camera centre)");
  const Eigen::VectorXd p = svd.matrixV().col(11);
  Mat34 Pn;
  Pn << p.segment<4>(0).transpose(), p.segment<4>(4).transpose(), p.segment<4>(8).transpose();
  const Mat34 P = T2.inverse() * Pn * T3;

  CalibrationResult result;
  result.correspondences = static_cast<int>(n);
  result.dlt = decompose(P);
  double dmax = 0;
  residuals(result.dlt, cs, result.residuals_px, result.dlt_rms_px, dmax);
  result.camera = result.dlt;
  if (options.zero_skew) result.camera.intrinsics.skew = 0;
  if (options.square_pixels)
    result.camera.intrinsics.fx = result.camera.intrinsics.fy =
        0.5 * (result.camera.intrinsics.fx + result.camera.intrinsics.fy);

  if (options.refine) {
    Intrinsics& k = result.camera.intrinsics;
    double focal[2] = {k.fx, k.fy}, principal[2] = {k.cx, k.cy}, skew[1] = {k.skew};
    double rotation[3], translation[3] = {result.camera.t[0], result.camera.t[1], result.camera.t[2]};
    // Ceres wants column-major for RotationMatrixToAngleAxis by default; R is row-major.
    ceres::RotationMatrixToAngleAxis(
        ceres::RowMajorAdapter3x3(static_cast<const double*>(result.camera.R.data())), rotation);
    ceres::Problem problem;
    for (size_t i = 0; i < n; ++i) {
      auto* cost = options.square_pixels
                       ? static_cast<ceres::CostFunction*>(
                             new ceres::AutoDiffCostFunction<ReprojectionError, 2, 1, 2, 1, 3, 3>(
                                 new ReprojectionError(X[i], x[i], true)))
                       : new ceres::AutoDiffCostFunction<ReprojectionError, 2, 2, 2, 1, 3, 3>(
                             new ReprojectionError(X[i], x[i], false));
      problem.AddResidualBlock(cost, nullptr, focal, principal, skew, rotation, translation);
    }
    if (options.zero_skew) problem.SetParameterBlockConstant(skew);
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
    PinholeCamera refined = result.camera;
    refined.intrinsics.fx = focal[0];
    refined.intrinsics.fy = options.square_pixels ? focal[0] : focal[1];
    refined.intrinsics.cx = principal[0];
    refined.intrinsics.cy = principal[1];
    refined.intrinsics.skew = skew[0];
    ceres::AngleAxisToRotationMatrix(rotation, ceres::RowMajorAdapter3x3(refined.R.data()));
    for (int i = 0; i < 3; ++i) refined.t[static_cast<size_t>(i)] = translation[i];
    // Keep the refinement only when it produced a usable camera (it cannot do worse in
    // theory, but a diverged solve must not replace a good linear estimate).
    std::vector<double> res;
    double rms = 0, mx = 0;
    residuals(refined, cs, res, rms, mx);
    double base_rms = 0, base_max = 0;
    std::vector<double> base;
    residuals(result.camera, cs, base, base_rms, base_max);
    if (refined.intrinsics.IsValid(nullptr) && std::isfinite(rms) && !(rms > base_rms))
      result.camera = refined;
  }
  residuals(result.camera, cs, result.residuals_px, result.rms_px, result.max_px);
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
  return j.dump(2);
}

}  // namespace quadmotion::camera
