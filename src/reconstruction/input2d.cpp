// 2D input for reconstruction and recognition: synthetic projections of database trials,
// keypoint tracks (DeepLabCut, generic 2D CSV) mapped to the five feature roles, and the
// centred F_2D10 rows the index is searched with.
#include "quadmotion/reconstruction/input2d.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "index_internal.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"
#include "quadmotion/reconstruction/multiview_index.hpp"
#include "util/json_parse.hpp"

namespace quadmotion::reconstruction {

namespace {

using Json = nlohmann::ordered_json;

// The five F_2D10 roles in point order.
constexpr std::array<Role, 5> kPointRoles = {Role::kHead, Role::kHoofLF, Role::kHoofRF, Role::kHoofLH,
                                             Role::kHoofRH};

std::string fmt_number(double v) {
  std::ostringstream ss;
  ss << v;
  return ss.str();
}

std::string join(const std::vector<std::string>& v, size_t max_items = 20) {
  std::string out;
  for (size_t i = 0; i < v.size() && i < max_items; ++i) out += (i ? ", " : "") + v[i];
  if (v.size() > max_items) out += ", ... (" + std::to_string(v.size()) + " in all)";
  return out;
}

KeypointMap builtin_horse_dlc() {
  // ../shared/data/horse-dlc/config.yaml body parts: nose (else poll) is the head, withers
  // the root, croup the heading marker, the hoof tips the hooves. Carpi, hocks and fetlocks
  // have no feature role.
  KeypointMap m;
  m.name = "horse-dlc";
  m.keypoints = {{"nose", Role::kHead},          {"poll", Role::kHead},
                 {"withers", Role::kRoot},       {"croup", Role::kHeading},
                 {"LF_hoof_tip", Role::kHoofLF}, {"RF_hoof_tip", Role::kHoofRF},
                 {"LH_hoof_tip", Role::kHoofLH}, {"RH_hoof_tip", Role::kHoofRH}};
  return m;
}

KeypointMap builtin_roles() {
  // The video tracker writes its DeepLabCut CSV with the role names as part names.
  KeypointMap m;
  m.name = "roles";
  for (Role r :
       {Role::kHead, Role::kRoot, Role::kHeading, Role::kHoofLF, Role::kHoofRF, Role::kHoofLH, Role::kHoofRH})
    m.keypoints.emplace_back(role_name(r), r);
  return m;
}

}  // namespace

bool SyntheticInputOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (!std::isfinite(view.azimuth) || !std::isfinite(view.elevation) || view.elevation < -90 ||
      view.elevation > 90)
    return fail("the view needs a finite azimuth and an elevation within [-90, 90]");
  if (fps < 0 || !std::isfinite(fps))
    return fail("fps must be 0 (own rate) or > 0, found " + fmt_number(fps));
  if (noise_mm < 0 || !std::isfinite(noise_mm))
    return fail("noise must be >= 0 mm, found " + fmt_number(noise_mm));
  if (!(drop_rate >= 0 && drop_rate < 1))
    return fail("the drop rate must lie in [0, 1), found " + fmt_number(drop_rate));
  if (first_frame < 0 || frames < 0) return fail("first_frame and frames must be >= 0");
  if (dlc.enabled && !dlc.IsValid(error)) return false;
  return true;
}

bool DlcNoiseOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = "DeepLabCut noise model: " + e;
    return false;
  };
  for (double v : {jitter_px, uncertain_jitter_px, wild_px})
    if (!(v >= 0) || !std::isfinite(v)) return fail("jitter and wild offsets must be finite and >= 0 px");
  if (!(swap_rate >= 0 && swap_rate < 1))
    return fail("the swap rate must lie in [0, 1), found " + fmt_number(swap_rate));
  if (!(swap_run >= 1) || !(dropout_run >= 1)) return fail("mean run lengths must be >= 1 frame");
  for (size_t k = 0; k < 7; ++k) {
    const double lo = k < 5 ? low_rate[k] : trunk_low_rate[k - 5];
    const double un = k < 5 ? uncertain_rate[k] : trunk_uncertain_rate[k - 5];
    if (!(lo >= 0 && lo < 1 && un >= lo && un < 1))
      return fail("rates need 0 <= low <= uncertain < 1, found " + fmt_number(lo) + " / " + fmt_number(un));
  }
  if (!(pixels_per_mm > 0) || !std::isfinite(pixels_per_mm)) return fail("pixels per mm must be > 0");
  if (!(min_distance_mm > 0) || !(distance_mm >= min_distance_mm) || !std::isfinite(distance_mm))
    return fail("need 0 < min distance <= distance");
  if (!(speed_mm_s >= 0) || !std::isfinite(speed_mm_s)) return fail("the speed must be >= 0 mm/s");
  return true;
}

