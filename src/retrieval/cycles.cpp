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
  if (!(noise_ratio >= 0 && noise_ratio <= 1)) return fail("noise_ratio must be in [0, 1] (0 = never adapt)");
  if (!(noise_sigmas >= 0 && noise_sigmas <= 10)) return fail("noise_sigmas must be in [0, 10]");
  if (!(smoothing_period >= 0 && smoothing_period <= 0.5))
    return fail("smoothing_period must be in [0, 0.5]");
  if (!(min_swing_period >= 0 && min_swing_period < 1 && min_contact_period >= 0 && min_contact_period < 1))
    return fail("min_swing_period and min_contact_period must be in [0, 1)");
  if (!(min_periodicity >= 0 && min_periodicity <= 1)) return fail("min_periodicity must be in [0, 1]");
  if (!(noisy_height_fraction >= 0 && noisy_height_fraction < 1))
    return fail("noisy_height_fraction must be in [0, 1)");
  if (!(min_stride_period >= 0 && min_stride_period < 1 && max_stride_period > 1))
    return fail("min_stride_period must be in [0, 1) and max_stride_period > 1");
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

// Smoothed height and velocity (mm, mm/s) of the four hooves, and the lightly smoothed height
// the strike refinement uses (mean over +-`half_l` frames).
struct HoofSignals {
  std::array<std::vector<double>, 4> z, vx, vy, vz, zl;
};

HoofSignals hoof_signals(const Motion& motion, const RoleIndices& roles, bool smooth_heights, int64_t half,
                         int64_t half_l, int64_t max_gap) {
  const int64_t n = motion.num_frames;
  const double fps = motion.fps;
  HoofSignals sig;
  auto& [z, vx, vy, vz, zl] = sig;
  for (int h = 0; h < 4; ++h) {
    const int m = roles.hooves[h];
    std::array<std::vector<double>, 3> raw;
    for (int a = 0; a < 3; ++a) {
      raw[a].resize(static_cast<size_t>(n));
      for (int64_t f = 0; f < n; ++f) raw[a][f] = motion.at(f, m)[a];
      bridge_gaps(raw[a], max_gap);
    }
    std::vector<double> value;
    local_linear(raw[0], half, value, vx[h]);
    local_linear(raw[1], half, value, vy[h]);
    local_linear(raw[2], half, z[h], vz[h]);
    // No smoothing asked for: the contact test reads the heights as recorded (velocities
    // still come from the 3-frame fit).
    if (!smooth_heights)
      for (int64_t f = 0; f < n; ++f)
        if (!std::isnan(z[h][f])) z[h][f] = raw[2][f];
    zl[h].assign(static_cast<size_t>(n), kNaN);
    for (int64_t f = 0; f < n; ++f) {
      if (std::isnan(raw[2][f])) continue;
      double sum = 0;
      int cnt = 0;
      for (int64_t i = std::max<int64_t>(0, f - half_l); i <= std::min(n - 1, f + half_l); ++i)
        if (!std::isnan(raw[2][i])) sum += raw[2][i], ++cnt;
      zl[h][f] = sum / cnt;
    }
    for (int64_t f = 0; f < n; ++f) {
      vx[h][f] *= fps;
      vy[h][f] *= fps;
      vz[h][f] *= fps;
      // A sample is known only when all three axes are.
      if (std::isnan(vx[h][f]) || std::isnan(vy[h][f])) z[h][f] = kNaN;
    }
  }
  return sig;
}

// Per-frame height noise of each hoof's marker (mm): a robust standard deviation of the second
// differences of the recorded height. Second differences of white noise are normal with
// variance 6 sigma^2, whose absolute value has its 20% quantile at 0.2533 sd. The low quantile
// reads the stance frames (at least a fifth of a stride in every gait), where a clean hoof
// does not move, so the swing's own curvature at a low frame rate is not taken for noise.
std::array<double, 4> height_noise(const Motion& motion, const RoleIndices& roles) {
  std::array<double, 4> out{};
  for (int h = 0; h < 4; ++h) {
    const int m = roles.hooves[h];
    std::vector<double> d2;
    for (int64_t f = 1; f + 1 < motion.num_frames; ++f) {
      const double v =
          static_cast<double>(motion.at(f - 1, m)[2]) - 2.0 * motion.at(f, m)[2] + motion.at(f + 1, m)[2];
      if (std::isfinite(v)) d2.push_back(std::abs(v));
    }
    const double q = quantile(std::move(d2), 0.2);
    out[h] = std::isfinite(q) ? q / (0.2533 * std::sqrt(6.0)) : 0.0;
  }
  return out;
}

