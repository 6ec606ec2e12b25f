// Synchronous 2D-3D correspondences from a 2D track file and a 3D motion file, for
// calibrate() (include/quadmotion/camera.hpp).
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>
#include <unordered_map>
#include <vector>

#include "quadmotion/camera.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"

namespace quadmotion::camera {
namespace {

// "Subject:HoofLF" and "hooflf" name the same point (C3D labels carry a subject prefix).
std::string key(const std::string& name) {
  const size_t colon = name.rfind(':');
  std::string k = colon == std::string::npos ? name : name.substr(colon + 1);
  std::transform(k.begin(), k.end(), k.begin(), [](unsigned char c) { return std::tolower(c); });
  return k;
}

std::string join(const std::vector<std::string>& v, size_t limit = 8) {
  std::string out;
  for (size_t i = 0; i < v.size() && i < limit; ++i) out += (i ? ", " : "") + v[i];
  if (v.size() > limit) out += fmt::format(", ... ({} in all)", v.size());
  return out;
}

}  // namespace

std::vector<Correspondence> read_correspondences(const std::filesystem::path& points2d,
                                                 const std::filesystem::path& points3d,
                                                 std::span<const int64_t> frames, NameMatch* match) {
  const Track2D track = io::read_track2d(points2d);
  const Motion motion = io::read_motion(points3d);
  // Point pairs: 2D point index -> 3D marker index, matched by key.
  std::unordered_map<std::string, int> marker_of;
  for (int m = 0; m < motion.num_markers(); ++m)
    marker_of.emplace(key(motion.markers[static_cast<size_t>(m)]), m);
  std::vector<std::pair<int, int>> pairs;
  std::vector<bool> used3d(static_cast<size_t>(motion.num_markers()), false);
  NameMatch names;
  for (int p = 0; p < track.num_points(); ++p) {
    const std::string& n2 = track.points[static_cast<size_t>(p)];
    auto it = marker_of.find(key(n2));
    if (it == marker_of.end()) {
      names.only_2d.push_back(n2);
      continue;
    }
    pairs.emplace_back(p, it->second);
    used3d[static_cast<size_t>(it->second)] = true;
    const std::string& n3 = motion.markers[static_cast<size_t>(it->second)];
    names.matched.push_back(n2 == n3 ? n2 : n2 + " = " + n3);
  }
  for (int m = 0; m < motion.num_markers(); ++m)
    if (!used3d[static_cast<size_t>(m)]) names.only_3d.push_back(motion.markers[static_cast<size_t>(m)]);
  if (match) *match = names;
  if (pairs.empty())
    throw InvalidArgument(fmt::format(
        "quadmotion: calibrate: no point of {} ({}) names a marker of {} ({}); names are compared without a "
        "'Subject:' prefix and case",
        points2d.string(), join(track.points), points3d.string(), join(motion.markers)));
  const int64_t common = std::min(track.num_frames, motion.num_frames);
  std::vector<int64_t> use;
  if (frames.empty()) {
    for (int64_t f = 0; f < common; ++f) use.push_back(f);
  } else {
    for (int64_t f : frames) {
      if (f < 0 || f >= common)
        throw InvalidArgument(
            fmt::format("quadmotion: calibrate: frame {} is not in both files (the 2D file has {} frames, "
                        "the 3D file {}; "
                        "frames are 0-based indices)",
                        f, track.num_frames, motion.num_frames));
      use.push_back(f);
    }
  }
  std::vector<Correspondence> out;
  for (int64_t f : use)
    for (const auto& [p, m] : pairs) {
      const float* uv = track.at(f, p);
      const float* xyz = motion.xyz.data() + f * motion.stride() + static_cast<int64_t>(m) * 3;
      if (!std::isfinite(uv[0]) || !std::isfinite(uv[1]) || !std::isfinite(xyz[0]) ||
          !std::isfinite(xyz[1]) || !std::isfinite(xyz[2]))
        continue;
      Correspondence c;
      c.world = {xyz[0], xyz[1], xyz[2]};
      c.pixel = {uv[0], uv[1]};
      c.name = fmt::format("frame {}, {}", f, track.points[static_cast<size_t>(p)]);
      out.push_back(std::move(c));
    }
  return out;
}

}  // namespace quadmotion::camera