namespace {

// A two-state Markov chain with stationary share `rate` of "on" frames and mean on-run
// `run` frames: P(on -> off) = 1 / run, P(off -> on) = rate / ((1 - rate) run).
class RunChain {
 public:
  RunChain(double rate, double run)
      : rate_(rate), off_(1.0 / run), on_(rate >= 1 ? 1 : rate / ((1 - rate) * run)) {}
  // Draws the next state from one uniform number (the first frame from the stationary share).
  bool next(double u) {
    state_ = first_ ? u < rate_ : (state_ ? u >= off_ : u < on_);
    first_ = false;
    return state_;
  }

 private:
  double rate_, off_, on_;
  bool state_ = false, first_ = true;
};

// The DeepLabCut-like model on the normalised five points `pts` (frames x 15) and trunk
// truth (frames x 2 x 3, may be empty): fills in.points, in.trunk, in.likelihood and
// in.trunk_likelihood (pixels, x right, y up). See DlcNoiseOptions.
// Over 80 lines: the geometry, dropout chains and swap runs draw from one generator in a fixed order
// (determinism per seed).
void apply_dlc_noise(const std::vector<float>& pts, const std::vector<float>& trunk3d,
                     const SyntheticInputOptions& options, Input2D& in) {
  const DlcNoiseOptions& d = options.dlc;
  const int64_t n = in.frames;
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const double kDeg = 3.14159265358979323846 / 180.0;
  // The camera in the horizontal plane of the animal at the middle frame: position c
  // (distance along the nominal view), the animal at x(t) = speed (t - t_mid) along +X.
  const double a0 = options.view.azimuth * kDeg, e0 = options.view.elevation * kDeg;
  const double cx = d.distance_mm * std::cos(a0), cy = d.distance_mm * std::sin(a0);
  const double height = d.distance_mm * std::tan(e0);
  const double t_mid = 0.5 * static_cast<double>(n - 1) / in.fps;
  // The far-side legs are the uncertain ones: the rates are given for a camera on the
  // animal's left (azimuth 0-180); on its right side the left and right hooves trade rates.
  std::array<double, 5> low = d.low_rate, unc = d.uncertain_rate;
  if (std::sin(a0) < -1e-9) {
    std::swap(low[1], low[2]), std::swap(low[3], low[4]);
    std::swap(unc[1], unc[2]), std::swap(unc[3], unc[4]);
  }
  std::vector<RunChain> lo_chain, mid_chain;
  for (int k = 0; k < 7; ++k) {
    const double l = k < 5 ? low[static_cast<size_t>(k)] : d.trunk_low_rate[static_cast<size_t>(k - 5)];
    const double u = k < 5 ? unc[static_cast<size_t>(k)] : d.trunk_uncertain_rate[static_cast<size_t>(k - 5)];
    lo_chain.emplace_back(l, d.dropout_run);
    // "Uncertain" among the frames that are not low: share (u - l) / (1 - l).
    mid_chain.emplace_back(l < 1 ? (u - l) / (1 - l) : 0, d.dropout_run);
  }
  RunChain swap_chain(d.swap_rate, d.swap_run);
  bool swapping = false;
  int swap_pair = 0;  // 0 fore (LF, RF), 1 hind (LH, RH)
  in.points.assign(static_cast<size_t>(n) * kDim2D, kMissing);
  in.likelihood.assign(static_cast<size_t>(n) * 5, 0.0f);
  const bool has_trunk = !trunk3d.empty();
  if (has_trunk) {
    in.trunk.assign(static_cast<size_t>(n) * kDimTrunk, kMissing);
    in.trunk_likelihood.assign(static_cast<size_t>(n) * 2, 0.0f);
  }
  for (int64_t f = 0; f < n; ++f) {
    const double t = static_cast<double>(f) / in.fps - t_mid;
    const double x = d.speed_mm_s * t;
    double dx = cx - x, dy = cy, dist_h = std::hypot(dx, dy);
    if (dist_h < d.min_distance_mm) {  // the horse does not walk through the camera
      const double s = d.min_distance_mm / std::max(dist_h, 1e-9);
      dx *= s, dy *= s, dist_h = d.min_distance_mm;
    }
    View v{std::atan2(dy, dx) / kDeg, std::atan2(height, dist_h) / kDeg};
    const double dist = std::hypot(dist_h, height);
    const double ppm = d.pixels_per_mm * std::hypot(d.distance_mm, height) / dist;
    const ViewBasis b = view_basis(v);
    // Random numbers in a fixed order per frame, whatever the data.
    const bool swap_on = swap_chain.next(uniform(rng));
    const double pair_u = uniform(rng);
    if (swap_on && !swapping) swap_pair = pair_u < 0.5 ? 0 : 1;
    swapping = swap_on;
    std::array<std::array<double, 2>, 7> xy{};
    std::array<bool, 7> have{};
    for (int k = 0; k < 7; ++k) {
      const float* P = nullptr;
      if (k < 5)
        P = pts.data() + f * features::kFeatureDim + k * 3;
      else if (has_trunk)
        P = trunk3d.data() + (f * 2 + (k - 5)) * 3;
      have[static_cast<size_t>(k)] = P && !std::isnan(P[0]);
      if (!have[static_cast<size_t>(k)]) continue;
      xy[static_cast<size_t>(k)] = {ppm * (b.right[0] * P[0] + b.right[1] * P[1] + b.right[2] * P[2]),
                                    ppm * (b.up[0] * P[0] + b.up[1] * P[1] + b.up[2] * P[2])};
    }
    if (swapping) {
      const size_t a = swap_pair == 0 ? 1 : 3;
      std::swap(xy[a], xy[a + 1]);
      std::swap(have[a], have[a + 1]);
    }
    for (int k = 0; k < 7; ++k) {
      const double u_lo = uniform(rng), u_mid = uniform(rng), u_lk = uniform(rng), u_kind = uniform(rng);
      const double g1 = gauss(rng), g2 = gauss(rng), w1 = gauss(rng), w2 = gauss(rng);
      const bool is_low = lo_chain[static_cast<size_t>(k)].next(u_lo);
      const bool is_mid = mid_chain[static_cast<size_t>(k)].next(u_mid);
      if (!have[static_cast<size_t>(k)]) continue;
      std::array<double, 2> p = xy[static_cast<size_t>(k)];
      double lk;
      if (is_low) {
        // A low-likelihood prediction: the other leg's point of the pair (a hoof), else wild.
        const int other = k >= 1 && k <= 4 ? (k % 2 == 1 ? k + 1 : k - 1) : -1;
        if (other >= 0 && have[static_cast<size_t>(other)] && u_kind < 0.5) {
          p = xy[static_cast<size_t>(other)];
          p[0] += d.uncertain_jitter_px * g1, p[1] += d.uncertain_jitter_px * g2;
        } else {
          p[0] += d.wild_px * w1 / 2, p[1] += d.wild_px * w2 / 2;
        }
        lk = 0.5 * u_lk;
      } else if (is_mid) {
        p[0] += d.uncertain_jitter_px * g1, p[1] += d.uncertain_jitter_px * g2;
        lk = 0.5 + 0.4 * u_lk;
      } else {
        p[0] += d.jitter_px * g1, p[1] += d.jitter_px * g2;
        lk = 0.9 + 0.0999 * u_lk;
      }
      if (k < 5) {
        in.points[static_cast<size_t>(f * kDim2D + k * 2)] = static_cast<float>(p[0]);
        in.points[static_cast<size_t>(f * kDim2D + k * 2 + 1)] = static_cast<float>(p[1]);
        in.likelihood[static_cast<size_t>(f * 5 + k)] = static_cast<float>(lk);
      } else {
        in.trunk[static_cast<size_t>(f * kDimTrunk + (k - 5) * 2)] = static_cast<float>(p[0]);
        in.trunk[static_cast<size_t>(f * kDimTrunk + (k - 5) * 2 + 1)] = static_cast<float>(p[1]);
        in.trunk_likelihood[static_cast<size_t>(f * 2 + (k - 5))] = static_cast<float>(lk);
      }
    }
  }
}

}  // namespace