// Stride period (frames) of the hooves' motion and its periodicity: the normalised
// autocorrelation of each hoof's velocity (x, y, z; mean removed), averaged over the hooves,
// at the smallest local maximum within 0.9 of the highest over lags 0.2-4 s (a multiple of
// the period correlates as well as the period; noise at other lags does not). 0 without one.
std::pair<double, double> stride_period(const HoofSignals& sig, double fps) {
  const int64_t n = static_cast<int64_t>(sig.z[0].size());
  const int64_t lo = std::max<int64_t>(2, std::llround(0.2 * fps));
  const int64_t hi = std::min<int64_t>(std::llround(4.0 * fps), n / 2);
  if (hi <= lo + 1) return {0.0, 0.0};
  std::vector<double> r(static_cast<size_t>(hi + 1), 0.0);
  int used = 0;
  for (int h = 0; h < 4; ++h) {
    std::array<std::vector<double>, 3> s = {sig.vx[h], sig.vy[h], sig.vz[h]};
    double energy = 0;
    for (auto& x : s) {
      double sum = 0;
      int64_t cnt = 0;
      for (double v : x)
        if (std::isfinite(v)) sum += v, ++cnt;
      const double mean = cnt > 0 ? sum / static_cast<double>(cnt) : 0.0;
      for (double& v : x) v = std::isfinite(v) ? v - mean : 0.0;
      for (double v : x) energy += v * v;
    }
    if (!(energy > 0)) continue;
    ++used;
    for (int64_t lag = lo - 1; lag <= hi; ++lag) {
      double c = 0;
      for (const auto& x : s)
        for (int64_t f = 0; f + lag < n; ++f) c += x[f] * x[f + lag];
      // Unbiased: each lag's sum has n - lag terms.
      r[lag] += c / energy * static_cast<double>(n) / static_cast<double>(n - lag);
    }
  }
  if (used == 0) return {0.0, 0.0};
  for (double& v : r) v /= used;
  double best = 0;
  for (int64_t lag = lo; lag < hi; ++lag)
    if (r[lag] >= r[lag - 1] && r[lag] >= r[lag + 1]) best = std::max(best, r[lag]);
  if (!(best > 0)) return {0.0, 0.0};
  for (int64_t lag = lo; lag < hi; ++lag)
    if (r[lag] >= r[lag - 1] && r[lag] >= r[lag + 1] && r[lag] >= 0.9 * best)
      return {static_cast<double>(lag), std::min(1.0, r[lag])};
  return {0.0, 0.0};
}

// Per-frame contact height limits (absolute heights, mm) of the four hooves.
using FrameLimits = std::array<std::vector<double>, 4>;

// Floor level and contact height limit per hoof (recorded in out.hooves). The plain
// detector's floor is the 5% quantile of the whole trial. With `period` (frames, > 0; the
// noise-adapted analysis) the floor follows the height's trend: the mean height over one
// period around the frame (a whole period cancels the gait's own rise and fall and keeps a
// drift; near the ends the period inside the recording) plus the 5% quantile of the height
// minus that mean. The limit is at least `min_limit` (mm) per hoof.
FrameLimits height_limits(const HoofSignals& sig, const CycleOptions& options, double period,
                          const std::array<double, 4>& min_limit, double fraction, TrialCycles& out) {
  const int64_t n = out.frames;
  const int64_t len = std::min<int64_t>(n, std::llround(period));
  FrameLimits hlim;
  for (int h = 0; h < 4; ++h) {
    auto& hc = out.hooves[h];
    const std::vector<double>& z = sig.z[h];
    std::vector<double> trend(static_cast<size_t>(n), 0.0);
    if (len > 1) {
      for (int64_t f = 0; f < n; ++f) {
        const int64_t a = std::clamp<int64_t>(f - len / 2, 0, n - len);
        double sum = 0;
        int64_t cnt = 0;
        for (int64_t i = a; i < a + len; ++i)
          if (std::isfinite(z[i])) sum += z[i], ++cnt;
        trend[f] = cnt > 0 ? sum / static_cast<double>(cnt) : kNaN;
      }
    }
    std::vector<double> above(static_cast<size_t>(n), kNaN);
    for (int64_t f = 0; f < n; ++f) above[f] = z[f] - trend[f];
    const double base = quantile(above, 0.05);
    std::vector<double> floor(static_cast<size_t>(n));
    for (int64_t f = 0; f < n; ++f) {
      floor[f] = trend[f] + base;
      above[f] = z[f] - floor[f];
    }
    hc.floor_mm = quantile(floor, 0.5);
    const double swing_height = quantile(std::move(above), 0.95);
    hc.height_threshold_mm = std::max({options.height_tolerance_mm, fraction * swing_height, min_limit[h]});
    hlim[h].resize(static_cast<size_t>(n));
    for (int64_t f = 0; f < n; ++f) hlim[h][f] = floor[f] + hc.height_threshold_mm;
  }
  return hlim;
}

