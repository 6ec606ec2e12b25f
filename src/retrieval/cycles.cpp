// Gait events from hoof trajectories: see include/quadmotion/cycles.hpp for the contract.
#include "quadmotion/cycles.hpp"

#include <algorithm>
#include <cassert>
#include <cctype>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "quadmotion/cycle_events.hpp"
#include "quadmotion/error.hpp"

namespace quadmotion::retrieval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Contact state of one frame.
enum State : int8_t { kUnknown = -1, kSwing = 0, kContact = 1 };

// q-quantile (0..1) of the finite values, NaN when there are none. Nearest rank on a sorted copy.
double quantile(std::vector<double> v, double q) {
  std::erase_if(v, [](double x) { return !std::isfinite(x); });
  if (v.empty()) return kNaN;
  size_t k = static_cast<size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// Bridges interior NaN runs of at most `max_gap` frames by linear interpolation, in place.
// Runs touching either end, and longer runs, stay NaN.
void bridge_gaps(std::vector<double>& x, int64_t max_gap) {
  const int64_t n = static_cast<int64_t>(x.size());
  int64_t f = 0;
  while (f < n) {
    if (!std::isnan(x[f])) {
      ++f;
      continue;
    }
    int64_t g = f;
    while (g < n && std::isnan(x[g])) ++g;
    // NaN run [f, g)
    if (f > 0 && g < n && g - f <= max_gap) {
      const double a = x[f - 1], b = x[g];
      for (int64_t i = f; i < g; ++i)
        x[i] = a + (b - a) * static_cast<double>(i - f + 1) / static_cast<double>(g - f + 1);
    }
    f = g;
  }
}

// Local linear least-squares fit over [f - w, f + w] (finite samples only): fitted value and
// slope (per frame) at f. Both NaN when fewer than 3 samples, or the sample at f is missing.
void local_linear(const std::vector<double>& x, int64_t w, std::vector<double>& value,
                  std::vector<double>& slope) {
  const int64_t n = static_cast<int64_t>(x.size());
  value.assign(x.size(), kNaN);
  slope.assign(x.size(), kNaN);
  for (int64_t f = 0; f < n; ++f) {
    if (std::isnan(x[f])) continue;
    double s0 = 0, s1 = 0, s2 = 0, sx = 0, stx = 0;
    for (int64_t i = std::max<int64_t>(0, f - w); i <= std::min(n - 1, f + w); ++i) {
      if (std::isnan(x[i])) continue;
      const double t = static_cast<double>(i - f);
      s0 += 1;
      s1 += t;
      s2 += t * t;
      sx += x[i];
      stx += t * x[i];
    }
    const double den = s0 * s2 - s1 * s1;
    if (s0 < 3 || den <= 0) continue;
    const double b = (s0 * stx - s1 * sx) / den;
    slope[f] = b;
    value[f] = (sx - b * s1) / s0;
  }
}

// Sets runs of `from` shorter than `min_len` to `to` when the run lies strictly between two
// frames whose state is `to` (or, with `any_neighbour`, whatever lies around it).
void clean_runs(std::vector<int8_t>& s, int8_t from, int8_t to, int64_t min_len, bool any_neighbour) {
  const int64_t n = static_cast<int64_t>(s.size());
  int64_t f = 0;
  while (f < n) {
    if (s[f] != from) {
      ++f;
      continue;
    }
    int64_t g = f;
    while (g < n && s[g] == from) ++g;
    const bool enclosed = f > 0 && g < n && s[f - 1] == to && s[g] == to;
    if (g - f < min_len && (enclosed || any_neighbour)) std::fill(s.begin() + f, s.begin() + g, to);
    f = g;
  }
}

nlohmann::json stats_json(const StrideStats& s, nlohmann::json j) {
  j["strides"] = s.strides;
  j["mean_s"] = s.mean_s;
  j["sd_s"] = s.sd_s;
  j["cv"] = s.cv;
  j["frequency_hz"] = s.frequency_hz;
  return j;
}

nlohmann::json spans_json(const std::vector<FrameSpan>& spans) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& s : spans) a.push_back({s.first, s.last});
  return a;
}

}  // namespace

