// The data-quality check: gaps per marker, spikes, near-rigid distances and left/right label
// swaps of paired markers, all read from the motion itself, plus the repair of swaps.
//
// Swaps. For every left/right pair (the hooves by role, and markers whose names pair up as
// Left../Right.., ..L/..R or L../R.., such as HeadL/HeadR) the lateral offset
// d = (left - right) . y is taken in a body frame per frame: origin Withers (root), x the
// horizontal direction from Sacrum (heading) to Withers, z up, y = z x x to the left. In a
// correctly labelled trial d is positive nearly always. A label swap shows as a stretch
// where d is consistently negative, bounded by a discontinuity: an exchange of the two
// markers' positions between consecutive frames, a gap of either marker, or the start or
// end of the trial. Physical crossings (dogs cross their paws, hooves pass close in walk)
// are continuous and short or partial, so the check asks for a mirrored majority of the
// whole stretch between such boundaries, with a margin around d = 0 that scales with the
// pair's typical separation.
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "prepare_internal.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"

namespace quadmotion::prepare {

namespace {

using Json = nlohmann::ordered_json;

struct Vec3 {
  double x = 0, y = 0, z = 0;
};
Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
double norm(Vec3 a) { return std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }

Vec3 point(const Motion& motion, int64_t f, int m) {
  const float* p = motion.at(f, m);
  return {p[0], p[1], p[2]};
}

// Fraction of the pair's median lateral separation inside which a frame counts as undecided.
constexpr double kMarginFraction = 0.3;
constexpr double kMinMarginMm = 10.0;
// A stretch is swapped when at least this share of its decided frames is mirrored ...
constexpr double kMirroredShare = 0.8;
// ... and at least this share of its frames is decided at all.
constexpr double kDecidedShare = 0.25;
// An exchange: the crossed assignment explains the next frame this much better than the
// straight one (after a constant-velocity prediction).
constexpr double kExchangeRatio = 0.3;

// The name of the right-hand partner of a left-hand marker name, or "" if it has none.
std::vector<std::string> right_names(const std::string& a) {
  std::vector<std::string> out;
  auto pos = a.find("Left");
  if (pos != std::string::npos) out.push_back(a.substr(0, pos) + "Right" + a.substr(pos + 4));
  pos = a.find("left");
  if (pos != std::string::npos) out.push_back(a.substr(0, pos) + "right" + a.substr(pos + 4));
  if (a.size() > 1 && a.back() == 'L') out.push_back(a.substr(0, a.size() - 1) + "R");
  if (a.size() > 1 && a.back() == 'l' && !std::isalpha(static_cast<unsigned char>(a[a.size() - 2])))
    out.push_back(a.substr(0, a.size() - 1) + "r");
  if (a.size() > 1 && a[0] == 'L' && (std::isupper(static_cast<unsigned char>(a[1])) || a[1] == '_'))
    out.push_back(std::string(1, 'R').append(a, 1));
  return out;
}

struct Pair {
  int left = -1, right = -1;
};

std::vector<Pair> lateral_pairs(const MarkerSet& set, const Motion& motion) {
  std::vector<Pair> pairs;
  std::set<std::pair<int, int>> seen;
  auto add = [&](const std::string& l, const std::string& r) {
    int a = detail::find_marker(motion, l), b = detail::find_marker(motion, r);
    if (a < 0 || b < 0 || a == b || seen.count({a, b})) return;
    seen.insert({a, b});
    pairs.push_back({a, b});
  };
  auto only = [&](Role role) {
    auto v = set.with_role(role);
    return v.size() == 1 ? v[0] : std::string();
  };
  if (!only(Role::kHoofLF).empty() && !only(Role::kHoofRF).empty())
    add(only(Role::kHoofLF), only(Role::kHoofRF));
  if (!only(Role::kHoofLH).empty() && !only(Role::kHoofRH).empty())
    add(only(Role::kHoofLH), only(Role::kHoofRH));
  std::set<std::string> names;
  for (const auto& [name, role] : set.markers) names.insert(name);
  for (const auto& [name, role] : set.markers)
    for (const auto& r : right_names(name))
      if (r != name && names.count(r)) add(name, r);
  return pairs;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Swapped stretches of one pair.
std::vector<SwapEvent> pair_swaps(const Motion& motion, int root, int heading, Pair pair,
                                  const QualityOptions& options) {
  const int64_t n = motion.num_frames;
  const int L = pair.left, R = pair.right;
  auto both = [&](int64_t f) {
    return detail::sample_present(motion, f, L) && detail::sample_present(motion, f, R);
  };

  // Lateral offset per frame (NaN when undefined).
  std::vector<double> d(static_cast<size_t>(n), std::nan(""));
  std::vector<double> abs_d;
  for (int64_t f = 0; f < n; ++f) {
    if (!both(f) || !detail::sample_present(motion, f, root) || !detail::sample_present(motion, f, heading))
      continue;
    Vec3 ax = point(motion, f, root) - point(motion, f, heading);
    const double h = std::hypot(ax.x, ax.y);
    if (h < 1e-6) continue;
    const double yx = -ax.y / h, yy = ax.x / h;  // y = z cross x, horizontal, to the left
    Vec3 lr = point(motion, f, L) - point(motion, f, R);
    d[static_cast<size_t>(f)] = lr.x * yx + lr.y * yy;
    abs_d.push_back(std::fabs(d[static_cast<size_t>(f)]));
  }
  if (abs_d.empty()) return {};
  const double margin = std::max(kMinMarginMm, kMarginFraction * median(abs_d));

  // Boundaries: a frame f starts a new stretch when either marker was missing at f - 1 or
  // the two markers exchanged their positions between f - 1 and f.
  std::vector<char> starts(static_cast<size_t>(n), 0);
  for (int64_t f = 0; f < n; ++f) {
    if (!both(f)) continue;
    if (f == 0 || !both(f - 1)) {
      starts[static_cast<size_t>(f)] = 1;
      continue;
    }
    Vec3 l0 = point(motion, f - 1, L), r0 = point(motion, f - 1, R);
    Vec3 pl = l0, pr = r0;  // constant-velocity prediction of frame f
    if (f >= 2 && both(f - 2)) {
      pl = 2.0 * l0 - point(motion, f - 2, L);
      pr = 2.0 * r0 - point(motion, f - 2, R);
    }
    Vec3 l1 = point(motion, f, L), r1 = point(motion, f, R);
    const double straight = norm(l1 - pl) + norm(r1 - pr);
    const double crossed = norm(l1 - pr) + norm(r1 - pl);
    if (norm(l0 - r0) > kMinMarginMm && crossed < kExchangeRatio * straight)
      starts[static_cast<size_t>(f)] = 1;
  }

  const double min_frames = std::max(1.0, options.min_swap_seconds * motion.fps);
  std::vector<SwapEvent> events;
  int64_t f = 0;
  while (f < n) {
    if (!both(f)) {
      ++f;
      continue;
    }
    int64_t a = f, b = f;
    while (b + 1 < n && both(b + 1) && !starts[static_cast<size_t>(b + 1)]) ++b;
    int64_t mirrored = 0, correct = 0;
    for (int64_t k = a; k <= b; ++k) {
      double v = d[static_cast<size_t>(k)];
      if (std::isnan(v)) continue;
      if (v < -margin) ++mirrored;
      if (v > margin) ++correct;
    }
    const int64_t decided = mirrored + correct;
    const double length = static_cast<double>(b - a + 1);
    if (length >= min_frames && decided >= 3 && static_cast<double>(decided) >= kDecidedShare * length &&
        static_cast<double>(mirrored) >= kMirroredShare * static_cast<double>(decided)) {
      const double conf = static_cast<double>(mirrored) / static_cast<double>(decided);
      // Stretches separated only by frames where a marker of the pair is missing are one swap.
      bool merged = false;
      if (!events.empty()) {
        bool gap_only = true;
        for (int64_t k = events.back().last_frame + 1; k < a && gap_only; ++k) gap_only = !both(k);
        if (gap_only) {
          events.back().last_frame = b;
          events.back().confidence = std::min(events.back().confidence, conf);
          merged = true;
        }
      }
      if (!merged)
        events.push_back(
            {motion.markers[static_cast<size_t>(L)], motion.markers[static_cast<size_t>(R)], a, b, conf});
    }
    f = b + 1;
  }
  return events;
}

}  // namespace

std::string QualityReport::to_json() const {
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  Json j;
  j["trial"] = trial;
  bool gaps_left = false;
  Json g = Json::array();
  for (const auto& m : gaps.markers) {
    gaps_left = gaps_left || m.left > 0;
    g.push_back({{"marker", m.marker},
                 {"filled", m.filled},
                 {"left", m.left},
                 {"frames_left", m.frames_left},
                 {"longest_left", m.longest_left}});
  }
  j["clean"] = !gaps_left && spikes.empty() && swaps.empty();
  j["gaps"] = g;
  Json s = Json::array();
  for (const auto& sp : spikes)
    s.push_back({{"marker", sp.marker}, {"frame", sp.frame}, {"jump_mm", num(sp.jump_mm)}});
  j["spikes"] = s;
  Json r = Json::array();
  for (const auto& p : rigid)
    r.push_back({{"marker_a", p.marker_a},
                 {"marker_b", p.marker_b},
                 {"mean_mm", num(p.mean_mm)},
                 {"sd_mm", num(p.sd_mm)},
                 {"min_mm", num(p.min_mm)},
                 {"max_mm", num(p.max_mm)}});
  j["rigid"] = r;
  Json w = Json::array();
  for (const auto& e : swaps)
    w.push_back({{"marker_a", e.marker_a},
                 {"marker_b", e.marker_b},
                 {"first_frame", e.first_frame},
                 {"last_frame", e.last_frame},
                 {"confidence", num(e.confidence)}});
  j["swaps"] = w;
  return j.dump(2);
}

bool QualityOptions::IsValid(std::string* error) const {
  if (!(max_speed_mm_s > 0) || !std::isfinite(max_speed_mm_s)) {
    if (error) *error = "max_speed_mm_s must be a positive number, found " + std::to_string(max_speed_mm_s);
    return false;
  }
  if (!(min_swap_seconds >= 0) || !std::isfinite(min_swap_seconds)) {
    if (error) *error = "min_swap_seconds must be a number >= 0, found " + std::to_string(min_swap_seconds);
    return false;
  }
  return true;
}

// Over 80 lines: the checks (gaps, spikes, role markers, near-rigid distances) fill one report
// from one pass per marker; each check is a commented block.
QualityReport check_quality(const Motion& motion, const MarkerSet& set, const QualityOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quality check: " + error);
  motion.validate();
  QualityReport report;
  report.trial = motion.meta.name;
  const int64_t n = motion.num_frames;

  // Gaps: counted, nothing filled.
  for (int m = 0; m < motion.num_markers(); ++m) {
    auto runs = detail::find_gaps(motion, m);
    if (runs.empty()) continue;
    MarkerGaps g;
    g.marker = motion.markers[static_cast<size_t>(m)];
    for (const auto& run : runs) {
      ++g.left;
      g.frames_left += run.length;
      g.longest_left = std::max(g.longest_left, run.length);
    }
    report.gaps.markers.push_back(g);
  }

  // Spikes: a step faster than max_speed between consecutive present frames, or an isolated
  // jump that comes straight back (a one-frame outlier), reported at the outlying frame.
  const double max_step = options.max_speed_mm_s / motion.fps;
  const double iso_step = std::max(10.0, 0.25 * max_step);
  for (int m = 0; m < motion.num_markers(); ++m) {
    for (int64_t f = 1; f < n; ++f) {
      if (!detail::sample_present(motion, f, m) || !detail::sample_present(motion, f - 1, m)) continue;
      const double jin = norm(point(motion, f, m) - point(motion, f - 1, m));
      if (f + 1 < n && detail::sample_present(motion, f + 1, m)) {
        const double jout = norm(point(motion, f + 1, m) - point(motion, f, m));
        const double base = norm(point(motion, f + 1, m) - point(motion, f - 1, m));
        if (std::min(jin, jout) > iso_step && base < 0.5 * std::min(jin, jout)) {
          report.spikes.push_back({motion.markers[static_cast<size_t>(m)], f, jin});
          ++f;  // the jump back is the same spike
          continue;
        }
      }
      if (jin > max_step) report.spikes.push_back({motion.markers[static_cast<size_t>(m)], f, jin});
    }
  }

  // Role markers found by name (a partial set still gets gaps and spikes checked).
  auto one = [&](Role role) {
    auto v = set.with_role(role);
    return v.size() == 1 ? detail::find_marker(motion, v[0]) : -1;
  };
  const int root = one(Role::kRoot), heading = one(Role::kHeading);
  std::vector<int> head;
  std::string head_name;
  for (const auto& name : set.with_role(Role::kHead)) {
    int idx = detail::find_marker(motion, name);
    if (idx < 0) {
      head.clear();
      break;
    }
    head.push_back(idx);
    head_name += (head_name.empty() ? "" : "+") + motion.markers[static_cast<size_t>(idx)];
  }

  // Near-rigid distances: head (centroid of its markers) to withers, withers to sacrum.
  auto rigid = [&](const std::vector<int>& a, const std::string& a_name, int b) {
    RigidPair p;
    p.marker_a = a_name;
    p.marker_b = motion.markers[static_cast<size_t>(b)];
    double sum = 0, sum2 = 0, lo = INFINITY, hi = -INFINITY;
    int64_t count = 0;
    for (int64_t f = 0; f < n; ++f) {
      if (!detail::sample_present(motion, f, b)) continue;
      Vec3 c;
      bool ok = true;
      for (int i : a) {
        if (!detail::sample_present(motion, f, i))
          ok = false;
        else
          c = c + point(motion, f, i);
      }
      if (!ok) continue;
      const double dist = norm((1.0 / static_cast<double>(a.size())) * c - point(motion, f, b));
      sum += dist;
      sum2 += dist * dist;
      lo = std::min(lo, dist);
      hi = std::max(hi, dist);
      ++count;
    }
    if (count == 0) {
      p.mean_mm = p.sd_mm = p.min_mm = p.max_mm = std::nan("");
    } else {
      p.mean_mm = sum / static_cast<double>(count);
      p.sd_mm = std::sqrt(std::max(0.0, sum2 / static_cast<double>(count) - p.mean_mm * p.mean_mm));
      p.min_mm = lo;
      p.max_mm = hi;
    }
    report.rigid.push_back(p);
  };
  if (!head.empty() && root >= 0) rigid(head, head_name, root);
  if (root >= 0 && heading >= 0) rigid({root}, motion.markers[static_cast<size_t>(root)], heading);

  if (root >= 0 && heading >= 0) {
    for (const auto& pair : lateral_pairs(set, motion)) {
      auto ev = pair_swaps(motion, root, heading, pair, options);
      report.swaps.insert(report.swaps.end(), ev.begin(), ev.end());
    }
  }
  return report;
}

void fix_swaps(Motion& motion, const std::vector<SwapEvent>& swaps) {
  motion.validate();
  // Check everything first so that a bad event leaves the motion untouched.
  std::vector<std::pair<int, int>> idx;
  for (const auto& e : swaps) {
    int a = motion.marker_index(e.marker_a), b = motion.marker_index(e.marker_b);
    if (a < 0 || b < 0 || a == b)
      throw InvalidArgument("fix swaps: motion " + motion.meta.name + " has no marker pair " + e.marker_a +
                            "/" + e.marker_b);
    if (e.first_frame < 0 || e.last_frame < e.first_frame || e.last_frame >= motion.num_frames)
      throw InvalidArgument("fix swaps: frames " + std::to_string(e.first_frame) + ".." +
                            std::to_string(e.last_frame) + " outside the motion's 0.." +
                            std::to_string(motion.num_frames - 1));
    idx.emplace_back(a, b);
  }
  for (size_t i = 0; i < swaps.size(); ++i)
    for (int64_t f = swaps[i].first_frame; f <= swaps[i].last_frame; ++f)
      std::swap_ranges(motion.at(f, idx[i].first), motion.at(f, idx[i].first) + 3,
                       motion.at(f, idx[i].second));
}

}  // namespace quadmotion::prepare
