// Pose normalisation and the 3D feature sets pos / vel / acc (F_M15, F_M15vel, F_M15acc)
// and posvel (pos and scaled vel side by side).
#include "quadmotion/features.hpp"

#include <algorithm>
#include <cmath>

#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"

namespace quadmotion::features {

std::string feature_set_name(FeatureSet set) {
  switch (set) {
    case FeatureSet::kPos:
      return "pos";
    case FeatureSet::kVel:
      return "vel";
    case FeatureSet::kAcc:
      return "acc";
    case FeatureSet::kPosVel:
      return "posvel";
  }
  return "pos";
}

FeatureSet parse_feature_set(const std::string& name) {
  if (name == "pos" || name == "M15") return FeatureSet::kPos;
  if (name == "vel" || name == "M15vel") return FeatureSet::kVel;
  if (name == "acc" || name == "M15acc") return FeatureSet::kAcc;
  if (name == "posvel") return FeatureSet::kPosVel;
  throw InvalidArgument("quadmotion: feature set: expected pos, vel, acc or posvel, found '" + name + "'");
}

std::vector<FeatureSet> parse_feature_sets(const std::string& list) {
  std::vector<FeatureSet> sets;
  size_t at = 0;
  while (at <= list.size()) {
    const size_t comma = list.find(',', at);
    const std::string item = list.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    sets.push_back(parse_feature_set(item));
    if (comma == std::string::npos) break;
    at = comma + 1;
  }
  return sets;
}

std::string join_feature_sets(std::span<const FeatureSet> sets) {
  std::string out;
  for (FeatureSet s : sets) out += (out.empty() ? "" : ",") + feature_set_name(s);
  return out;
}

int feature_dim(FeatureSet set) { return set == FeatureSet::kPosVel ? 2 * kFeatureDim : kFeatureDim; }

FeatureLayout feature_layout(FeatureSet set) {
  FeatureLayout layout;
  layout.set = set;
  layout.dim = feature_dim(set);
  static const char* kPoints[kNumPoints] = {"head", "lf", "rf", "lh", "rh"};
  static const char* kAxes[3] = {"x", "y", "z"};
  for (const char* p : kPoints)
    for (const char* a : kAxes) layout.names.push_back(std::string(p) + "_" + a);
  if (set == FeatureSet::kPosVel)
    for (const char* p : kPoints)
      for (const char* a : kAxes) layout.names.push_back(std::string(p) + "_v" + a);
  // posvel: both halves in mm (the velocities times kPosVelSeconds, recorded as their scale).
  layout.unit = set == FeatureSet::kPos || set == FeatureSet::kPosVel ? "mm"
                : set == FeatureSet::kVel                             ? "mm/s"
                                                                      : "mm/s^2";
  layout.scale.assign(static_cast<size_t>(layout.dim), 1.0f);
  if (set == FeatureSet::kPosVel)
    std::fill(layout.scale.begin() + kFeatureDim, layout.scale.end(), static_cast<float>(kPosVelSeconds));
  layout.spread.assign(static_cast<size_t>(layout.dim), 0.0f);
  return layout;
}

int64_t FeatureMatrix::num_valid() const {
  int64_t n = 0;
  for (uint8_t v : valid) n += v != 0;
  return n;
}

std::vector<float> normalised_points(const Motion& motion, const RoleIndices& roles) {
  const int64_t frames = motion.num_frames;
  std::vector<float> out(static_cast<size_t>(frames) * kFeatureDim, kMissing);
  if (roles.root < 0 || roles.heading < 0 || roles.head.empty())
    throw InvalidArgument("quadmotion: features: the marker set needs root, heading and head markers");
  for (int m : roles.hooves)
    if (m < 0) throw InvalidArgument("quadmotion: features: the marker set needs all four hooves");
  for (int64_t f = 0; f < frames; ++f) {
    const float* root = motion.at(f, roles.root);
    const float* heading = motion.at(f, roles.heading);
    if (std::isnan(root[0]) || std::isnan(heading[0])) continue;
    // The five raw points: head (mean of the head markers), then the hooves.
    double pts[kNumPoints][3];
    bool ok = true;
    for (int a = 0; a < 3; ++a) pts[0][a] = 0.0;
    for (int m : roles.head) {
      const float* p = motion.at(f, m);
      if (std::isnan(p[0])) ok = false;
      for (int a = 0; a < 3; ++a) pts[0][a] += p[a];
    }
    for (int a = 0; a < 3; ++a) pts[0][a] /= static_cast<double>(roles.head.size());
    for (int h = 0; h < 4; ++h) {
      const float* p = motion.at(f, roles.hooves[static_cast<size_t>(h)]);
      if (std::isnan(p[0])) ok = false;
      for (int a = 0; a < 3; ++a) pts[h + 1][a] = p[a];
    }
    if (!ok) continue;
    // Rotation about Z taking the horizontal root -> heading direction (dx, dy) to -X:
    // R = [[c, -s], [s, c]] with c = -dx / L, s = dy / L gives R (dx, dy) = (-L, 0).
    const double dx = static_cast<double>(heading[0]) - root[0];
    const double dy = static_cast<double>(heading[1]) - root[1];
    const double len = std::hypot(dx, dy);
    if (!(len > 1e-6)) continue;
    const double c = -dx / len, s = dy / len;
    float* row = out.data() + f * kFeatureDim;
    for (int p = 0; p < kNumPoints; ++p) {
      const double vx = pts[p][0] - root[0], vy = pts[p][1] - root[1], vz = pts[p][2] - root[2];
      row[p * 3 + 0] = static_cast<float>(c * vx - s * vy);
      row[p * 3 + 1] = static_cast<float>(s * vx + c * vy);
      row[p * 3 + 2] = static_cast<float>(vz);
    }
  }
  return out;
}

FeatureMatrix compute_features(const Motion& motion, const RoleIndices& roles, FeatureSet set) {
  if (!(motion.fps > 0.0))
    throw InvalidArgument("quadmotion: features: motion '" + motion.meta.name + "' has no frame rate");
  FeatureMatrix fm;
  fm.layout = feature_layout(set);
  fm.fps = motion.fps;
  fm.frames = motion.num_frames;
  std::vector<float> pos = normalised_points(motion, roles);
  const int64_t n = motion.num_frames;
  std::vector<uint8_t> ok(static_cast<size_t>(n));
  for (int64_t f = 0; f < n; ++f)
    ok[static_cast<size_t>(f)] = !std::isnan(pos[static_cast<size_t>(f * kFeatureDim)]);
  auto valid = [&](int64_t f) { return f >= 0 && f < n && ok[static_cast<size_t>(f)]; };
  auto P = [&](int64_t f, int d) {
    return static_cast<double>(pos[static_cast<size_t>(f * kFeatureDim + d)]);
  };
  fm.valid.assign(static_cast<size_t>(n), 0);
  if (set == FeatureSet::kPosVel) {
    // A frame has posvel features where it has velocities (which implies positions).
    const FeatureMatrix vel = compute_features(motion, roles, FeatureSet::kVel);
    const int dim = fm.dim();
    fm.values.assign(static_cast<size_t>(n) * dim, kMissing);
    for (int64_t f = 0; f < n; ++f) {
      if (!vel.valid[static_cast<size_t>(f)]) continue;
      float* row = fm.values.data() + f * dim;
      for (int d = 0; d < kFeatureDim; ++d) {
        row[d] = pos[static_cast<size_t>(f * kFeatureDim + d)];
        row[kFeatureDim + d] = static_cast<float>(vel.row(f)[d] * kPosVelSeconds);
      }
      fm.valid[static_cast<size_t>(f)] = 1;
    }
    return fm;
  }
  if (set == FeatureSet::kPos) {
    fm.values = std::move(pos);
    fm.valid = std::move(ok);
    return fm;
  }
  fm.values.assign(static_cast<size_t>(n) * kFeatureDim, kMissing);
  const double fps = motion.fps;
  for (int64_t f = 0; f < n; ++f) {
    if (!valid(f)) continue;
    float* row = fm.values.data() + f * kFeatureDim;
    if (set == FeatureSet::kVel) {
      int64_t a, b;  // difference P[b] - P[a] over (b - a) frames
      if (valid(f - 1) && valid(f + 1)) {
        a = f - 1, b = f + 1;
      } else if (valid(f + 1)) {
        a = f, b = f + 1;
      } else if (valid(f - 1)) {
        a = f - 1, b = f;
      } else {
        continue;
      }
      const double scale = fps / static_cast<double>(b - a);
      for (int d = 0; d < kFeatureDim; ++d) row[d] = static_cast<float>((P(b, d) - P(a, d)) * scale);
    } else {
      int64_t c;  // centre of the second difference
      if (valid(f - 1) && valid(f + 1)) {
        c = f;
      } else if (valid(f + 1) && valid(f + 2)) {
        c = f + 1;
      } else if (valid(f - 1) && valid(f - 2)) {
        c = f - 1;
      } else {
        continue;
      }
      const double scale = fps * fps;
      for (int d = 0; d < kFeatureDim; ++d)
        row[d] = static_cast<float>((P(c + 1, d) - 2.0 * P(c, d) + P(c - 1, d)) * scale);
    }
    fm.valid[static_cast<size_t>(f)] = 1;
  }
  return fm;
}

FeatureMatrix compute_features(const Motion& motion, const MarkerSet& markerset, FeatureSet set) {
  return compute_features(motion, resolve_roles(markerset, motion), set);
}

bool FeatureOptions::IsValid(std::string* error) const {
  if (fps < 0.0 || !std::isfinite(fps)) {
    if (error) *error = "fps must be 0 (own rate) or > 0, found " + std::to_string(fps);
    return false;
  }
  return true;
}

FeatureMatrix query_features(const Motion& motion, const MarkerSet& markerset,
                             const FeatureOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: features: " + error);
  const RoleIndices roles = resolve_roles(markerset, motion);
  if (options.fps > 0.0 && std::abs(options.fps - motion.fps) > 1e-9) {
    prepare::ResampleOptions ro;
    ro.target_fps = options.fps;
    return compute_features(prepare::resample(motion, ro), roles, options.set);
  }
  return compute_features(motion, roles, options.set);
}

}  // namespace quadmotion::features