// Over 80 lines: resampling, projection, truth and the two noise models fill one Input2D in frame order.
Input2D synthetic_input(const Motion& motion, const MarkerSet& markerset,
                        const SyntheticInputOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: synthetic 2D input: " + error);
  std::optional<Motion> resampled;
  if (options.fps > 0 && std::abs(options.fps - motion.fps) > 1e-9) {
    prepare::ResampleOptions ro;
    ro.target_fps = options.fps;
    resampled = prepare::resample(motion, ro);
  }
  std::optional<Motion> cut;
  if (options.first_frame > 0 || options.frames > 0) {
    const Motion& full = resampled ? *resampled : motion;
    if (options.first_frame >= full.num_frames)
      throw InvalidArgument("quadmotion: synthetic 2D input: first frame " +
                            std::to_string(options.first_frame) + " is past the trial's " +
                            std::to_string(full.num_frames) + " frames");
    const int64_t count = options.frames > 0 ? std::min(options.frames, full.num_frames - options.first_frame)
                                             : full.num_frames - options.first_frame;
    cut = Motion(count, full.markers, full.fps);
    cut->meta = full.meta;
    std::copy_n(full.xyz.begin() + options.first_frame * full.stride(), count * full.stride(),
                cut->xyz.begin());
  }
  const Motion& m = cut ? *cut : resampled ? *resampled : motion;
  const RoleIndices roles = resolve_roles(markerset, m);
  const std::vector<float> pts = features::normalised_points(m, roles);
  Input2D in;
  in.source = "trial " + (motion.meta.name.empty() ? std::string("motion") : motion.meta.name) + " @ az " +
              fmt_number(options.view.azimuth) + " el " + fmt_number(options.view.elevation);
  in.fps = m.fps;
  in.frames = m.num_frames;
  in.units = "mm";
  in.true_view = options.view;
  if (options.dlc.enabled) {
    in.source += " (DeepLabCut noise model)";
    in.units = "normalised";  // pixels of unknown scale
    for (const auto& [name, role] : markerset.markers) in.truth_markers.push_back(name);
    in.truth = normalised_pose(m, markerset);
    std::vector<float> trunk3d;
    int root = -1, heading = -1;
    for (size_t i = 0; i < markerset.markers.size(); ++i) {
      if (markerset.markers[i].second == Role::kRoot) root = static_cast<int>(i);
      if (markerset.markers[i].second == Role::kHeading) heading = static_cast<int>(i);
    }
    const int nm = static_cast<int>(markerset.markers.size());
    if (options.trunk && root >= 0 && heading >= 0 &&
        in.truth.size() == static_cast<size_t>(in.frames * nm * 3)) {
      trunk3d.assign(static_cast<size_t>(in.frames) * 6, kMissing);
      for (int64_t f = 0; f < in.frames; ++f)
        for (int k = 0; k < 2; ++k)
          std::copy_n(in.truth.data() + (f * nm + (k == 0 ? root : heading)) * 3, 3,
                      trunk3d.data() + (f * 2 + k) * 3);
    }
    apply_dlc_noise(pts, trunk3d, options, in);
    return in;
  }
  in.points.assign(static_cast<size_t>(in.frames) * kDim2D, kMissing);
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const ViewBasis b = view_basis(options.view);
  int64_t invalid = 0;
  for (int64_t f = 0; f < in.frames; ++f) {
    const float* p = pts.data() + f * features::kFeatureDim;
    if (std::isnan(p[0])) {
      ++invalid;
      continue;
    }
    float* out = in.points.data() + f * kDim2D;
    for (int k = 0; k < 5; ++k) {
      const double X = p[k * 3], Y = p[k * 3 + 1], Z = p[k * 3 + 2];
      double x = b.right[0] * X + b.right[1] * Y + b.right[2] * Z;
      double y = b.up[0] * X + b.up[1] * Y + b.up[2] * Z;
      // Draw the random numbers whatever the options, so a seed gives the same noise with
      // and without dropping.
      const double nx = gauss(rng), ny = gauss(rng), u = uniform(rng);
      x += options.noise_mm * nx;
      y += options.noise_mm * ny;
      if (u < options.drop_rate) continue;
      out[k * 2] = static_cast<float>(x);
      out[k * 2 + 1] = static_cast<float>(y);
    }
  }
  if (invalid > 0)
    in.warnings.push_back(std::to_string(invalid) + " of " + std::to_string(in.frames) +
                          " frames lack the feature markers (no 2D points)");
  for (const auto& [name, role] : markerset.markers) in.truth_markers.push_back(name);
  in.truth = normalised_pose(m, markerset);
  // The trunk points (root, heading) from the normalised truth, with the same noise model
  // and their own random stream, so the five points do not change when they are added.
  if (options.trunk) {
    int root = -1, heading = -1;
    for (size_t i = 0; i < markerset.markers.size(); ++i) {
      if (markerset.markers[i].second == Role::kRoot) root = static_cast<int>(i);
      if (markerset.markers[i].second == Role::kHeading) heading = static_cast<int>(i);
    }
    const int nm = static_cast<int>(markerset.markers.size());
    if (root >= 0 && heading >= 0 && in.truth.size() == static_cast<size_t>(in.frames * nm * 3)) {
      in.trunk.assign(static_cast<size_t>(in.frames) * kDimTrunk, kMissing);
      std::mt19937_64 trng(options.seed ^ 0x9e3779b97f4a7c15ULL);
      for (int64_t f = 0; f < in.frames; ++f) {
        const bool frame_ok = !std::isnan(pts[static_cast<size_t>(f * features::kFeatureDim)]);
        for (int k = 0; k < 2; ++k) {
          const float* P = in.truth.data() + (f * nm + (k == 0 ? root : heading)) * 3;
          const double nx = gauss(trng), ny = gauss(trng), u = uniform(trng);
          if (!frame_ok || std::isnan(P[0]) || u < options.drop_rate) continue;
          const double x = b.right[0] * P[0] + b.right[1] * P[1] + b.right[2] * P[2] + options.noise_mm * nx;
          const double y = b.up[0] * P[0] + b.up[1] * P[1] + b.up[2] * P[2] + options.noise_mm * ny;
          in.trunk[static_cast<size_t>(f * kDimTrunk + k * 2)] = static_cast<float>(x);
          in.trunk[static_cast<size_t>(f * kDimTrunk + k * 2 + 1)] = static_cast<float>(y);
        }
      }
    }
  }
  return in;
}