int parse_hoof(const std::string& name) {
  std::string s = name;
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (s.rfind("hoof_", 0) == 0) s = s.substr(5);
  for (int h = 0; h < 4; ++h)
    if (s == kHoofNames[h]) return h;
  throw InvalidArgument("unknown hoof '" + name + "': expected lf, rf, lh or rh");
}

bool CycleOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (reference_hoof < 0 || reference_hoof > 3) return fail("reference_hoof must be 0..3 (lf, rf, lh, rh)");
  if (!(smoothing_seconds >= 0 && smoothing_seconds <= 1)) return fail("smoothing_seconds must be in [0, 1]");
  if (!(height_tolerance_mm >= 0) || !(height_fraction >= 0 && height_fraction < 1))
    return fail("height_tolerance_mm must be >= 0 and height_fraction in [0, 1)");
  if (!(speed_tolerance_mm_s >= 0) || !(speed_fraction >= 0 && speed_fraction < 1))
    return fail("speed_tolerance_mm_s must be >= 0 and speed_fraction in [0, 1)");
  if (height_tolerance_mm == 0 && height_fraction == 0) return fail("height tolerance is zero");
  if (speed_tolerance_mm_s == 0 && speed_fraction == 0) return fail("speed tolerance is zero");
  if (!(min_swing_seconds >= 0 && min_contact_seconds >= 0 && max_gap_seconds >= 0))
    return fail("min_swing_seconds, min_contact_seconds and max_gap_seconds must be >= 0");
  if (!(strike_tolerance_mm > 0)) return fail("strike_tolerance_mm must be > 0");
  return true;
}

StrideStats stride_stats(const std::vector<FrameSpan>& cycles, double fps) {
  StrideStats s;
  s.strides = static_cast<int>(cycles.size());
  if (cycles.empty() || fps <= 0) return s;
  double sum = 0;
  for (const auto& c : cycles) sum += static_cast<double>(c.length()) / fps;
  s.mean_s = sum / s.strides;
  double ss = 0;
  for (const auto& c : cycles) ss += std::pow(static_cast<double>(c.length()) / fps - s.mean_s, 2);
  s.sd_s = s.strides > 1 ? std::sqrt(ss / (s.strides - 1)) : 0.0;
  s.cv = s.mean_s > 0 ? s.sd_s / s.mean_s : 0.0;
  s.frequency_hz = s.mean_s > 0 ? 1.0 / s.mean_s : 0.0;
  return s;
}

