// Gait measures from 2D hoof tracks (gait::analyse_gait_2d, include/quadmotion/gait.hpp): an image
// height per hoof above the level of its own current stance, found with the hoof's image
// velocity against the ground's, then the height cue of the 3D analysis.
//
// Why per stance: from an elevated camera the hoof's lateral position shows in the image height
// (sin(elevation) x its lateral offset), and the VHDC horse's hooves land up to ~50 mm apart
// sideways from one stance to the next, which is of the order of the 10% contact threshold. A
// single floor level for the whole track (or a running low quantile) then puts whole stances
// above the threshold. Within one stance the hoof does not move sideways, so its image height
// relative to that stance's own level carries no lateral leak; the stances themselves are found
// by a cue that does not depend on the height level: a stance hoof moves with the ground (zero
// image velocity overground with a fixed camera, the belt's projected velocity on a treadmill).
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "quadmotion/error.hpp"
#include "quadmotion/gait.hpp"
#include "strides.hpp"

namespace quadmotion::gait {
namespace {

using Series = std::vector<double>;

// The q-quantile (nearest rank) of the finite values, NaN without any.
double quantile(Series v, double q) {
  std::erase_if(v, [](double x) { return !std::isfinite(x); });
  if (v.empty()) return kNaN;
  const size_t k = static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// x minus its running low quantile (5%) over [f - half, f + half]; NaN stays NaN.
Series minus_running_floor(const Series& x, int64_t half) {
  const int64_t n = static_cast<int64_t>(x.size());
  Series out(x.size(), kNaN), window;
  for (int64_t f = 0; f < n; ++f) {
    if (!std::isfinite(x[f])) continue;
    window.assign(x.begin() + std::max<int64_t>(0, f - half), x.begin() + std::min(n, f + half + 1));
    out[f] = x[f] - quantile(window, 0.05);
  }
  return out;
}

// Time derivative (per second) by central differences, one-sided at the ends and beside NaN.
Series derivative(const Series& x, double fps) {
  const int64_t n = static_cast<int64_t>(x.size());
  Series d(x.size(), kNaN);
  for (int64_t f = 0; f < n; ++f) {
    const bool prev = f > 0 && std::isfinite(x[f - 1]), next = f + 1 < n && std::isfinite(x[f + 1]);
    if (!std::isfinite(x[f])) continue;
    if (prev && next)
      d[f] = 0.5 * (x[f + 1] - x[f - 1]) * fps;
    else if (next)
      d[f] = (x[f + 1] - x[f]) * fps;
    else if (prev)
      d[f] = (x[f] - x[f - 1]) * fps;
  }
  return d;
}

struct HoofImage {
  Series u, w;      // image position
  Series vu, vw;    // image velocity (units per second)
  Series s;         // image height signal: w, minus the image x motion along the ground when visible
  Series low;       // s above its running floor (2 s window)
  Series residual;  // image speed relative to the ground's
};

void set_residual(HoofImage& im, const std::array<double, 2>& g) {
  im.residual.assign(im.s.size(), kNaN);
  for (size_t f = 0; f < im.s.size(); ++f)
    if (std::isfinite(im.vu[f]) && std::isfinite(im.vw[f]))
      im.residual[f] = std::hypot(im.vu[f] - g[0], im.vw[f] - g[1]);
}

// The image velocity of the ground under a stance hoof: the densest cluster of the hoof
// velocities over the frames where the hooves are low (a stance hoof moves with the ground,
// and at any gait the hooves spend a large share of their low frames in stance, all with the
// same velocity, while swing velocities spread widely). Mode search: the candidate with the
// most velocities within `radius`, refined to the mean of those.
std::array<double, 2> ground_velocity(const std::array<HoofImage, 4>& hooves,
                                      const std::array<double, 4>& low_limit) {
  std::vector<std::array<double, 2>> v;
  for (int h = 0; h < 4; ++h) {
    const HoofImage& im = hooves[h];
    for (size_t f = 0; f < im.s.size(); ++f)
      if (std::isfinite(im.vu[f]) && std::isfinite(im.vw[f]) && im.low[f] <= low_limit[h])
        v.push_back({im.vu[f], im.vw[f]});
  }
  if (v.empty()) return {0.0, 0.0};
  Series speed;
  for (const auto& x : v) speed.push_back(std::hypot(x[0], x[1]));
  const double radius = std::max(1e-9, 0.05 * quantile(speed, 0.95));
  const size_t step = std::max<size_t>(1, v.size() / 500);  // at most ~500 candidates
  size_t best = 0;
  int best_count = -1;
  for (size_t i = 0; i < v.size(); i += step) {
    int count = 0;
    for (const auto& x : v) count += std::hypot(x[0] - v[i][0], x[1] - v[i][1]) <= radius;
    if (count > best_count) best_count = count, best = i;
  }
  std::array<double, 2> g{0.0, 0.0};
  int n = 0;
  for (const auto& x : v)
    if (std::hypot(x[0] - v[best][0], x[1] - v[best][1]) <= radius) g[0] += x[0], g[1] += x[1], ++n;
  assert(n > 0);
  return {g[0] / n, g[1] / n};
}

// A stance core: frames [first, last] where the hoof is low and moves with the ground; its
// image height level at frame f is level + slope x (f - mid) (slope = the ground's image
// velocity along s, per frame).
struct Core {
  int64_t first = 0, last = 0;
  double mid = 0, level = 0;
};

std::vector<Core> stance_cores(const HoofImage& im, double slope, double low_limit, const Gait2DOptions& o,
                               double fps) {
  const int64_t n = static_cast<int64_t>(im.s.size());
  const Series& residual = im.residual;
  const double speed_limit = o.speed_fraction * quantile(residual, 0.95);
  std::vector<char> core(im.s.size(), 0);
  for (int64_t f = 0; f < n; ++f) core[f] = residual[f] <= speed_limit && im.low[f] <= low_limit;
  // Bridge short breaks inside a stance (a frame of breakover, noise) when the hoof stays low.
  const int64_t max_break = std::max<int64_t>(1, std::llround(o.core_merge_seconds * fps));
  std::vector<Core> cores;
  for (int64_t f = 0; f < n;) {
    if (!core[f]) {
      ++f;
      continue;
    }
    int64_t g_end = f;
    while (g_end < n && core[g_end]) ++g_end;
    if (!cores.empty()) {
      Core& prev = cores.back();
      bool low = f - prev.last - 1 <= max_break;
      for (int64_t i = prev.last + 1; i < f && low; ++i) low = im.low[i] <= low_limit;
      if (low) {
        prev.last = g_end - 1;
        f = g_end;
        continue;
      }
    }
    cores.push_back({f, g_end - 1, 0, 0});
    f = g_end;
  }
  // A hoof passing slowly through a low point of its swing (seen from the front, where the
  // forward motion does not show) gives a frame or two of core; a stance lasts longer.
  const int64_t min_core = std::max<int64_t>(1, std::llround(o.min_core_seconds * fps));
  std::erase_if(cores, [&](const Core& c) { return c.last - c.first + 1 < min_core; });
  for (Core& c : cores) {
    c.mid = 0.5 * static_cast<double>(c.first + c.last);
    Series at_mid;
    for (int64_t f = c.first; f <= c.last; ++f)
      at_mid.push_back(im.s[f] - slope * (static_cast<double>(f) - c.mid));
    c.level = quantile(at_mid, 0.5);
  }
  return cores;
}

// The hoof's image height above its current stance level: inside and before a stance core its
// level, in the swing after a core that core's level up to the swing's highest point, then the
// next core's. Without any core: the height above the running floor.
Series height_above_stance(const HoofImage& im, const std::vector<Core>& cores, double slope) {
  if (cores.empty()) return im.low;
  const int64_t n = static_cast<int64_t>(im.s.size());
  auto level = [&](const Core& c, int64_t f) { return c.level + slope * (static_cast<double>(f) - c.mid); };
  Series out(im.s.size(), kNaN);
  size_t next = 0;     // first core ending at or after f
  size_t peak_of = 0;  // the swing before cores[peak_of] has its highest point at `peak`
  int64_t peak = -1;
  for (int64_t f = 0; f < n; ++f) {
    while (next < cores.size() && cores[next].last < f) ++next;
    const Core* c = nullptr;
    if (next == cores.size()) {
      c = &cores.back();
    } else if (next == 0 || f >= cores[next].first) {
      c = &cores[next];
    } else {
      // In the swing between cores[next - 1] and cores[next]: split at the highest point above
      // the line between their levels (found once per swing).
      const Core& a = cores[next - 1];
      const Core& b = cores[next];
      if (peak_of != next || peak < 0) {
        peak_of = next;
        peak = a.last + 1;
        double best = -std::numeric_limits<double>::infinity();
        for (int64_t i = a.last + 1; i < b.first; ++i) {
          const double t = static_cast<double>(i - a.last) / static_cast<double>(b.first - a.last);
          const double above = im.s[i] - ((1 - t) * level(a, i) + t * level(b, i));
          if (above > best) best = above, peak = i;
        }
      }
      c = f <= peak ? &a : &b;
    }
    if (std::isfinite(im.s[f])) out[f] = im.s[f] - level(*c, f);
  }
  return out;
}

// Frames whose image position is known or lies in a NaN gap of at most `max_gap` frames
// (bridged, as the 3D cycles detector does); longer gaps are unknown.
std::vector<char> known_frames(const HoofImage& im, int64_t max_gap) {
  const int64_t n = static_cast<int64_t>(im.s.size());
  std::vector<char> known(im.s.size(), 0);
  for (int64_t f = 0; f < n;) {
    if (std::isfinite(im.s[f])) {
      known[f++] = 1;
      continue;
    }
    int64_t g = f;
    while (g < n && !std::isfinite(im.s[g])) ++g;
    if (f > 0 && g < n && g - f <= max_gap) std::fill(known.begin() + f, known.begin() + g, 1);
    f = g;
  }
  return known;
}

enum : char { kUnknown, kSwing, kContact };

// Contact states: a contact is a run of slow frames at most `limit` high that holds a frame of a
// stance core, one contact over the core; low frames not joined to a core are swing (a hoof that
// slows down low in its swing is not a stance). Unknown frames stay unknown; bridged ones (NaN
// inside a short gap) continue whatever state surrounds them.
std::vector<char> contact_states(const Series& height, const std::vector<Core>& cores,
                                 const std::vector<char>& known, const std::vector<char>& slow,
                                 double limit) {
  const int64_t n = static_cast<int64_t>(height.size());
  std::vector<char> s(height.size(), kSwing);
  for (int64_t f = 0; f < n; ++f)
    if (!known[f]) s[f] = kUnknown;
  auto low = [&](int64_t f) {
    return known[f] && slow[f] && (!std::isfinite(height[f]) || height[f] <= limit);
  };
  for (const Core& c : cores) {
    // From the core's first to its last low frame (a stance is one contact even where the hoof
    // rocks above the limit inside it), then outwards while the hoof stays low.
    int64_t a = c.first, b = c.last;
    while (a <= b && !low(a)) ++a;
    while (b >= a && !low(b)) --b;
    if (a > b) continue;
    while (a > 0 && s[a - 1] == kSwing && low(a - 1)) --a;
    while (b + 1 < n && s[b + 1] == kSwing && low(b + 1)) ++b;
    for (int64_t f = a; f <= b; ++f)
      if (s[f] == kSwing) s[f] = kContact;
  }
  return s;
}

// One hoof's contacts, strikes and cycles: contact_states with the height limit of the 3D height
// cue (height_fraction of the swing height above the floor) and the speed limit below, then the
// 3D detector's clean-up (swings shorter than min_swing_seconds merged into the contact around
// them, contacts shorter than min_contact_seconds dropped). A strike is the first frame of a
// contact that follows a swing; a cycle runs from a strike to the frame before the next one,
// with no unknown frame inside.
void hoof_events(const HoofImage& im, const Series& height, const std::vector<Core>& cores,
                 const std::vector<char>& known, bool forward_hidden, const GaitOptions& o,
                 const Gait2DOptions& o2, double fps, retrieval::HoofCycles& hc) {
  const int64_t n = static_cast<int64_t>(height.size());
  // A hoof that moves fast against the ground is in its swing even where the image shows it low
  // (a far hoof seen from above can pass below its stance level in the image). Only where the
  // image shows the forward motion of a swing: along the animal's axis at the hooves' level the
  // image speed is the hoof's vertical and lateral speed, which the height test already judges.
  const double fast = forward_hidden ? std::numeric_limits<double>::infinity()
                                     : o2.contact_speed_fraction * quantile(im.residual, 0.95);
  std::vector<char> slow(height.size(), 1);
  for (int64_t f = 0; f < n; ++f) slow[f] = !(im.residual[f] > fast);
  // The floor, as in 3D, is the 5% quantile of the height over all frames. The 3D swing frames
  // all lie above it, so it is the (5% x frames / stance frames) quantile of the stance frames;
  // in the image a swing may pass below the stance levels (the lateral leak, the level carried
  // along with the ground far from its core), so the floor is taken over the stance frames with
  // that rank: first over the cores, then over the contacts that this floor gives.
  Series in_cores;
  for (const Core& c : cores)
    in_cores.insert(in_cores.end(), height.begin() + c.first, height.begin() + c.last + 1);
  double floor = quantile(in_cores, 0.05);
  const double q95 = quantile(height, 0.95);
  std::vector<char> s = contact_states(height, cores, known, slow, floor + o.height_fraction * (q95 - floor));
  Series in_contacts;
  int64_t frames = 0;
  for (int64_t f = 0; f < n; ++f) {
    frames += known[f] && std::isfinite(height[f]);
    if (s[f] == kContact && std::isfinite(height[f])) in_contacts.push_back(height[f]);
  }
  if (!in_contacts.empty()) {
    const double rank =
        std::min(1.0, 0.05 * static_cast<double>(frames) / static_cast<double>(in_contacts.size()));
    floor = quantile(std::move(in_contacts), rank);
    s = contact_states(height, cores, known, slow, floor + o.height_fraction * (q95 - floor));
  }
  hc.floor_mm = floor;
  hc.height_threshold_mm = o.height_fraction * (q95 - floor);
  hc.speed_threshold_mm_s = kNaN;
  // Clean-up as the 3D detector: short swings between contacts, then short contacts.
  const int64_t min_swing = std::llround(o.min_swing_seconds * fps);
  const int64_t min_contact = std::llround(o.min_contact_seconds * fps);
  for (int64_t f = 0; f < n;) {
    int64_t g = f;
    while (g < n && s[g] == s[f]) ++g;
    const bool inner = f > 0 && g < n && s[f - 1] == kContact && s[g] == kContact;
    if (s[f] == kSwing && inner && g - f < min_swing) std::fill(s.begin() + f, s.begin() + g, kContact);
    f = g;
  }
  for (int64_t f = 0; f < n;) {
    int64_t g = f;
    while (g < n && s[g] == s[f]) ++g;
    if (s[f] == kContact && g - f < min_contact) std::fill(s.begin() + f, s.begin() + g, kSwing);
    f = g;
  }
  for (int64_t f = 0; f < n;) {
    if (s[f] != kContact) {
      ++f;
      continue;
    }
    int64_t g = f;
    while (g < n && s[g] == kContact) ++g;
    if (f > 0 && s[f - 1] == kSwing) hc.strikes.push_back(f);
    hc.contacts.push_back({f, g - 1});
    f = g;
  }
  for (size_t i = 0; i + 1 < hc.strikes.size(); ++i) {
    const int64_t a = hc.strikes[i], b = hc.strikes[i + 1];
    if (std::any_of(s.begin() + a, s.begin() + b, [](char v) { return v == kUnknown; })) continue;
    hc.cycles.push_back({a, b - 1});
  }
  hc.stats = retrieval::stride_stats(hc.cycles, fps);
}

}  // namespace

bool Gait2DOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (!(speed_fraction > 0 && speed_fraction < 1)) return fail("2D speed fraction must be in (0, 1)");
  if (!(low_fraction > 0 && low_fraction < 1)) return fail("2D low fraction must be in (0, 1)");
  if (!(contact_speed_fraction >= speed_fraction && contact_speed_fraction <= 1))
    return fail("2D contact speed fraction must be in [speed fraction, 1]");
  if (!(core_merge_seconds >= 0 && std::isfinite(core_merge_seconds)))
    return fail("2D core merge time must be >= 0 s");
  if (!(min_core_seconds >= 0 && std::isfinite(min_core_seconds)))
    return fail("2D minimum core time must be >= 0 s");
  return true;
}

// One function: the steps share the per-hoof image signals; each step is a helper above.
GaitAnalysis analyse_gait_2d(const std::vector<float>& points, const std::vector<float>& root, double fps,
                             std::optional<Gait2DView> view, const GaitOptions& options,
                             const std::string& name, const Gait2DOptions& options_2d) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("gait: " + error);
  if (!options_2d.IsValid(&error)) throw InvalidArgument("gait: " + error);
  if (options.cue != ContactCue::kHeight)
    throw InvalidArgument("gait: 2D input '" + name + "': the contact cue " + cue_name(options.cue) +
                          " applies to 3D input; 2D tracks use the image velocity and the stance levels");
  if (!(fps > 0)) throw InvalidArgument("gait: 2D input '" + name + "' has no frame rate (pass --input-fps)");
  if (points.size() % 10 != 0)
    throw InvalidArgument("gait: 2D input '" + name + "': points must be frames x 10");
  const int64_t n = static_cast<int64_t>(points.size() / 10);
  if (!root.empty() && root.size() != static_cast<size_t>(n) * 2)
    throw InvalidArgument("gait: 2D input '" + name + "': root must be frames x 2");
  const Gait2DView v = view.value_or(Gait2DView{});