KeypointMap KeypointMap::from_json(const std::string& text, const std::string& source) {
  Json j = util::parse_json<Json>(text, source, "invalid JSON");
  if (!j.is_object())
    throw FormatError(source, "/", std::string("expected an object, found ") + j.type_name());
  KeypointMap m;
  if (j.contains("name")) {
    if (!j["name"].is_string())
      throw FormatError(source, "/name", std::string("expected a string, found ") + j["name"].type_name());
    m.name = j["name"].get<std::string>();
  } else {
    m.name = std::filesystem::path(source).stem().string();
  }
  if (!j.contains("roles"))
    throw FormatError(source, "/roles", "missing (expected an object keypoint -> role)");
  const auto& r = j["roles"];
  if (!r.is_object() || r.empty())
    throw FormatError(source, "/roles", "expected a non-empty object keypoint -> role, found " + r.dump());
  for (auto it = r.begin(); it != r.end(); ++it) {
    if (!it.value().is_string())
      throw FormatError(source, "/roles/" + it.key(),
                        std::string("expected a role name, found ") + it.value().dump());
    const std::string role = it.value().get<std::string>();
    if (role.empty() || role == "other") continue;
    Role parsed;
    try {
      parsed = parse_role(role);
    } catch (const Error&) {
      throw FormatError(
          source, "/roles/" + it.key(),
          "expected head, root, heading, hoof_lf, hoof_rf, hoof_lh or hoof_rh, found \"" + role + "\"");
    }
    m.keypoints.emplace_back(it.key(), parsed);
  }
  if (m.keypoints.empty()) throw FormatError(source, "/roles", "no keypoint has a role");
  return m;
}

