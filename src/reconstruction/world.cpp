// A reconstruction placed in the world of a known camera: the root's path and the heading
// (include/quadmotion/reconstruction/reconstructor.hpp, place_in_world; docs/reconstruction.md).
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "quadmotion/error.hpp"
#include "quadmotion/reconstruction/reconstructor.hpp"

namespace quadmotion::reconstruction {

void place_in_world(ReconstructionResult& result, const camera::PinholeCamera& camera, double smooth_seconds,
                    double withers_height_mm) {
  if (!(smooth_seconds >= 0) || !std::isfinite(smooth_seconds))
    throw InvalidArgument("quadmotion: place_in_world: smooth_seconds must be >= 0");
  if (!std::isnan(withers_height_mm) && !(withers_height_mm > 0 && std::isfinite(withers_height_mm)))
    throw InvalidArgument("quadmotion: place_in_world: the withers height must be > 0 mm");
  if (!std::isnan(withers_height_mm)) {
    // The animal's size fixes the depth: the same image size at k x the body size is k x as far.
    const double own = result.withers_height();
    if (std::isfinite(own) && own > 0) {
      const double k = withers_height_mm / own;
      for (FrameReconstruction& fr : result.frames) {
        if (!fr.valid) continue;
        for (float& v : fr.pose) v = static_cast<float>(v * k);
        fr.scale *= k;
      }
    }
  }
  const int64_t n = static_cast<int64_t>(result.frames.size());
  const int64_t half = static_cast<int64_t>(std::lround(0.5 * smooth_seconds * result.fps));
  // The depth per frame: the median of the valid frames' scales within the window.
  std::vector<double> depth(static_cast<size_t>(n), std::nan(""));
  std::vector<double> window;
  for (int64_t f = 0; f < n; ++f) {
    if (!result.frames[static_cast<size_t>(f)].valid) continue;
    window.clear();
    for (int64_t g = std::max<int64_t>(0, f - half); g <= std::min(n - 1, f + half); ++g) {
      const FrameReconstruction& fr = result.frames[static_cast<size_t>(g)];
      if (fr.valid && std::isfinite(fr.scale) && fr.scale > 0) window.push_back(fr.scale);
    }
    if (window.empty()) continue;
    const auto mid = window.begin() + static_cast<std::ptrdiff_t>(window.size() / 2);
    std::nth_element(window.begin(), mid, window.end());
    depth[static_cast<size_t>(f)] = *mid;
  }
  const auto& R = camera.R;
  const auto centre = camera.centre();
  constexpr double kDeg = std::numbers::pi / 180.0;
  for (int64_t f = 0; f < n; ++f) {
    FrameReconstruction& fr = result.frames[static_cast<size_t>(f)];
    const double d = depth[static_cast<size_t>(f)];
    if (!fr.valid || !std::isfinite(d) || !std::isfinite(fr.root_image[0]) ||
        !std::isfinite(fr.root_image[1]))
      continue;
    // Camera frame (y down) -> world: X = R^T (Xc - t).
    const double xc[3] = {d * fr.root_image[0] - camera.t[0], -d * fr.root_image[1] - camera.t[1],
                          d - camera.t[2]};
    for (int a = 0; a < 3; ++a)
      fr.root_world[static_cast<size_t>(a)] = R[static_cast<size_t>(a)] * xc[0] +
                                              R[static_cast<size_t>(3 + a)] * xc[1] +
                                              R[static_cast<size_t>(6 + a)] * xc[2];
    const double to_cam = std::atan2(centre[1] - fr.root_world[1], centre[0] - fr.root_world[0]) / kDeg;
    double h = std::fmod(to_cam - fr.view.azimuth, 360.0);
    if (h < 0) h += 360.0;
    fr.heading = h;
  }
  result.world = true;
}

}  // namespace quadmotion::reconstruction