namespace {

// Smoothed height and horizontal velocity (mm, mm/s) of the four hooves, and the 3-frame
// mean height the strike refinement uses.
struct HoofSignals {
  std::array<std::vector<double>, 4> z, vx, vy, zl;
};

HoofSignals hoof_signals(const Motion& motion, const RoleIndices& roles, const CycleOptions& options,
                         int64_t half, int64_t max_gap) {
  const int64_t n = motion.num_frames;
  const double fps = motion.fps;
  HoofSignals sig;
  auto& [z, vx, vy, zl] = sig;
  for (int h = 0; h < 4; ++h) {
    const int m = roles.hooves[h];
    std::array<std::vector<double>, 3> raw;
    for (int a = 0; a < 3; ++a) {
      raw[a].resize(static_cast<size_t>(n));
      for (int64_t f = 0; f < n; ++f) raw[a][f] = motion.at(f, m)[a];
      bridge_gaps(raw[a], max_gap);
    }
    std::vector<double> value, slope;
    local_linear(raw[0], half, value, slope);
    vx[h] = slope;
    local_linear(raw[1], half, value, slope);
    vy[h] = slope;
    local_linear(raw[2], half, z[h], slope);
    // No smoothing asked for: the contact test reads the heights as recorded (velocities
    // still come from the 3-frame fit).
    if (options.smoothing_seconds == 0)
      for (int64_t f = 0; f < n; ++f)
        if (!std::isnan(z[h][f])) z[h][f] = raw[2][f];
    zl[h].assign(static_cast<size_t>(n), kNaN);
    for (int64_t f = 0; f < n; ++f) {
      if (std::isnan(raw[2][f])) continue;
      double sum = 0;
      int cnt = 0;
      for (int64_t i = std::max<int64_t>(0, f - 1); i <= std::min(n - 1, f + 1); ++i)
        if (!std::isnan(raw[2][i])) sum += raw[2][i], ++cnt;
      zl[h][f] = sum / cnt;
    }
    for (int64_t f = 0; f < n; ++f) {
      vx[h][f] *= fps;
      vy[h][f] *= fps;
      // A sample is known only when all three axes are.
      if (std::isnan(vx[h][f]) || std::isnan(vy[h][f])) z[h][f] = kNaN;
    }
  }
  return sig;
}

// Floor level and contact height limit per hoof (recorded in out.hooves); returns the limits.
std::array<double, 4> height_limits(const HoofSignals& sig, const CycleOptions& options, TrialCycles& out) {
  std::array<double, 4> hlim{};
  for (int h = 0; h < 4; ++h) {
    auto& hc = out.hooves[h];
    hc.floor_mm = quantile(sig.z[h], 0.05);
    const double swing_height = quantile(sig.z[h], 0.95) - hc.floor_mm;
    hc.height_threshold_mm = std::max(options.height_tolerance_mm, options.height_fraction * swing_height);
    hlim[h] = hc.floor_mm + hc.height_threshold_mm;
  }
  return hlim;
}

double residual_speed(const HoofSignals& sig, const TrialCycles& out, int h, int64_t f) {
  return std::hypot(sig.vx[h][f] - out.belt_velocity_mm_s[0], sig.vy[h][f] - out.belt_velocity_mm_s[1]);
}

// Contact speed limits per hoof against the current belt velocity (recorded in out.hooves).
void speed_limits(const HoofSignals& sig, const CycleOptions& options, TrialCycles& out,
                  std::array<double, 4>& vlim) {
  const int64_t n = out.frames;
  for (int h = 0; h < 4; ++h) {
    std::vector<double> r(static_cast<size_t>(n), kNaN);
    for (int64_t f = 0; f < n; ++f)
      if (!std::isnan(sig.z[h][f])) r[f] = residual_speed(sig, out, h, f);
    const double swing_speed = quantile(std::move(r), 0.95);
    vlim[h] = std::max(options.speed_tolerance_mm_s, options.speed_fraction * swing_speed);
    out.hooves[h].speed_threshold_mm_s = vlim[h];
  }
}

// Belt velocity: component-wise median of the velocity of low hooves (pooled), refined once
// over the frames that also pass the speed test against the first estimate (zero overground).
// Sets out.belt_velocity_mm_s and returns the speed limits against it.
std::array<double, 4> belt_and_speed_limits(const HoofSignals& sig, const std::array<double, 4>& hlim,
                                            const CycleOptions& options, TrialCycles& out) {
  const int64_t n = out.frames;
  std::array<double, 4> vlim{};
  if (!options.overground) {
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<double> bx, by;
      for (int h = 0; h < 4; ++h)
        for (int64_t f = 0; f < n; ++f) {
          if (std::isnan(sig.z[h][f]) || sig.z[h][f] > hlim[h]) continue;
          if (pass == 1 && residual_speed(sig, out, h, f) > vlim[h]) continue;
          bx.push_back(sig.vx[h][f]);
          by.push_back(sig.vy[h][f]);
        }
      if (bx.empty()) break;
      out.belt_velocity_mm_s = {quantile(bx, 0.5), quantile(by, 0.5)};
      speed_limits(sig, options, out, vlim);
    }
  }
  speed_limits(sig, options, out, vlim);
  return vlim;
}