KeypointMap KeypointMap::load(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidArgument("quadmotion: keypoint map: cannot open '" + path.string() + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  return from_json(ss.str(), path.string());
}

KeypointMap resolve_keypoint_map(const std::string& name_or_path) {
  if (name_or_path == "horse-dlc") return builtin_horse_dlc();
  if (name_or_path == "roles") return builtin_roles();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(name_or_path, ec))
    throw InvalidArgument("quadmotion: keypoint map '" + name_or_path +
                          "' is neither a built-in (horse-dlc, roles) nor a JSON file");
  return KeypointMap::load(name_or_path);
}

// Over 80 lines: role lookup, camera model and per-frame point checks in one pass over the track.
Input2D input_from_track(const Track2D& track, const KeypointMap& map, const CameraModel& camera,
                         int min_points) {
  if (min_points < 1 || min_points > 5)
    throw InvalidArgument("quadmotion: 2D input: min_points must lie in 1..5, found " +
                          std::to_string(min_points));
  if (camera.kind == CameraModel::Kind::kPinhole) {
    std::string error;
    if (!camera.intrinsics.IsValid(&error)) throw InvalidArgument("quadmotion: 2D input: camera: " + error);
  } else if (!(camera.pixels_per_mm > 0) || !std::isfinite(camera.pixels_per_mm)) {
    throw InvalidArgument("quadmotion: 2D input: pixels per mm must be > 0, found " +
                          fmt_number(camera.pixels_per_mm));
  }
  const std::string source = track.meta.source.empty() ? track.meta.name : track.meta.source;
  // Per F_2D10 point, then per trunk point (root, heading), the track's points for that
  // role in the map's priority order.
  std::array<std::vector<int>, 7> candidates;
  constexpr std::array<Role, 2> kTrunkRoles = {Role::kRoot, Role::kHeading};
  int matched = 0;
  for (const auto& [name, role] : map.keypoints) {
    const int p = track.point_index(name);
    if (p < 0) continue;
    ++matched;
    for (int k = 0; k < 5; ++k)
      if (kPointRoles[static_cast<size_t>(k)] == role) candidates[static_cast<size_t>(k)].push_back(p);
    for (int k = 0; k < 2; ++k)
      if (kTrunkRoles[static_cast<size_t>(k)] == role) candidates[static_cast<size_t>(5 + k)].push_back(p);
  }
  if (matched == 0) {
    std::vector<std::string> names;
    for (const auto& kp : map.keypoints) names.push_back(kp.first);
    throw InvalidArgument("quadmotion: 2D input '" + source + "': no keypoint name matches the map '" +
                          map.name + "' (the file has " + join(track.points) + "; the map names " +
                          join(names) + ")");
  }
  Input2D in;
  in.source = source;
  in.fps = track.fps > 0 ? track.fps : 30.0;
  if (!(track.fps > 0)) in.warnings.push_back("the 2D input has no frame rate; 30 fps assumed");
  in.frames = track.num_frames;
  in.units = camera.kind == CameraModel::Kind::kPinhole ? "normalised" : "mm";
  in.points.assign(static_cast<size_t>(in.frames) * kDim2D, kMissing);
  for (int k = 0; k < 5; ++k)
    if (candidates[static_cast<size_t>(k)].empty())
      in.warnings.push_back("no keypoint of the file maps to " +
                            role_name(kPointRoles[static_cast<size_t>(k)]) +
                            " (that point is missing in every frame)");
  const bool has_trunk = !candidates[5].empty() || !candidates[6].empty();
  if (has_trunk) in.trunk.assign(static_cast<size_t>(in.frames) * kDimTrunk, kMissing);
  const bool has_lk = track.likelihood.size() == static_cast<size_t>(track.num_frames * track.num_points());
  if (has_lk) {
    in.likelihood.assign(static_cast<size_t>(in.frames) * 5, 0.0f);
    if (has_trunk) in.trunk_likelihood.assign(static_cast<size_t>(in.frames) * 2, 0.0f);
  }
  // The first present point of a role's candidates, in input units, and its likelihood
  // (into *lk when the track has them); false when none is.
  auto point_of = [&](int64_t f, const std::vector<int>& cands, float* xy, float* lk) {
    for (int p : cands) {
      if (!track.present(f, p)) continue;
      const float* uv = track.at(f, p);
      if (!std::isfinite(uv[0]) || !std::isfinite(uv[1])) continue;
      if (has_lk && lk) {
        const float l = track.likelihood[static_cast<size_t>(f * track.num_points() + p)];
        *lk = std::isfinite(l) ? l : 0.0f;
      }
      if (camera.kind == CameraModel::Kind::kPinhole) {
        const auto n = camera.intrinsics.normalise(uv[0], uv[1]);
        xy[0] = static_cast<float>(n[0]);
        xy[1] = static_cast<float>(-n[1]);  // camera y is down; the input's y is up
      } else {
        xy[0] = static_cast<float>(uv[0] / camera.pixels_per_mm);
        xy[1] = static_cast<float>(-uv[1] / camera.pixels_per_mm);
      }
      return true;
    }
    return false;
  };
  int64_t too_few = 0;
  for (int64_t f = 0; f < in.frames; ++f) {
    float* out = in.points.data() + f * kDim2D;
    int present = 0;
    for (int k = 0; k < 5; ++k)
      if (point_of(f, candidates[static_cast<size_t>(k)], out + k * 2,
                   has_lk ? in.likelihood.data() + f * 5 + k : nullptr))
        ++present;
    if (has_trunk)
      for (int k = 0; k < 2; ++k)
        point_of(f, candidates[static_cast<size_t>(5 + k)], in.trunk.data() + f * kDimTrunk + k * 2,
                 has_lk ? in.trunk_likelihood.data() + f * 2 + k : nullptr);
    if (present < min_points) {
      std::fill(out, out + kDim2D, kMissing);
      if (has_trunk)
        std::fill(in.trunk.data() + f * kDimTrunk, in.trunk.data() + (f + 1) * kDimTrunk, kMissing);
      if (++too_few <= 20)
        in.warnings.push_back("frame " + std::to_string(f) + ": " + std::to_string(present) +
                              " of 5 points, not reconstructed");
    }
  }
  if (too_few > 20)
    in.warnings.push_back("... " + std::to_string(too_few - 20) + " more frames with fewer than " +
                          std::to_string(min_points) + " points (" + std::to_string(too_few) + " in all)");
  return in;
}