double residual_speed(const HoofSignals& sig, const TrialCycles& out, int h, int64_t f) {
  return std::hypot(sig.vx[h][f] - out.belt_velocity_mm_s[0], sig.vy[h][f] - out.belt_velocity_mm_s[1]);
}

// Contact speed limits per hoof against the current belt velocity (recorded in out.hooves),
// at least `min_limit` (mm/s).
void speed_limits(const HoofSignals& sig, const CycleOptions& options, double min_limit, TrialCycles& out,
                  std::array<double, 4>& vlim) {
  const int64_t n = out.frames;
  for (int h = 0; h < 4; ++h) {
    std::vector<double> r(static_cast<size_t>(n), kNaN);
    for (int64_t f = 0; f < n; ++f)
      if (!std::isnan(sig.z[h][f])) r[f] = residual_speed(sig, out, h, f);
    const double swing_speed = quantile(std::move(r), 0.95);
    vlim[h] = std::max({options.speed_tolerance_mm_s, options.speed_fraction * swing_speed, min_limit});
    out.hooves[h].speed_threshold_mm_s = vlim[h];
  }
}

// Belt velocity: component-wise median of the velocity of low hooves (pooled), refined once
// over the frames that also pass the speed test against the first estimate (zero overground).
// Sets out.belt_velocity_mm_s and returns the speed limits against it.
std::array<double, 4> belt_and_speed_limits(const HoofSignals& sig, const FrameLimits& hlim,
                                            const CycleOptions& options, double min_limit, TrialCycles& out) {
  const int64_t n = out.frames;
  std::array<double, 4> vlim{};
  if (!options.overground) {
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<double> bx, by;
      for (int h = 0; h < 4; ++h)
        for (int64_t f = 0; f < n; ++f) {
          if (std::isnan(sig.z[h][f]) || sig.z[h][f] > hlim[h][f]) continue;
          if (pass == 1 && residual_speed(sig, out, h, f) > vlim[h]) continue;
          bx.push_back(sig.vx[h][f]);
          by.push_back(sig.vy[h][f]);
        }
      if (bx.empty()) break;
      out.belt_velocity_mm_s = {quantile(bx, 0.5), quantile(by, 0.5)};
      speed_limits(sig, options, min_limit, out, vlim);
    }
  }
  speed_limits(sig, options, min_limit, out, vlim);
  return vlim;
}

// The settings of one hoof_events run: minimum run lengths (frames) and strike tolerance (mm).
struct EventSettings {
  int64_t min_swing = 0, min_contact = 0;
  double strike_tolerance_mm = 3.0;
  // Noise-adapted: the stride period (frames; 0 = none) and the strike intervals accepted
  // (fractions of it).
  double period = 0;
  double min_stride = 0, max_stride = 0;
};

// Contacts and refined strikes of one hoof from its cleaned contact/swing states `s` (the
// refinement moves strike frames in `s` too).
void contacts_and_strikes(const HoofSignals& sig, int h, const CycleOptions& options, const EventSettings& es,
                          double fps, std::vector<int8_t>& s, HoofCycles& hc) {
  const int64_t n = static_cast<int64_t>(s.size());
  const auto& zl = sig.zl;
  hc.contacts.clear();
  hc.strikes.clear();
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
      // frame of the run within the strike tolerance of it that leads into the contact. The
      // walk back keeps at least one swing frame before the strike.
      std::vector<double> head(zl[h].begin() + f,
                               zl[h].begin() + std::min(g, f + std::max<int64_t>(3, (g - f) / 2)));
      // NaN without refinement: both walks below stop at once.
      const double lim =
          options.refine_strikes ? quantile(std::move(head), 0.5) + es.strike_tolerance_mm : kNaN;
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
}