// One hoof's contacts, refined strikes and cycles from its contact/swing states.
void hoof_events(const HoofSignals& sig, int h, double hlim, double vlim, const CycleOptions& options,
                 TrialCycles& out) {
  const int64_t n = out.frames;
  const double fps = out.fps;
  const int64_t min_swing = std::llround(options.min_swing_seconds * fps);
  const int64_t min_contact = std::llround(options.min_contact_seconds * fps);
  const auto& zl = sig.zl;
  auto& hc = out.hooves[h];
  std::vector<int8_t> s(static_cast<size_t>(n), kUnknown);
  for (int64_t f = 0; f < n; ++f) {
    if (std::isnan(sig.z[h][f])) continue;
    s[f] = (sig.z[h][f] <= hlim && residual_speed(sig, out, h, f) <= vlim) ? kContact : kSwing;
  }
  clean_runs(s, kSwing, kContact, min_swing, false);
  clean_runs(s, kContact, kSwing, min_contact, true);
  // The cleaning may leave a short contact beside unknown frames set to swing; that is fine.

  const int64_t max_back = std::max<int64_t>(1, std::llround(0.1 * fps));
  for (int64_t f = 0; f < n;) {
    if (s[f] != kContact) {
      ++f;
      continue;
    }
    int64_t g = f;
    while (g < n && s[g] == kContact) ++g;
    int64_t first = f;
    if (f > 0 && s[f - 1] == kSwing) {
      // Refine the strike: stance level from the first half of the contact, then the first
      // frame of the run within strike_tolerance_mm of it that leads into the contact. The
      // walk back keeps at least one swing frame before the strike.
      std::vector<double> head(zl[h].begin() + f,
                               zl[h].begin() + std::min(g, f + std::max<int64_t>(3, (g - f) / 2)));
      const double lim = options.refine_strikes ? quantile(std::move(head), 0.5) + options.strike_tolerance_mm
                                                : kNaN;  // NaN: both walks below stop at once
      while (std::isfinite(lim) && first - 2 >= 0 && f - (first - 1) <= max_back && s[first - 2] == kSwing &&
             zl[h][first - 1] <= lim) {
        s[first - 1] = kContact;
        --first;
      }
      while (std::isfinite(lim) && first < g - 1 && !(zl[h][first] <= lim)) s[first++] = kSwing;
      hc.strikes.push_back(first);
    }
    hc.contacts.push_back({first, g - 1});
    f = g;
  }
  for (size_t i = 0; i + 1 < hc.strikes.size(); ++i) {
    const int64_t a = hc.strikes[i], b = hc.strikes[i + 1];
    if (std::any_of(s.begin() + a, s.begin() + b, [](int8_t v) { return v == kUnknown; })) continue;
    hc.cycles.push_back({a, b - 1});
  }
  hc.stats = stride_stats(hc.cycles, fps);
}

}  // namespace

TrialCycles detect_cycles(const Motion& motion, const RoleIndices& roles, const CycleOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("cycles: " + error);
  if (!(motion.fps > 0)) throw InvalidArgument("cycles: motion '" + motion.meta.name + "' has no frame rate");
  for (int h = 0; h < 4; ++h)
    if (roles.hooves[h] < 0 || roles.hooves[h] >= motion.num_markers())
      throw InvalidArgument("cycles: motion '" + motion.meta.name + "' has no marker for hoof " +
                            kHoofNames[h]);

  const double fps = motion.fps;
  const int64_t half = std::max<int64_t>(1, std::llround(options.smoothing_seconds * fps / 2));
  const int64_t max_gap = std::llround(options.max_gap_seconds * fps);

  TrialCycles out;
  out.trial = motion.meta.name;
  out.label = motion.meta.label;
  out.fps = fps;
  out.frames = motion.num_frames;
  out.reference_hoof = options.reference_hoof;
  for (int h = 0; h < 4; ++h) {
    out.hooves[h].hoof = kHoofNames[h];
    out.hooves[h].marker = motion.markers[roles.hooves[h]];
  }

  const HoofSignals sig = hoof_signals(motion, roles, options, half, max_gap);
  const std::array<double, 4> hlim = height_limits(sig, options, out);
  const std::array<double, 4> vlim = belt_and_speed_limits(sig, hlim, options, out);
  for (int h = 0; h < 4; ++h) hoof_events(sig, h, hlim[h], vlim[h], options, out);
  out.stride = out.hooves[out.reference_hoof].stats;
  return out;
}

std::vector<Annotation> TrialCycles::to_annotations() const {
  std::vector<Annotation> a;
  for (const auto& hc : hooves) {
    auto add = [&](int64_t first, int64_t last, const char* kind) {
      Annotation x;
      x.trial = trial_id;
      x.first = first;
      x.last = last;
      x.kind = kind;
      x.label = hc.hoof;
      x.source = "cycles";
      a.push_back(std::move(x));
    };
    for (const auto& c : hc.contacts) add(c.first, c.last, "contact");
    for (int64_t s : hc.strikes) add(s, s, "strike");
    for (const auto& c : hc.cycles) add(c.first, c.last, "cycle");
  }
  return a;
}