  // The view's image axes in the animal frame (x forward, y left, z up), as
  // reconstruction::view_basis: right = (-sin az, cos az, 0), up = (-cos az sin el,
  // -sin az sin el, cos el). Motion along x (the ground under the hoof, the animal's travel)
  // shows in the image at (right_x, up_x) per mm, so w - (up_x / right_x) u carries none of it
  // when the view sees motion along x (|right_x| not small). Along the animal's axis the image x
  // carries no ground motion: only the image height is used, and on a treadmill seen from an
  // elevated camera the stance level then moves with the belt (the slope below).
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  const double az = v.azimuth * kDeg, el = v.elevation * kDeg;
  const double right_x = -std::sin(az), up_x = -std::cos(az) * std::sin(el);
  const bool along_axis = std::abs(right_x) < 0.25;
  const double k = along_axis ? 0.0 : up_x / right_x;
  const bool forward_hidden = std::hypot(right_x, up_x) < 0.25;  // motion along x barely shows

  // The running floor spans a 2 s window (at least one stride of any walk): the animal drifts
  // across a treadmill or walks towards the camera. It only tells low frames from high ones.
  const int64_t half_window = std::max<int64_t>(2, std::llround(1.0 * fps));
  std::array<HoofImage, 4> im;
  std::array<double, 4> low_limit{};
  for (int h = 0; h < 4; ++h) {
    HoofImage& x = im[h];
    x.u.resize(static_cast<size_t>(n));
    x.w.resize(static_cast<size_t>(n));
    x.s.resize(static_cast<size_t>(n));
    for (int64_t f = 0; f < n; ++f) {
      const double u = points[f * 10 + 2 + 2 * h], w = points[f * 10 + 3 + 2 * h];
      const bool known = std::isfinite(u) && std::isfinite(w);
      x.u[f] = known ? u : kNaN;
      x.w[f] = known ? w : kNaN;
      x.s[f] = known ? w - k * u : kNaN;
    }
    x.vu = derivative(x.u, fps);
    x.vw = derivative(x.w, fps);
    x.low = minus_running_floor(x.s, half_window);
    low_limit[h] = options_2d.low_fraction * quantile(x.low, 0.95);
  }
  const std::array<double, 2> ground =
      options.overground ? std::array<double, 2>{0.0, 0.0} : ground_velocity(im, low_limit);
  const double slope = (ground[1] - k * ground[0]) / fps;  // the ground's image velocity along s, per frame
  const int64_t max_gap = std::llround(options.max_gap_seconds * fps);
  retrieval::TrialCycles tc;
  tc.trial = name;
  tc.fps = fps;
  tc.frames = n;
  tc.reference_hoof = options.reference_hoof;
  tc.belt_velocity_mm_s = ground;
  for (int h = 0; h < 4; ++h) {
    set_residual(im[h], ground);
    const std::vector<Core> cores = stance_cores(im[h], slope, low_limit[h], options_2d, fps);
    retrieval::HoofCycles& hc = tc.hooves[h];
    hc.hoof = retrieval::kHoofNames[h];
    hc.marker = retrieval::kHoofNames[h];
    const Series hh = height_above_stance(im[h], cores, slope);
    hoof_events(im[h], hh, cores, known_frames(im[h], max_gap), forward_hidden, options, options_2d, fps, hc);
  }
  tc.stride = tc.hooves[tc.reference_hoof].stats;