// One strike per stride period (the noise-adapted analysis): while two strikes lie closer than
// es.min_stride x the period, one of them is not a touch-down. Of the pair, the one is kept
// whose intervals to the outer neighbours lie nearer to the period: a dropped earlier strike's
// contact becomes swing (a dip in the swing), a dropped later strike's swing before it becomes
// contact (a lift in the stance). Returns whether a strike was dropped.
bool drop_close_strike(std::vector<int8_t>& s, const HoofCycles& hc, const EventSettings& es) {
  const auto& st = hc.strikes;
  const double T = es.period;
  auto off = [&](size_t a, size_t b) { return std::abs(static_cast<double>(st[b] - st[a]) - T); };
  for (size_t i = 0; i + 1 < st.size(); ++i) {
    if (static_cast<double>(st[i + 1] - st[i]) >= es.min_stride * T) continue;
    // Keeping strike i + 1 (dropping i) against keeping strike i (dropping i + 1).
    double keep_second = 0, keep_first = 0;
    if (i > 0) keep_second += off(i - 1, i + 1), keep_first += off(i - 1, i);
    if (i + 2 < st.size()) keep_second += off(i + 1, i + 2), keep_first += off(i, i + 2);
    const bool drop_first = keep_second < keep_first;
    auto contact_of = [&](int64_t strike) {
      for (const auto& c : hc.contacts)
        if (c.first == strike) return c;
      return FrameSpan{strike, strike};
    };
    if (drop_first) {
      const FrameSpan c = contact_of(st[i]);
      std::fill(s.begin() + c.first, s.begin() + c.last + 1, static_cast<int8_t>(kSwing));
    } else {
      const FrameSpan c = contact_of(st[i + 1]);
      int64_t f = c.first - 1;
      while (f >= 0 && s[f] == kSwing) s[f--] = kContact;
    }
    return true;
  }
  return false;
}

// One hoof's contacts, refined strikes and cycles from its contact/swing states.
void hoof_events(const HoofSignals& sig, int h, const std::vector<double>& hlim, double vlim,
                 const CycleOptions& options, const EventSettings& es, TrialCycles& out) {
  const int64_t n = out.frames;
  const double fps = out.fps;
  auto& hc = out.hooves[h];
  std::vector<int8_t> s(static_cast<size_t>(n), kUnknown);
  for (int64_t f = 0; f < n; ++f) {
    if (std::isnan(sig.z[h][f])) continue;
    s[f] = (sig.z[h][f] <= hlim[f] && residual_speed(sig, out, h, f) <= vlim) ? kContact : kSwing;
  }
  clean_runs(s, kSwing, kContact, es.min_swing, false);
  clean_runs(s, kContact, kSwing, es.min_contact, true);
  // The cleaning may leave a short contact beside unknown frames set to swing; that is fine.
  contacts_and_strikes(sig, h, options, es, fps, s, hc);
  if (es.period > 0)
    while (drop_close_strike(s, hc, es)) contacts_and_strikes(sig, h, options, es, fps, s, hc);
  hc.cycles.clear();
  for (size_t i = 0; i + 1 < hc.strikes.size(); ++i) {
    const int64_t a = hc.strikes[i], b = hc.strikes[i + 1];
    if (std::any_of(s.begin() + a, s.begin() + b, [](int8_t v) { return v == kUnknown; })) continue;
    // With a period: an interval of more than max_stride frames holds a missed strike.
    if (es.period > 0 && static_cast<double>(b - a) > es.max_stride * es.period) continue;
    hc.cycles.push_back({a, b - 1});
  }
  hc.stats = stride_stats(hc.cycles, fps);
}

// A hoof strikes twice within half a stride period (frames), or a hoof's cycles leave more
// than half of the strides of the recording unaccounted: the contact state flickered.
bool contradicts_period(const TrialCycles& out, double period) {
  const double expected = static_cast<double>(out.frames) / period;
  for (const auto& hc : out.hooves) {
    for (const auto& c : hc.cycles)
      if (static_cast<double>(c.length()) < 0.5 * period) return true;
    if (static_cast<double>(hc.strikes.size()) < 0.5 * expected - 1) return true;
  }
  return false;
}

