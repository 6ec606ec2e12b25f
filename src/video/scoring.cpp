// Scoring tracked roles against the ground truth of a synthetic video (video.hpp: score_tracks).
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "quadmotion/video.hpp"

namespace quadmotion::video {

TrackingScore score_tracks(const Track2D& roles, const GroundTruth& truth, double tolerance_px,
                           double id_radius_px) {
  TrackingScore s;
  s.tolerance_px = tolerance_px;
  const int M = static_cast<int>(truth.markers.size());
  double err_sum = 0;
  int64_t err_n = 0;
  const int64_t F = std::min(roles.num_frames, truth.frames);
  for (int p = 0; p < roles.num_points(); ++p) {
    const int m = truth.role_marker(roles.points[p]);
    if (m < 0) continue;
    RoleScore rs;
    double rerr = 0;
    int64_t rn = 0;
    int last_id = -1;
    for (int64_t f = 0; f < F; ++f) {
      const bool present = roles.present(f, p);
      s.present += present;
      if (present) {
        // Identity: the marker nearest the output, if within id_radius_px.
        int id = -1;
        double best = id_radius_px;
        for (int k = 0; k < M; ++k) {
          const float* q = truth.pixel(f, k);
          if (std::isnan(q[0])) continue;
          const double d = std::hypot(q[0] - roles.at(f, p)[0], q[1] - roles.at(f, p)[1]);
          if (d < best) best = d, id = k;
        }
        if (id >= 0) {
          if (last_id >= 0 && id != last_id) ++rs.id_switches;
          if (id != m) ++s.wrong_frames;
          last_id = id;
        }
      }
      if (!truth.is_visible(f, m)) continue;
      ++rs.visible;
      if (!present) continue;
      const double d =
          std::hypot(truth.pixel(f, m)[0] - roles.at(f, p)[0], truth.pixel(f, m)[1] - roles.at(f, p)[1]);
      rerr += d, ++rn;
      if (d <= tolerance_px) ++rs.within;
    }
    rs.mean_error_px = rn ? rerr / rn : 0;
    err_sum += rerr, err_n += rn;
    s.visible += rs.visible, s.within += rs.within, s.id_switches += rs.id_switches;
    s.roles[roles.points[p]] = rs;
  }
  s.within_fraction = s.visible ? static_cast<double>(s.within) / s.visible : 0;
  s.mean_error_px = err_n ? err_sum / err_n : 0;
  return s;
}

std::string TrackingScore::to_json() const {
  nlohmann::json j;
  j["tolerance_px"] = tolerance_px;
  j["visible"] = visible, j["within"] = within, j["present"] = present;
  j["within_fraction"] = within_fraction;
  j["mean_error_px"] = mean_error_px;
  j["id_switches"] = id_switches;
  j["wrong_frames"] = wrong_frames;
  nlohmann::json r = nlohmann::json::object();
  for (const auto& [name, rs] : roles)
    r[name] = {{"visible", rs.visible},
               {"within", rs.within},
               {"mean_error_px", rs.mean_error_px},
               {"id_switches", rs.id_switches}};
  j["roles"] = r;
  return j.dump(2);
}

}  // namespace quadmotion::video