features::FeatureMatrix features_2d(const Input2D& input, double scale) {
  if (!(scale > 0) || !std::isfinite(scale))
    throw InvalidArgument("quadmotion: 2D features: the scale must be > 0, found " + fmt_number(scale));
  if (input.points.size() != static_cast<size_t>(input.frames) * kDim2D)
    throw InvalidArgument("quadmotion: 2D features: the input has " + std::to_string(input.points.size()) +
                          " values for " + std::to_string(input.frames) + " frames of 10");
  features::FeatureMatrix fm;
  fm.layout = detail::layout_2d();
  fm.fps = input.fps;
  fm.frames = input.frames;
  fm.values.assign(input.points.size(), kMissing);
  fm.valid.assign(static_cast<size_t>(input.frames), 0);
  for (int64_t f = 0; f < input.frames; ++f) {
    const float* p = input.frame(f);
    bool ok = true;
    double cx = 0, cy = 0;
    for (int k = 0; k < 5; ++k) {
      ok = ok && std::isfinite(p[k * 2]) && std::isfinite(p[k * 2 + 1]);
      cx += p[k * 2];
      cy += p[k * 2 + 1];
    }
    if (!ok) continue;
    cx /= 5.0;
    cy /= 5.0;
    float* out = fm.values.data() + f * kDim2D;
    for (int k = 0; k < 5; ++k) {
      out[k * 2] = static_cast<float>((p[k * 2] - cx) * scale);
      out[k * 2 + 1] = static_cast<float>((p[k * 2 + 1] - cy) * scale);
    }
    fm.valid[static_cast<size_t>(f)] = 1;
  }
  return fm;
}

}  // namespace quadmotion::reconstruction