// The noise-adapted analysis (CycleOptions::noise_ratio): the stride period from the plain
// signals, then wider smoothing, running floors, limits above the noise and minimum run
// lengths relative to the period.
void detect_noisy(const Motion& motion, const RoleIndices& roles, const CycleOptions& options, double period,
                  int64_t half, int64_t max_gap, TrialCycles& out) {
  assert(period > 0);
  const double fps = motion.fps;
  out.noise_adapted = true;
  out.period_s = period / fps;
  const int64_t wide = std::max<int64_t>(half, std::llround(0.5 * options.smoothing_period * period));
  const HoofSignals sig = hoof_signals(motion, roles, true, wide, wide, max_gap);
  // Noise left after a local linear fit over m = 2 wide + 1 frames: sigma / sqrt(m) in the
  // value, sigma / sqrt(sum t^2) per frame in the slope (x fps; x sqrt 2 for a horizontal speed).
  const double m = static_cast<double>(2 * wide + 1);
  const double st2 = static_cast<double>(wide * (wide + 1) * (2 * wide + 1)) / 3.0;
  std::array<double, 4> hmin{};
  double vmin = 0;
  for (int h = 0; h < 4; ++h) {
    const double noise = out.hooves[h].noise_mm;
    hmin[h] = options.noise_sigmas * noise / std::sqrt(m);
    vmin = std::max(vmin, options.noise_sigmas * noise / std::sqrt(st2) * fps * std::sqrt(2.0));
  }
  const FrameLimits hlim = height_limits(
      sig, options, period, hmin, std::max(options.height_fraction, options.noisy_height_fraction), out);
  const std::array<double, 4> vlim = belt_and_speed_limits(sig, hlim, options, vmin, out);
  EventSettings es;
  es.min_swing = std::llround(options.min_swing_seconds * fps);
  es.min_contact = std::llround(options.min_contact_seconds * fps);
  es.min_swing = std::max<int64_t>(es.min_swing, std::llround(options.min_swing_period * period));
  es.min_contact = std::max<int64_t>(es.min_contact, std::llround(options.min_contact_period * period));
  es.period = period;
  es.min_stride = options.min_stride_period;
  es.max_stride = options.max_stride_period;
  es.strike_tolerance_mm = std::max(options.strike_tolerance_mm, *std::max_element(hmin.begin(), hmin.end()));
  for (int h = 0; h < 4; ++h) hoof_events(sig, h, hlim[h], vlim[h], options, es, out);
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
  const std::array<double, 4> noise = height_noise(motion, roles);
  for (int h = 0; h < 4; ++h) {
    out.hooves[h].hoof = kHoofNames[h];
    out.hooves[h].marker = motion.markers[roles.hooves[h]];
    out.hooves[h].noise_mm = noise[h];
  }

  const HoofSignals sig = hoof_signals(motion, roles, options.smoothing_seconds > 0, half, 1, max_gap);
  const FrameLimits hlim = height_limits(sig, options, 0.0, {}, options.height_fraction, out);
  const std::array<double, 4> vlim = belt_and_speed_limits(sig, hlim, options, 0.0, out);
  EventSettings es;
  es.min_swing = std::llround(options.min_swing_seconds * fps);
  es.min_contact = std::llround(options.min_contact_seconds * fps);
  es.strike_tolerance_mm = options.strike_tolerance_mm;
  for (int h = 0; h < 4; ++h) hoof_events(sig, h, hlim[h], vlim[h], options, es, out);

  // Noisy hooves: the plain answer is kept unless it contradicts the hooves' own periodicity.
  bool noisy = false;
  for (int h = 0; h < 4; ++h)
    noisy = noisy || noise[h] > options.noise_ratio * out.hooves[h].height_threshold_mm;
  if (options.noise_ratio > 0 && noisy) {
    const auto [period, strength] = stride_period(sig, fps);
    out.periodicity = strength;
    if (period > 0 && strength >= options.min_periodicity) {
      out.period_s = period / fps;
      if (contradicts_period(out, period)) {
        TrialCycles adapted = out;
        for (auto& hc : adapted.hooves) {
          hc.contacts.clear();
          hc.strikes.clear();
          hc.cycles.clear();
        }
        adapted.belt_velocity_mm_s = {0.0, 0.0};
        detect_noisy(motion, roles, options, period, half, max_gap, adapted);
        out = std::move(adapted);
      }
    }
  }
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
                      {"reference_hoof", kHoofNames[reference_hoof]},
                      {"noise_adapted", noise_adapted},
                      {"period_s", period_s},
                      {"periodicity", periodicity}};
  j = stats_json(stride, j);
  j["hooves"] = nlohmann::json::array();
  for (const auto& hc : hooves) {
    nlohmann::json h = {{"hoof", hc.hoof},
                        {"marker", hc.marker},
                        {"floor_mm", hc.floor_mm},
                        {"height_threshold_mm", hc.height_threshold_mm},
                        {"speed_threshold_mm_s", hc.speed_threshold_mm_s},
                        {"noise_mm", hc.noise_mm},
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
