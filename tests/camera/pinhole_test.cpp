// Intrinsics and PinholeCamera: normalisation, look_at geometry, projection and centre.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "quadmotion/camera.hpp"
#include "quadmotion/error.hpp"

namespace qc = quadmotion::camera;

TEST(Intrinsics, ValidatesFocalLengthsAndPrincipalPoint) {
  std::string error;
  EXPECT_TRUE(qc::Intrinsics{}.IsValid(&error));
  qc::Intrinsics k;
  k.fx = 0;
  EXPECT_FALSE(k.IsValid(&error));
  EXPECT_NE(error.find("fx = 0"), std::string::npos) << error;
  k = {};
  k.fy = -5;
  EXPECT_FALSE(k.IsValid(&error));
  k = {};
  k.cx = NAN;
  EXPECT_FALSE(k.IsValid(&error));
  EXPECT_NE(error.find("principal point"), std::string::npos) << error;
  k = {};
  k.fx = INFINITY;
  EXPECT_FALSE(k.IsValid(nullptr));
}

TEST(Intrinsics, NormaliseInvertsThePixelMapping) {
  qc::Intrinsics k{1200, 1100, 650, 370, 3.0};
  const double x = 0.12, y = -0.07;
  const double u = k.fx * x + k.skew * y + k.cx, v = k.fy * y + k.cy;
  auto n = k.normalise(u, v);
  EXPECT_NEAR(n[0], x, 1e-12);
  EXPECT_NEAR(n[1], y, 1e-12);
  auto c = k.normalise(k.cx, k.cy);
  EXPECT_DOUBLE_EQ(c[0], 0.0);
  EXPECT_DOUBLE_EQ(c[1], 0.0);
}

TEST(PinholeCamera, LookAtPutsTheTargetAtThePrincipalPointAndUpUp) {
  qc::Intrinsics k{1000, 1000, 640, 360};
  // Camera 5 m south of the origin, 1 m high, looking north at a point 1 m high.
  auto cam = qc::PinholeCamera::look_at(k, {0, -5000, 1000}, {0, 0, 1000});
  auto p = cam.project({0, 0, 1000});
  EXPECT_NEAR(p[0], 640, 1e-9);
  EXPECT_NEAR(p[1], 360, 1e-9);
  EXPECT_NEAR(cam.depth({0, 0, 1000}), 5000, 1e-9);
  // A point higher up appears higher in the image (smaller v); east (+X) is to the right.
  auto up = cam.project({0, 0, 1500});
  EXPECT_NEAR(up[0], 640, 1e-9);
  EXPECT_NEAR(up[1], 360 - 1000 * 500.0 / 5000.0, 1e-9);
  auto east = cam.project({500, 0, 1000});
  EXPECT_NEAR(east[0], 640 + 100, 1e-9);
  EXPECT_NEAR(east[1], 360, 1e-9);
  auto c = cam.centre();
  EXPECT_NEAR(c[0], 0, 1e-9);
  EXPECT_NEAR(c[1], -5000, 1e-9);
  EXPECT_NEAR(c[2], 1000, 1e-9);
}

TEST(PinholeCamera, RotationIsProperAndOrthonormal) {
  auto cam = qc::PinholeCamera::look_at({}, {3000, 4000, 2500}, {100, -200, 800});
  const auto& R = cam.R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double dot = R[i * 3] * R[j * 3] + R[i * 3 + 1] * R[j * 3 + 1] + R[i * 3 + 2] * R[j * 3 + 2];
      EXPECT_NEAR(dot, i == j ? 1.0 : 0.0, 1e-12);
    }
  double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
               R[2] * (R[3] * R[7] - R[4] * R[6]);
  EXPECT_NEAR(det, 1.0, 1e-12);
  auto c = cam.centre();
  EXPECT_NEAR(c[0], 3000, 1e-9);
  EXPECT_NEAR(c[1], 4000, 1e-9);
  EXPECT_NEAR(c[2], 2500, 1e-9);
  auto p = cam.project({100, -200, 800});
  EXPECT_NEAR(p[0], 640, 1e-9);
  EXPECT_NEAR(p[1], 360, 1e-9);
}

TEST(PinholeCamera, ProjectMatchesTheFormulaWithSkew) {
  qc::PinholeCamera cam;
  cam.intrinsics = {900, 950, 300, 200, 2.5};
  cam.t = {10, -20, 3000};
  auto p = cam.project({100, 50, 0});
  const double xc = 110, yc = 30, zc = 3000;
  EXPECT_NEAR(p[0], 900 * xc / zc + 2.5 * yc / zc + 300, 1e-12);
  EXPECT_NEAR(p[1], 950 * yc / zc + 200, 1e-12);
}

TEST(PinholeCamera, PointsBehindTheCameraAreNaN) {
  auto cam = qc::PinholeCamera::look_at({}, {0, -5000, 1000}, {0, 0, 1000});
  EXPECT_LT(cam.depth({0, -6000, 1000}), 0);
  auto p = cam.project({0, -6000, 1000});
  EXPECT_TRUE(std::isnan(p[0]) && std::isnan(p[1]));
  auto q = cam.project(cam.centre());  // depth 0
  EXPECT_TRUE(std::isnan(q[0]));
}

TEST(PinholeCamera, LookAtRejectsDegenerateInput) {
  EXPECT_THROW(qc::PinholeCamera::look_at({}, {0, 0, 0}, {0, 0, 0}), quadmotion::InvalidArgument);
  // Looking straight down with Z up: no defined image "up".
  EXPECT_THROW(qc::PinholeCamera::look_at({}, {0, 0, 5000}, {0, 0, 0}), quadmotion::InvalidArgument);
  qc::Intrinsics bad;
  bad.fx = -1;
  EXPECT_THROW(qc::PinholeCamera::look_at(bad, {0, -1, 0}, {0, 0, 0}), quadmotion::InvalidArgument);
  EXPECT_THROW(qc::PinholeCamera::look_at({}, {NAN, -1, 0}, {0, 0, 0}), quadmotion::InvalidArgument);
  // Looking straight down works with another up vector.
  auto cam = qc::PinholeCamera::look_at({}, {0, 0, 5000}, {0, 0, 0}, {0, 1, 0});
  EXPECT_NEAR(cam.depth({0, 0, 0}), 5000, 1e-9);
}
