// Views of the normalised animal: the grid of (azimuth, elevation) cameras, their image
// basis and the orthographic F_2D10 projection (conventions in reconstruction/views.hpp).
#include "quadmotion/reconstruction/views.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

#include "quadmotion/error.hpp"

namespace quadmotion::reconstruction {

namespace {

constexpr double kDegree = std::numbers::pi / 180.0;

double parse_number(const std::string& text, const std::string& whole, const char* axis) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  // Trailing blanks are fine; anything else is not a number.
  while (used < text.size() && (text[used] == ' ' || text[used] == '\t')) ++used;
  if (text.empty() || used != text.size() || !std::isfinite(v))
    throw InvalidArgument("quadmotion: views: " + std::string(axis) + " '" + whole + "': '" + text +
                          "' is not a number");
  return v;
}

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t");
  return s.substr(a, b - a + 1);
}

// "first:step:last" (inclusive), "v" or "v1,v2,...".
std::vector<double> parse_axis(const std::string& text, const char* axis) {
  const std::string t = trim(text);
  if (t.empty()) throw InvalidArgument("quadmotion: views: the " + std::string(axis) + " list is empty");
  std::vector<double> out;
  if (t.find(':') != std::string::npos) {
    std::vector<std::string> parts;
    std::stringstream ss(t);
    std::string part;
    while (std::getline(ss, part, ':')) parts.push_back(trim(part));
    if (parts.size() != 3)
      throw InvalidArgument("quadmotion: views: " + std::string(axis) + " '" + t +
                            "': expected first:step:last");
    const double first = parse_number(parts[0], t, axis);
    const double step = parse_number(parts[1], t, axis);
    const double last = parse_number(parts[2], t, axis);
    if (!(step > 0))
      throw InvalidArgument("quadmotion: views: " + std::string(axis) + " '" + t + "': the step must be > 0");
    if (last < first)
      throw InvalidArgument("quadmotion: views: " + std::string(axis) + " '" + t +
                            "': no views (last < first)");
    const double n = std::floor((last - first) / step + 1e-9);
    if (n > 100000)
      throw InvalidArgument("quadmotion: views: " + std::string(axis) + " '" + t + "': too many views");
    for (int i = 0; i <= static_cast<int>(n); ++i) out.push_back(first + step * i);
    return out;
  }
  std::stringstream ss(t);
  std::string part;
  while (std::getline(ss, part, ',')) out.push_back(parse_number(trim(part), t, axis));
  return out;
}

}  // namespace

View ViewGrid::view(int index) const {
  if (index < 0 || index >= size())
    throw InvalidArgument("quadmotion: views: view " + std::to_string(index) + " is outside the grid of " +
                          std::to_string(size()) + " views");
  const size_t ne = elevations.size();
  return View{azimuths[static_cast<size_t>(index) / ne], elevations[static_cast<size_t>(index) % ne]};
}

ViewGrid ViewGrid::parse(const std::string& azimuths, const std::string& elevations) {
  ViewGrid g;
  g.azimuths = parse_axis(azimuths, "azimuth");
  g.elevations = parse_axis(elevations, "elevation");
  std::string error;
  if (!g.IsValid(&error)) throw InvalidArgument("quadmotion: views: " + error);
  return g;
}

bool ViewGrid::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (azimuths.empty() || elevations.empty())
    return fail("the view grid has no cells (" + std::to_string(azimuths.size()) + " azimuths x " +
                std::to_string(elevations.size()) + " elevations)");
  for (double a : azimuths)
    if (!std::isfinite(a)) return fail("azimuths must be finite");
  for (double e : elevations)
    if (!std::isfinite(e) || e < -90 || e > 90)
      return fail("elevations must lie within [-90, 90], found " + std::to_string(e));
  return true;
}

ViewBasis view_basis(const View& view) {
  const double a = view.azimuth * kDegree, e = view.elevation * kDegree;
  const double ca = std::cos(a), sa = std::sin(a), ce = std::cos(e), se = std::sin(e);
  ViewBasis b;
  b.right = {-sa, ca, 0.0};
  b.up = {-se * ca, -se * sa, ce};
  b.toward_camera = {ce * ca, ce * sa, se};
  return b;
}

double view_angle_deg(const View& a, const View& b) {
  const auto da = view_basis(a).toward_camera, db = view_basis(b).toward_camera;
  const double d = da[0] * db[0] + da[1] * db[1] + da[2] * db[2];
  return std::acos(std::clamp(d, -1.0, 1.0)) / kDegree;
}

std::array<double, 2> project_point(const std::array<double, 3>& p, const View& view) {
  const ViewBasis b = view_basis(view);
  return {b.right[0] * p[0] + b.right[1] * p[1] + b.right[2] * p[2],
          b.up[0] * p[0] + b.up[1] * p[1] + b.up[2] * p[2]};
}

GroundCheck check_camera_above_ground(const View& view, double withers_mm, double depth_mm,
                                      double tolerance_deg) {
  GroundCheck g;
  g.elevation_deg = view.elevation;
  g.withers_mm = withers_mm;
  g.depth_mm = depth_mm;
  char buf[320];
  if (std::isfinite(depth_mm) && depth_mm > 0) {
    g.camera_height_mm = withers_mm + depth_mm * std::sin(view.elevation * kDegree);
    g.below = g.camera_height_mm < 0;
    std::snprintf(
        buf, sizeof buf,
        "the estimated view (elevation %.1f deg at a depth of %.0f mm, the withers %.0f mm above the "
        "ground) puts the camera %.0f mm below the ground",
        view.elevation, depth_mm, withers_mm, -g.camera_height_mm);
  } else {
    g.camera_height_mm = std::nan("");
    g.below = view.elevation < -tolerance_deg;
    std::snprintf(buf, sizeof buf,
                  "the estimated view (elevation %.1f deg, orthographic: the camera infinitely far) puts the "
                  "camera below the ground (elevation below -%.0f deg)",
                  view.elevation, tolerance_deg);
  }
  if (g.below) g.message = buf;
  return g;
}

void project_f2d10(const float* points15, const View& view, float* out10) {
  const ViewBasis b = view_basis(view);
  double xy[10];
  double cx = 0, cy = 0;
  for (int p = 0; p < 5; ++p) {
    const double X = points15[p * 3], Y = points15[p * 3 + 1], Z = points15[p * 3 + 2];
    xy[p * 2] = b.right[0] * X + b.right[1] * Y + b.right[2] * Z;
    xy[p * 2 + 1] = b.up[0] * X + b.up[1] * Y + b.up[2] * Z;
    cx += xy[p * 2];
    cy += xy[p * 2 + 1];
  }
  cx /= 5.0;
  cy /= 5.0;
  // A NaN anywhere makes the centroid NaN, so every output is NaN (NaN in, NaN out).
  for (int p = 0; p < 5; ++p) {
    out10[p * 2] = static_cast<float>(xy[p * 2] - cx);
    out10[p * 2 + 1] = static_cast<float>(xy[p * 2 + 1] - cy);
  }
}

}  // namespace quadmotion::reconstruction
