// Intrinsics and the posed pinhole camera (include/quadmotion/camera.hpp).
#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <string>

#include "quadmotion/camera.hpp"
#include "quadmotion/error.hpp"

namespace quadmotion::camera {
namespace {

using Vec3 = std::array<double, 3>;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const Vec3& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
bool finite3(const Vec3& a) { return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]); }

}  // namespace

bool Intrinsics::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (!std::isfinite(fx) || !std::isfinite(fy) || !(fx > 0) || !(fy > 0))
    return fail(fmt::format("focal lengths must be finite and > 0, found fx = {}, fy = {}", fx, fy));
  if (!std::isfinite(cx) || !std::isfinite(cy))
    return fail(fmt::format("principal point must be finite, found cx = {}, cy = {}", cx, cy));
  if (!std::isfinite(skew)) return fail(fmt::format("skew must be finite, found {}", skew));
  return true;
}

std::array<double, 2> Intrinsics::normalise(double u, double v) const {
  // Inverse of u = fx x + skew y + cx, v = fy y + cy.
  const double y = (v - cy) / fy;
  const double x = (u - cx - skew * y) / fx;
  return {x, y};
}

PinholeCamera PinholeCamera::look_at(const Intrinsics& intrinsics, const Vec3& eye, const Vec3& target,
                                     const Vec3& up) {
  std::string error;
  if (!intrinsics.IsValid(&error)) throw InvalidArgument("camera look_at: " + error);
  if (!finite3(eye) || !finite3(target) || !finite3(up))
    throw InvalidArgument("camera look_at: eye, target and up must be finite");
  const Vec3 forward_raw = sub(target, eye);
  const double fn = norm(forward_raw);
  if (!(fn > 0)) throw InvalidArgument("camera look_at: eye and target are the same point");
  const Vec3 f{forward_raw[0] / fn, forward_raw[1] / fn, forward_raw[2] / fn};
  // Camera x (right) = forward x up, y (down) = forward x right; a right-handed frame.
  const Vec3 right_raw = cross(f, up);
  const double rn = norm(right_raw);
  if (!(rn > 1e-9 * (norm(up) + 1e-300)))
    throw InvalidArgument("camera look_at: viewing direction is parallel to the up vector");
  const Vec3 r{right_raw[0] / rn, right_raw[1] / rn, right_raw[2] / rn};
  const Vec3 d = cross(f, r);
  PinholeCamera cam;
  cam.intrinsics = intrinsics;
  cam.R = {r[0], r[1], r[2], d[0], d[1], d[2], f[0], f[1], f[2]};
  for (int i = 0; i < 3; ++i)
    cam.t[i] = -(cam.R[i * 3] * eye[0] + cam.R[i * 3 + 1] * eye[1] + cam.R[i * 3 + 2] * eye[2]);
  return cam;
}

double PinholeCamera::depth(const Vec3& world) const {
  return R[6] * world[0] + R[7] * world[1] + R[8] * world[2] + t[2];
}

std::array<double, 2> PinholeCamera::project(const Vec3& world) const {
  const double xc = R[0] * world[0] + R[1] * world[1] + R[2] * world[2] + t[0];
  const double yc = R[3] * world[0] + R[4] * world[1] + R[5] * world[2] + t[1];
  const double zc = R[6] * world[0] + R[7] * world[1] + R[8] * world[2] + t[2];
  if (!(zc > 0)) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {nan, nan};
  }
  const double x = xc / zc, y = yc / zc;
  return {intrinsics.fx * x + intrinsics.skew * y + intrinsics.cx, intrinsics.fy * y + intrinsics.cy};
}

Vec3 PinholeCamera::centre() const {
  return {-(R[0] * t[0] + R[3] * t[1] + R[6] * t[2]), -(R[1] * t[0] + R[4] * t[1] + R[7] * t[2]),
          -(R[2] * t[0] + R[5] * t[1] + R[8] * t[2])};
}

}  // namespace quadmotion::camera
