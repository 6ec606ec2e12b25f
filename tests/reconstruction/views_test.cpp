// Views: the grid parser, the image basis convention and the centred F_2D10 projection.
#include <gtest/gtest.h>

#include <cmath>

#include "quadmotion/error.hpp"
#include "quadmotion/reconstruction.hpp"

namespace quadmotion::reconstruction {
namespace {

double dot(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
std::array<double, 3> cross(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

TEST(ViewGrid, DefaultIs36By10) {
  const ViewGrid g;
  EXPECT_EQ(g.size(), 360);
  EXPECT_EQ(g.view(0).azimuth, 0);
  EXPECT_EQ(g.view(0).elevation, 0);
  // Azimuth-major: index = ia * 10 + ie.
  EXPECT_EQ(g.view(13).azimuth, 10);
  EXPECT_EQ(g.view(13).elevation, 30);
  EXPECT_EQ(g.view(359).azimuth, 350);
  EXPECT_EQ(g.view(359).elevation, 90);
  EXPECT_THROW(g.view(360), InvalidArgument);
  EXPECT_THROW(g.view(-1), InvalidArgument);
}

TEST(ViewGrid, ParseRangesListsAndSingles) {
  const ViewGrid g = ViewGrid::parse("0:10:350", "0:10:90");
  EXPECT_EQ(g.azimuths.size(), 36u);
  EXPECT_EQ(g.elevations.size(), 10u);
  EXPECT_EQ(g.azimuths.back(), 350);
  const ViewGrid s = ViewGrid::parse("60:10:120", "0:10:40");
  EXPECT_EQ(s.size(), 35);
  const ViewGrid l = ViewGrid::parse("0,45,90", "90");
  ASSERT_EQ(l.azimuths.size(), 3u);
  EXPECT_EQ(l.azimuths[1], 45);
  ASSERT_EQ(l.elevations.size(), 1u);
  EXPECT_EQ(l.elevations[0], 90);
  // 0:5:180 has 37 values (inclusive end), 0:10:60 seven.
  EXPECT_EQ(ViewGrid::parse("0:5:180", "0:10:60").size(), 37 * 7);
}

TEST(ViewGrid, ParseRejectsBadText) {
  auto message = [](const std::string& a, const std::string& e) {
    try {
      ViewGrid::parse(a, e);
    } catch (const InvalidArgument& ex) {
      return std::string(ex.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("", "0").find("empty"), std::string::npos);
  EXPECT_NE(message("0:0:10", "0").find("step must be > 0"), std::string::npos);
  EXPECT_NE(message("0:-5:10", "0").find("step must be > 0"), std::string::npos);
  EXPECT_NE(message("abc", "0").find("'abc' is not a number"), std::string::npos);
  EXPECT_NE(message("0,x", "0").find("'x' is not a number"), std::string::npos);
  EXPECT_NE(message("10:10:0", "0").find("no views"), std::string::npos);
  EXPECT_NE(message("0:10", "0").find("first:step:last"), std::string::npos);
  EXPECT_NE(message("0", "100").find("[-90, 90]"), std::string::npos);
  ViewGrid empty;
  empty.azimuths.clear();
  std::string error;
  EXPECT_FALSE(empty.IsValid(&error));
  EXPECT_NE(error.find("no cells"), std::string::npos);
}

TEST(ViewBasis, OrthonormalRightHandedEverywhere) {
  for (double a = -180; a <= 360; a += 15)
    for (double e = -90; e <= 90; e += 15) {
      const ViewBasis b = view_basis({a, e});
      EXPECT_NEAR(dot(b.right, b.right), 1.0, 1e-12);
      EXPECT_NEAR(dot(b.up, b.up), 1.0, 1e-12);
      EXPECT_NEAR(dot(b.toward_camera, b.toward_camera), 1.0, 1e-12);
      EXPECT_NEAR(dot(b.right, b.up), 0.0, 1e-12);
      EXPECT_NEAR(dot(b.right, b.toward_camera), 0.0, 1e-12);
      EXPECT_NEAR(dot(b.up, b.toward_camera), 0.0, 1e-12);
      // right x up = toward the camera: x right, y up, z out of the image.
      const auto c = cross(b.right, b.up);
      for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(c[static_cast<size_t>(i)], b.toward_camera[static_cast<size_t>(i)], 1e-12);
    }
}

TEST(ViewBasis, DocumentedConvention) {
  // The animal faces +X, its left side is +Y, Z is up.
  const std::array<double, 3> head = {1000, 0, 500}, left = {0, 300, 0}, up = {0, 0, 100};
  // a = 0: the front view, the camera at +X; the animal's left (+Y) is to the image's right.
  EXPECT_NEAR(view_basis({0, 0}).toward_camera[0], 1.0, 1e-12);
  EXPECT_NEAR(project_point(left, {0, 0})[0], 300, 1e-9);
  EXPECT_NEAR(project_point(head, {0, 0})[0], 0, 1e-9);
  // a = 90: the camera on the animal's left (+Y), looking along -Y. Then the image's right
  // is -X: the head is to the image's LEFT and the tail to its right.
  EXPECT_NEAR(view_basis({90, 0}).toward_camera[1], 1.0, 1e-12);
  EXPECT_NEAR(project_point(head, {90, 0})[0], -1000, 1e-9);
  EXPECT_NEAR(project_point(head, {90, 0})[1], 500, 1e-9);
  // a = 270 (the right side): the head to the image's right.
  EXPECT_NEAR(project_point(head, {270, 0})[0], 1000, 1e-9);
  // a = 180: the back view; the animal's left is to the image's left.
  EXPECT_NEAR(project_point(left, {180, 0})[0], -300, 1e-9);
  // Up stays up for every side view; e = 90 is the top view (the camera at +Z), where the
  // image's up is -X at a = 0 (the head points down the image) and Z vanishes.
  EXPECT_NEAR(project_point(up, {37, 0})[1], 100, 1e-9);
  EXPECT_NEAR(view_basis({0, 90}).toward_camera[2], 1.0, 1e-12);
  EXPECT_NEAR(project_point(head, {0, 90})[1], -1000, 1e-9);
  EXPECT_NEAR(project_point(up, {0, 90})[1], 0, 1e-9);
  EXPECT_NEAR(project_point(left, {0, 90})[0], 300, 1e-9);
}

TEST(ViewAngle, DegreesBetweenViewDirections) {
  EXPECT_NEAR(view_angle_deg({90, 0}, {90, 0}), 0.0, 1e-6);
  EXPECT_NEAR(view_angle_deg({0, 0}, {180, 0}), 180.0, 1e-6);  // front and back
  EXPECT_NEAR(view_angle_deg({350, 0}, {10, 0}), 20.0, 1e-9);  // across 0/360
  EXPECT_NEAR(view_angle_deg({0, 90}, {123, 90}), 0.0, 1e-6);  // top: azimuth does not matter
  EXPECT_NEAR(view_angle_deg({90, 0}, {90, 30}), 30.0, 1e-9);
  // Two views 60 degrees apart in azimuth at elevation 60: cos = 0.25 * 0.5 + 0.75.
  EXPECT_NEAR(view_angle_deg({0, 60}, {60, 60}), std::acos(0.875) * 180 / M_PI, 1e-9);
}

TEST(ProjectF2D10, CentredAndMatchesProjectPoint) {
  const float pts[15] = {900, 20, 1300, 600, 250, 0, 650, -240, 10, -700, 230, 40, -750, -220, 0};
  for (const View v : {View{0, 0}, View{90, 0}, View{135, 30}, View{300, 80}}) {
    float out[10];
    project_f2d10(pts, v, out);
    double sx = 0, sy = 0;
    for (int p = 0; p < 5; ++p) {
      sx += out[p * 2];
      sy += out[p * 2 + 1];
    }
    EXPECT_NEAR(sx, 0, 1e-3);
    EXPECT_NEAR(sy, 0, 1e-3);
    // Differences between points are the plain projections' differences.
    for (int p = 1; p < 5; ++p) {
      const auto a = project_point({pts[0], pts[1], pts[2]}, v);
      const auto b = project_point({pts[p * 3], pts[p * 3 + 1], pts[p * 3 + 2]}, v);
      EXPECT_NEAR(out[0] - out[p * 2], a[0] - b[0], 1e-3);
      EXPECT_NEAR(out[1] - out[p * 2 + 1], a[1] - b[1], 1e-3);
    }
  }
  // Side view at a = 90: head (x = 900) left of the hind hooves (x = -700).
  float side[10];
  project_f2d10(pts, {90, 0}, side);
  EXPECT_LT(side[0], side[6]);
  EXPECT_NEAR(side[6] - side[0], 1600, 1e-2);
}

TEST(ProjectF2D10, NanInNanOut) {
  float pts[15] = {900, 20, 1300, 600, 250, 0, 650, -240, 10, -700, 230, 40, -750, -220, 0};
  pts[7] = std::nanf("");
  float out[10];
  project_f2d10(pts, {90, 0}, out);
  for (float v : out) EXPECT_TRUE(std::isnan(v));
}

}  // namespace
}  // namespace quadmotion::reconstruction