namespace quadmotion::reconstruction {

namespace {
double f2d_size(const float* row) {
  double s = 0;
  for (int d = 0; d < kDim2D; ++d) s += static_cast<double>(row[d]) * row[d];
  return std::sqrt(s / 5.0);
}
}  // namespace

double estimate_scale(const MultiViewIndex& mv, const Input2D& input, int iterations,
                      const index::RowRanges* excluded) {
  const IndexNeighbours source(mv.index());
  return estimate_scale(mv.prior(), source, input, iterations, excluded);
}

double estimate_scale(const MultiViewPrior& mv, const NeighbourSource& source, const Input2D& input,
                      int iterations, const index::RowRanges* excluded) {
  return estimate_scale_candidates(mv, source, input, iterations, excluded).scale;
}

bool ScaleEstimate::ambiguous(double spread) const {
  for (const ScaleCandidate& c : candidates)
    if (std::abs(c.scale / scale - 1.0) > spread) return true;
  return false;
}

std::string scale_ambiguity_warning(const Input2D& input, const ScaleEstimate& estimate) {
  std::ostringstream o;
  o.precision(4);
  o << "2D input '" << input.source << "': its scale is ambiguous: ";
  for (size_t i = 0; i < estimate.candidates.size(); ++i)
    o << (i == 0 ? "" : ", ") << estimate.candidates[i].scale << " (residual "
      << estimate.candidates[i].criterion << ")";
  o << " mm per unit fit about as well (one view fixes the size only up to the sizes of the database's "
       "animals "
       "and the fit's noise); used "
    << estimate.scale << "; give --scale or --camera-file for an absolute size";
  return o.str();
}

ScaleEstimate estimate_scale_candidates(const MultiViewIndex& mv, const Input2D& input, int iterations,
                                        const index::RowRanges* excluded) {
  const IndexNeighbours source(mv.index());
  return estimate_scale_candidates(mv.prior(), source, input, iterations, excluded);
}

// Over 80 lines: the size ratio, its median refinement and the residual search share one frame sample.
ScaleEstimate estimate_scale_candidates(const MultiViewPrior& mv, const NeighbourSource& source,
                                        const Input2D& input, int iterations,
                                        const index::RowRanges* excluded) {
  const features::FeatureMatrix fm = features_2d(input, 1.0);
  std::vector<int64_t> frames;
  for (int64_t f = 0; f < fm.frames; ++f)
    if (fm.valid[static_cast<size_t>(f)] && f2d_size(fm.row(f)) > 0) frames.push_back(f);
  if (frames.empty())
    throw InvalidArgument("quadmotion: 2D input '" + input.source +
                          "': no frame has all five points, so its scale cannot be estimated (give it)");
  if (mv.size() == 0) throw InvalidArgument("quadmotion: estimate scale: the index is empty");
  // Mean sizes: a sample of the entries (every n-th) against every complete input frame.
  double db = 0, in = 0;
  int64_t n = 0;
  const int64_t step = std::max<int64_t>(1, mv.size() / 20000);
  for (int64_t r = 0; r < mv.size(); r += step, ++n) db += f2d_size(mv.entry(r).data());
  db /= static_cast<double>(n);
  for (int64_t f : frames) in += f2d_size(fm.row(f));
  in /= static_cast<double>(frames.size());
  double scale = db / in;
  // At most 100 frames, evenly spread, for the refinement.
  std::vector<int64_t> sample;
  const size_t every = std::max<size_t>(1, frames.size() / 100);
  for (size_t i = 0; i < frames.size(); i += every) sample.push_back(frames[i]);
  // The sample's queries at each of `scales`, one batch for the source (scale-major).
  auto search = [&](const std::vector<double>& scales) {
    std::vector<float> q(scales.size() * sample.size() * kDim2D);
    size_t at = 0;
    for (double s : scales)
      for (int64_t f : sample)
        for (int d = 0; d < kDim2D; ++d) q[at++] = static_cast<float>(fm.row(f)[d] * s);
    return source.knn_batch(q.data(), static_cast<int64_t>(scales.size() * sample.size()), 1, excluded);
  };
  for (int it = 0; it < iterations; ++it) {
    std::vector<double> ratios;
    const std::vector<std::vector<index::Neighbour>> nn = search({scale});
    for (size_t i = 0; i < sample.size(); ++i) {
      if (nn[i].empty()) continue;
      ratios.push_back(f2d_size(mv.entry(nn[i][0].row).data()) / f2d_size(fm.row(sample[i])));
    }
    if (ratios.empty()) break;
    std::nth_element(ratios.begin(), ratios.begin() + static_cast<std::ptrdiff_t>(ratios.size() / 2),
                     ratios.end());
    scale = ratios[ratios.size() / 2];
  }
  // The size ratio has a fixed point below the truth for side views: a scaled-down side view
  // finds a smaller-looking entry (a more frontal view), whose size ratio is then about 1
  // (VHDC M2 at azimuth 90 against M1: 0.91). The scale that makes the input's shape most
  // like an entry does not: minimise the median over the sample of the relative residual
  // |nearest entry - s q| / (s |q|) over s in [0.7, 1.5] x the start, a coarse grid (3%
  // steps) and then a fine one (0.5%) around its best (VHDC M2 against M1: within 2.5%).
  if (iterations > 0 && !sample.empty()) {
    // The criterion at every scale of `scales`: all their searches in one batch (the source
    // spreads it over the cores or its shards; the answer does not depend on how).
    auto criteria = [&](const std::vector<double>& scales) {
      const std::vector<std::vector<index::Neighbour>> nn = search(scales);
      std::vector<double> out(scales.size()), rel;
      for (size_t i = 0; i < scales.size(); ++i) {
        rel.clear();
        for (size_t j = 0; j < sample.size(); ++j) {
          const double size = f2d_size(fm.row(sample[j])) * scales[i];
          const std::vector<index::Neighbour>& a = nn[i * sample.size() + j];
          if (!a.empty() && size > 0) rel.push_back(a[0].distance / size);
        }
        if (rel.empty()) {
          out[i] = std::numeric_limits<double>::infinity();
          continue;
        }
        std::nth_element(rel.begin(), rel.begin() + static_cast<std::ptrdiff_t>(rel.size() / 2), rel.end());
        out[i] = rel[rel.size() / 2];
      }
      return out;
    };
    auto best_of = [&](const std::vector<double>& scales, double* best, double* best_c) {
      const std::vector<double> c = criteria(scales);
      for (size_t i = 0; i < scales.size(); ++i)
        if (c[i] < *best_c) {
          *best_c = c[i];
          *best = scales[i];
        }
    };
    const double start = scale;
    std::vector<double> coarse;
    for (double m = 0.7; m <= 1.5 + 1e-9; m *= 1.03) coarse.push_back(start * m);
    // The start is searched first, so that it wins a tie.
    std::vector<double> searched = {start};
    searched.insert(searched.end(), coarse.begin(), coarse.end());
    const std::vector<double> c = criteria(searched);
    const size_t arg = static_cast<size_t>(std::min_element(c.begin(), c.end()) - c.begin());
    // The coarse grid's local minima: each database animal of another size makes its own
    // basin, so one input can fit two of them about equally (docs/reconstruction.md).
    std::vector<size_t> minima = {arg};
    for (size_t i = 1; i < searched.size(); ++i) {
      const bool lower_left = i == 1 || c[i] < c[i - 1];
      const bool lower_right = i + 1 == searched.size() || c[i] < c[i + 1];
      if (i != arg && lower_left && lower_right && c[i] <= kScaleAmbiguity * c[arg]) minima.push_back(i);
    }
    ScaleEstimate out;
    for (size_t i : minima) {
      double best = searched[i], best_c = c[i];
      std::vector<double> fine;
      for (double m = 0.975; m <= 1.025 + 1e-9; m += 0.005) fine.push_back(searched[i] * m);
      best_of(fine, &best, &best_c);
      out.candidates.push_back({best, best_c});
    }
    // The coarse grid's best stays first (the chosen scale); the others by their criterion.
    std::sort(out.candidates.begin() + 1, out.candidates.end(),
              [](const ScaleCandidate& a, const ScaleCandidate& b) { return a.criterion < b.criterion; });
    out.scale = out.candidates.front().scale;
    return out;
  }
  return {scale, {{scale, std::numeric_limits<double>::quiet_NaN()}}};
}

}  // namespace quadmotion::reconstruction