std::string TrialCycles::to_json() const {
  nlohmann::json j = {{"trial_id", trial_id},
                      {"trial", trial},
                      {"label", label},
                      {"fps", fps},
                      {"frames", frames},
                      {"belt_velocity_mm_s", {belt_velocity_mm_s[0], belt_velocity_mm_s[1]}},
                      {"reference_hoof", kHoofNames[reference_hoof]}};
  j = stats_json(stride, j);
  j["hooves"] = nlohmann::json::array();
  for (const auto& hc : hooves) {
    nlohmann::json h = {{"hoof", hc.hoof},
                        {"marker", hc.marker},
                        {"floor_mm", hc.floor_mm},
                        {"height_threshold_mm", hc.height_threshold_mm},
                        {"speed_threshold_mm_s", hc.speed_threshold_mm_s},
                        {"contacts", spans_json(hc.contacts)},
                        {"strikes", hc.strikes},
                        {"cycles", spans_json(hc.cycles)}};
    j["hooves"].push_back(stats_json(hc.stats, h));
  }
  return j.dump();
}

std::vector<TrialCycles> detect_cycles(Database& db, const CycleOptions& options,
                                       const std::vector<int64_t>& trial_ids, bool store) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("cycles: " + error);
  std::vector<int64_t> ids = trial_ids;
  if (ids.empty())
    for (const auto& t : db.trials()) ids.push_back(t.id);

  std::vector<TrialCycles> results;
  for (int64_t id : ids) {
    const TrialInfo info = db.trial(id);
    const Motion motion = db.load(id);
    MarkerSet set;
    bool found = false;
    try {
      set = resolve_markerset(info.markerset);
      found = true;
    } catch (const Error&) {
      if (auto d = detect_markerset(info.markers)) {
        set = *d;
        found = true;
      }
    }
    if (!found)
      throw InvalidArgument(
          "cycles: trial '" + info.name + "' has marker set '" + info.markerset +
          "', which is neither built in nor detectable from its markers" +
          (info.markerset == "other" ? " (markers without roles: cycles need the hoof roles)" : ""));
    TrialCycles r = detect_cycles(motion, resolve_roles(set, motion), options);
    r.trial_id = id;
    r.trial = info.name;
    r.label = info.label;
    results.push_back(std::move(r));
  }
  if (store) {
    Database::Transaction tx(db);
    for (const auto& r : results) {
      for (const char* kind : {"strike", "contact", "cycle"})
        db.remove_annotations(r.trial_id, kind, "cycles");
      db.add_annotations(r.to_annotations());
    }
    tx.commit();
  }
  return results;
}

std::vector<Annotation> stored_cycles(const Database& db, int64_t trial_id, const std::string& hoof) {
  std::vector<Annotation> all = db.annotations(trial_id, "cycle");
  std::erase_if(all, [&](const Annotation& a) { return a.label != hoof; });
  const bool have_detected =
      std::any_of(all.begin(), all.end(), [](const Annotation& a) { return a.source == "cycles"; });
  if (have_detected)
    std::erase_if(all, [](const Annotation& a) { return a.source != "cycles"; });
  else if (!all.empty()) {
    // Without detected cycles use one source only (the first found), so that two annotators'
    // versions of the same strides are not counted twice.
    const std::string src = all.front().source;
    std::erase_if(all, [&](const Annotation& a) { return a.source != src; });
  }
  std::sort(all.begin(), all.end(),
            [](const Annotation& a, const Annotation& b) { return a.first < b.first; });
  return all;
}

std::vector<MotionEvent> hoof_events(const TrialCycles& c, int64_t first_frame) {
  std::vector<MotionEvent> out;
  if (!(c.fps > 0)) return out;
  auto time = [&](int64_t f) { return static_cast<double>(first_frame - 1 + f) / c.fps; };
  for (size_t h = 0; h < c.hooves.size(); ++h) {
    const HoofCycles& hc = c.hooves[h];
    const std::string context = (h == 0 || h == 2) ? "Left" : "Right";
    const std::string description = std::string("hoof ") + kHoofNames[h];
    for (int64_t s : hc.strikes) out.push_back({"Foot Strike", context, description, "", time(s)});
    for (const FrameSpan& k : hc.contacts)
      if (k.last + 1 < c.frames) out.push_back({"Foot Off", context, description, "", time(k.last + 1)});
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const MotionEvent& a, const MotionEvent& b) { return a.time_s < b.time_s; });
  return out;
}

}  // namespace quadmotion::retrieval
