// Views (the paper's section 4.3). A view (azimuth a, elevation e, degrees) is an
// orthographic camera on a sphere around the normalised animal (root at the origin, facing +X,
// Z up; features.hpp). The camera sits in direction d = (cos e cos a, cos e sin a, sin e) and
// looks along -d: a = 0 is the front view, a = 90 the animal's left side (+Y), a = 180 the
// back, e = 90 the top. The image basis is right = (-sin a, cos a, 0), up = (-sin e cos a,
// -sin e sin a, cos e): image x to the right, image y up, mm. F_2D10 of a frame at a view =
// the five feature points (head, LF, RF, LH, RH) projected to (x, y) and centred at their 2D
// centroid: 10 floats, mm.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace quadmotion::reconstruction {

inline constexpr int kDim2D = 10;    // F_2D10
inline constexpr int kDimTrunk = 4;  // root and heading 2D points (x, y each), not part of F_2D10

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

// Where a view puts the camera against the ground under the animal. The camera sits in the
// view's direction from the root, which stands withers_mm above the ground (the stance hooves):
// at a known distance depth_mm (pinhole input: the reconstruction's scale is the depth) its
// height above the ground is withers_mm + depth_mm sin(elevation), below the ground when that
// is negative. Orthographic input has no depth: the camera is infinitely far, so any
// elevation below 0 puts it below the ground; the rule allows the estimate's error,
// elevation < -tolerance_deg. A camera below the ground cannot see the animal (the ground is
// opaque), so such a view estimate is wrong (a mirrored pose, too few frames to pool).
struct GroundCheck {
  double elevation_deg = 0;
  double withers_mm = 0;
  double depth_mm = 0;          // NaN: orthographic (unknown)
  double camera_height_mm = 0;  // NaN: orthographic
  bool below = false;
  std::string message;  // the rule and the numbers, when below
};
GroundCheck check_camera_above_ground(const View& view, double withers_mm, double depth_mm,
                                      double tolerance_deg = 5.0);

}  // namespace quadmotion::reconstruction
