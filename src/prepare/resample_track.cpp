// Resampling of 2D keypoint tracks (prepare.hpp): a track is packed into a Motion whose three
// "axes" are x, y and likelihood, so resample()'s anti-aliasing, run handling and gap rules
// apply unchanged, then unpacked.
#include <algorithm>
#include <cmath>
#include <string>

#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"

namespace quadmotion::prepare {

Track2D resample_track(const Track2D& track, const ResampleOptions& options) {
  track.validate();
  if (!(track.fps > 0))
    throw InvalidArgument("quadmotion: resample: the 2D track '" + track.meta.name +
                          "' has no frame rate (set it with --input-fps)");
  const int np = track.num_points();
  const bool has_lk = track.likelihood.size() == static_cast<size_t>(track.num_frames) * track.points.size();
  Motion packed(track.num_frames, track.points, track.fps);
  packed.meta = track.meta;
  for (int64_t f = 0; f < track.num_frames; ++f)
    for (int p = 0; p < np; ++p) {
      float* out = packed.at(f, p);
      if (!track.present(f, p)) continue;  // NaN in all three: a gap
      out[0] = track.at(f, p)[0];
      out[1] = track.at(f, p)[1];
      const float l = has_lk ? track.likelihood[static_cast<size_t>(f * np + p)] : 1.0f;
      out[2] = std::isnan(l) ? 1.0f : l;
    }
  const Motion r = resample(packed, options);
  Track2D out(r.num_frames, track.points, r.fps);
  out.meta = track.meta;
  if (has_lk) out.likelihood.assign(static_cast<size_t>(r.num_frames) * track.points.size(), 0.0f);
  for (int64_t f = 0; f < r.num_frames; ++f)
    for (int p = 0; p < np; ++p) {
      const float* q = r.at(f, p);
      if (std::isnan(q[0]) || std::isnan(q[1])) continue;
      out.at(f, p)[0] = q[0];
      out.at(f, p)[1] = q[1];
      if (has_lk) out.likelihood[static_cast<size_t>(f * np + p)] = std::clamp(q[2], 0.0f, 1.0f);
    }
  return out;
}

}  // namespace quadmotion::prepare
