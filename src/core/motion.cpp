#include "quadmotion/motion.hpp"

#include <algorithm>
#include <set>

#include "quadmotion/error.hpp"

namespace quadmotion {

Motion::Motion(int64_t frames, std::vector<std::string> marker_names, double frames_per_second)
    : fps(frames_per_second), markers(std::move(marker_names)), num_frames(frames) {
  xyz.assign(static_cast<size_t>(frames) * markers.size() * 3, kMissing);
}

int Motion::marker_index(std::string_view name) const {
  for (size_t i = 0; i < markers.size(); ++i)
    if (markers[i] == name) return static_cast<int>(i);
  return -1;
}

double Motion::missing_fraction() const {
  const int64_t samples = num_frames * num_markers();
  if (samples == 0) return 0.0;
  int64_t missing = 0;
  for (int64_t i = 0; i < samples; ++i)
    if (std::isnan(xyz[static_cast<size_t>(i) * 3])) ++missing;
  return static_cast<double>(missing) / static_cast<double>(samples);
}

void Motion::validate() const {
  if (!(fps > 0.0) || !std::isfinite(fps))
    throw InvalidArgument("motion '" + meta.name + "': fps must be positive, found " + std::to_string(fps));
  if (num_frames < 0) throw InvalidArgument("motion '" + meta.name + "': negative frame count");
  if (xyz.size() != static_cast<size_t>(num_frames) * markers.size() * 3)
    throw InvalidArgument("motion '" + meta.name + "': buffer holds " + std::to_string(xyz.size()) +
                          " floats, expected frames x markers x 3 = " +
                          std::to_string(static_cast<size_t>(num_frames) * markers.size() * 3));
  std::set<std::string> seen;
  for (const auto& m : markers) {
    if (!seen.insert(m).second)
      throw InvalidArgument("motion '" + meta.name + "': marker name '" + m + "' appears twice");
  }
  const size_t channels = analog.names.size();
  if (analog.samples.size() != static_cast<size_t>(analog.num_samples) * channels || analog.num_samples < 0)
    throw InvalidArgument(
        "motion '" + meta.name + "': analog buffer holds " + std::to_string(analog.samples.size()) +
        " floats, expected samples x channels = " +
        std::to_string(static_cast<size_t>(std::max<int64_t>(analog.num_samples, 0)) * channels));
  if ((!analog.units.empty() && analog.units.size() != channels) ||
      (!analog.descriptions.empty() && analog.descriptions.size() != channels))
    throw InvalidArgument("motion '" + meta.name + "': analog units or descriptions do not match the " +
                          std::to_string(channels) + " channels");
  if (channels > 0 && (!(analog.rate > 0) || !std::isfinite(analog.rate)))
    throw InvalidArgument("motion '" + meta.name + "': analog rate must be positive, found " +
                          std::to_string(analog.rate));
  for (const auto& e : events)
    if (!std::isfinite(e.time_s))
      throw InvalidArgument("motion '" + meta.name + "': event '" + e.label + "' has no finite time");
}

Track2D::Track2D(int64_t frames, std::vector<std::string> point_names, double frames_per_second)
    : fps(frames_per_second), points(std::move(point_names)), num_frames(frames) {
  xy.assign(static_cast<size_t>(frames) * points.size() * 2, kMissing);
}

int Track2D::point_index(std::string_view name) const {
  for (size_t i = 0; i < points.size(); ++i)
    if (points[i] == name) return static_cast<int>(i);
  return -1;
}

double Track2D::missing_fraction() const {
  const int64_t samples = num_frames * num_points();
  if (samples == 0) return 0.0;
  int64_t missing = 0;
  for (int64_t i = 0; i < samples; ++i)
    if (std::isnan(xy[static_cast<size_t>(i) * 2])) ++missing;
  return static_cast<double>(missing) / static_cast<double>(samples);
}

void Track2D::validate() const {
  if (xy.size() != static_cast<size_t>(num_frames) * points.size() * 2)
    throw InvalidArgument("2D track '" + meta.name + "': buffer size does not match frames x points x 2");
  if (!likelihood.empty() && likelihood.size() != static_cast<size_t>(num_frames) * points.size())
    throw InvalidArgument("2D track '" + meta.name + "': likelihood size does not match frames x points");
}

}  // namespace quadmotion
