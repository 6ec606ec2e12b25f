// Pose normalisation and the 3D feature sets pos / vel / acc (F_M15, F_M15vel, F_M15acc)
// and posvel (pos and scaled vel side by side).
#include "quadmotion/features.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"

namespace quadmotion::features {

namespace {

// The table: one entry per FeatureSet, in enum order.
const std::vector<FeatureSetInfo>& table() {
  static const std::vector<FeatureSetInfo> kFeatureSets = {
      {FeatureSet::kPos, "pos", "M15", "mm", {{0, 1.0, ""}}},
      {FeatureSet::kVel, "vel", "M15vel", "mm/s", {{1, 1.0, ""}}},
      {FeatureSet::kAcc, "acc", "M15acc", "mm/s^2", {{2, 1.0, ""}}},
      // Both halves in mm: the velocities times kPosVelSeconds (header of features.hpp).
      {FeatureSet::kPosVel, "posvel", "", "mm", {{0, 1.0, ""}, {1, kPosVelSeconds, "v"}}},
  };
  return kFeatureSets;
}

}  // namespace

int FeatureSetInfo::max_derivative() const {
  int d = 0;
  for (const auto& b : blocks) d = std::max(d, b.derivative);
  return d;
}

std::span<const FeatureSetInfo> feature_sets() { return table(); }

const FeatureSetInfo& feature_set_info(FeatureSet set) {
  const auto& t = table();
  const size_t i = static_cast<size_t>(set);
  assert(i < t.size() && t[i].set == set);  // the table is in enum order
  return t.at(i);
}

std::string feature_set_name(FeatureSet set) { return feature_set_info(set).name; }

FeatureSet parse_feature_set(const std::string& name) {
  std::string accepted;
  for (const auto& info : table()) {
    if (name == info.name || (info.alias[0] != '\0' && name == info.alias)) return info.set;
    accepted += accepted.empty() ? "" : (&info == &table().back() ? " or " : ", ");
    accepted += info.name;
  }
  throw InvalidArgument("quadmotion: feature set: expected " + accepted + ", found '" + name + "'");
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
  for (FeatureSet s : sets) {  // not ("," or "") + name: GCC 12 -O3 reports a false -Wrestrict on that
    if (!out.empty()) out += ',';
    out += feature_set_name(s);
  }
  return out;
}

int feature_dim(FeatureSet set) { return feature_set_info(set).dim(); }

// The layout from the table: each block adds kFeatureDim names and scales at its offset.
FeatureLayout feature_layout(FeatureSet set) {
  const FeatureSetInfo& info = feature_set_info(set);
  FeatureLayout layout;
  layout.set = set;
  layout.dim = info.dim();
  layout.unit = info.unit;
  static const char* kPoints[kNumPoints] = {"head", "lf", "rf", "lh", "rh"};
  static const char* kAxes[3] = {"x", "y", "z"};
  int offset = 0;
  for (const FeatureBlock& b : info.blocks) {
    for (const char* p : kPoints)
      for (const char* a : kAxes) {
        layout.names.push_back(std::string(p) + "_" + b.suffix + a);
        layout.scale.push_back(static_cast<float>(b.scale));
      }
    offset += kFeatureDim;
  }
  assert(offset == layout.dim);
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

namespace {

// One time derivative of the normalised points: frames x kFeatureDim floats and validity.
struct Derivative {
  std::vector<float> values;
  std::vector<uint8_t> valid;
};

// Velocities by central differences (x[f+1] - x[f-1]) * fps / 2, one-sided next to a
// missing frame or at the ends; accelerations by the second difference
// (x[f+1] - 2 x[f] + x[f-1]) * fps^2, centred on the nearest complete stencil.
Derivative differentiate(const Derivative& pos, int order, double fps) {
  const int64_t n = static_cast<int64_t>(pos.valid.size());
  auto valid = [&](int64_t f) { return f >= 0 && f < n && pos.valid[static_cast<size_t>(f)]; };
  auto P = [&](int64_t f, int d) {
    return static_cast<double>(pos.values[static_cast<size_t>(f * kFeatureDim + d)]);
  };
  Derivative out;
  out.values.assign(static_cast<size_t>(n) * kFeatureDim, kMissing);
  out.valid.assign(static_cast<size_t>(n), 0);
  for (int64_t f = 0; f < n; ++f) {
    if (!valid(f)) continue;
    float* row = out.values.data() + f * kFeatureDim;
    if (order == 1) {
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
    out.valid[static_cast<size_t>(f)] = 1;
  }
  return out;
}

}  // namespace

// The blocks of the set's table entry side by side; a frame is valid when every block is.
FeatureMatrix compute_features(const Motion& motion, const RoleIndices& roles, FeatureSet set) {
  if (!(motion.fps > 0.0))
    throw InvalidArgument("quadmotion: features: motion '" + motion.meta.name + "' has no frame rate");
  const FeatureSetInfo& info = feature_set_info(set);
  FeatureMatrix fm;
  fm.layout = feature_layout(set);
  fm.fps = motion.fps;
  fm.frames = motion.num_frames;
  const int64_t n = motion.num_frames;
  std::vector<Derivative> by_order(3);
  by_order[0].values = normalised_points(motion, roles);
  by_order[0].valid.resize(static_cast<size_t>(n));
  for (int64_t f = 0; f < n; ++f)
    by_order[0].valid[static_cast<size_t>(f)] =
        !std::isnan(by_order[0].values[static_cast<size_t>(f * kFeatureDim)]);
  for (int order = 1; order <= info.max_derivative(); ++order)
    by_order[static_cast<size_t>(order)] = differentiate(by_order[0], order, motion.fps);

  const int dim = fm.dim();
  fm.values.assign(static_cast<size_t>(n) * dim, kMissing);
  fm.valid.assign(static_cast<size_t>(n), 0);
  for (int64_t f = 0; f < n; ++f) {
    bool ok = true;
    for (const FeatureBlock& b : info.blocks)
      ok = ok && by_order[static_cast<size_t>(b.derivative)].valid[static_cast<size_t>(f)];
    if (!ok) continue;
    float* row = fm.values.data() + f * dim;
    int offset = 0;
    for (const FeatureBlock& b : info.blocks) {
      const float* src = by_order[static_cast<size_t>(b.derivative)].values.data() + f * kFeatureDim;
      for (int d = 0; d < kFeatureDim; ++d) row[offset + d] = static_cast<float>(src[d] * b.scale);
      offset += kFeatureDim;
    }
    assert(offset == dim);
    fm.valid[static_cast<size_t>(f)] = 1;
  }
  return fm;
}

void backward_features(std::span<const std::vector<float>> history, double fps, FeatureSet set, float* out) {
  const FeatureSetInfo& info = feature_set_info(set);
  std::fill(out, out + info.dim(), kMissing);
  const size_t h = history.size();
  if (h < static_cast<size_t>(info.max_derivative()) + 1) return;
  const std::vector<float>& p1 = history[h - 1];
  int offset = 0;
  for (const FeatureBlock& b : info.blocks) {
    for (int d = 0; d < kFeatureDim; ++d) {
      const size_t i = static_cast<size_t>(d);
      double v;
      if (b.derivative == 0)
        v = p1[i];
      else if (b.derivative == 1)
        v = (p1[i] - history[h - 2][i]) * fps;
      else
        v = (p1[i] - 2.0 * history[h - 2][i] + history[h - 3][i]) * fps * fps;
      out[offset + d] = static_cast<float>(v * b.scale);
    }
    offset += kFeatureDim;
  }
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