  GaitAnalysis a;
  a.trial = name;
  a.source = name;
  a.input = "2d";
  a.fps = fps;
  a.frames = n;
  a.reference_hoof = options.reference_hoof;
  a.cue = ContactCue::kHeight;
  a.overground = options.overground;
  // Stride length: the root's image displacement minus the ground's (image units), or the given
  // belt speed x the stride time (mm).
  const bool given = !std::isnan(options.belt_speed_mm_s);
  a.belt_speed_mm_s = given ? options.belt_speed_mm_s : kNaN;
  a.length_unit = given ? "mm" : "px";
  build_strides(a, tc, [&](int64_t first, int64_t last) {
    const double t = static_cast<double>(last - first + 1) / fps;
    if (given) return options.belt_speed_mm_s * t;
    const int64_t end = last + 1 < n ? last + 1 : last;
    if (root.empty()) return kNaN;
    const double dx = static_cast<double>(root[end * 2]) - root[first * 2];
    const double dy = static_cast<double>(root[end * 2 + 1]) - root[first * 2 + 1];
    if (!std::isfinite(dx) || !std::isfinite(dy)) return kNaN;
    return std::hypot(dx - ground[0] * t, dy - ground[1] * t);
  });
  summarise(a, options.outlier_ratio);
  return a;
}

}  // namespace quadmotion::gait
