// Gait measures per stride from detected contacts: see include/quadmotion/gait.hpp.
#include "quadmotion/gait.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>

#include "quadmotion/error.hpp"
#include "strides.hpp"

namespace quadmotion::gait {
namespace {

double median(std::vector<double> v) {
  std::erase_if(v, [](double x) { return !std::isfinite(x); });
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double robinson(double left, double right) {
  const double mean = 0.5 * (left + right);
  return mean > 0 ? 100.0 * (left - right) / mean : kNaN;
}

// The contact of `h` whose strike lies nearest to `expected` within [expected - half,
// expected + half), or nullptr.
const retrieval::FrameSpan* contact_near(const retrieval::HoofCycles& h, double expected, double half) {
  const retrieval::FrameSpan* best = nullptr;
  double best_d = half;
  for (int64_t s : h.strikes) {
    const double d = std::abs(static_cast<double>(s) - expected);
    if (d >= best_d && !(d == best_d && static_cast<double>(s) < expected)) continue;
    if (static_cast<double>(s) >= expected + half) continue;
    for (const auto& c : h.contacts)
      if (c.first == s) {
        best = &c;
        best_d = d;
      }
  }
  return best;
}

// The hoof's measures in the stride [first, last]: its strike nearest to the stride start
// plus its typical phase (`phase0`, a fraction of the stride), the stance that starts there
// and the swing up to its next strike (which must be observed). A hoof that strikes just
// before the reference hoof (phase near 1) thus keeps one strike per stride.
HoofStride hoof_in_stride(const retrieval::HoofCycles& h, int64_t first, int64_t last, double phase0,
                          double fps) {
  HoofStride out;
  const double frames = static_cast<double>(last - first + 1);
  const retrieval::FrameSpan* c = contact_near(h, static_cast<double>(first) + phase0 * frames, 0.5 * frames);
  if (!c) return out;
  out.strike = c->first;
  out.phase = static_cast<double>(c->first - first) / frames;
  out.stance_s = static_cast<double>(c->length()) / fps;
  auto next = std::upper_bound(h.strikes.begin(), h.strikes.end(), c->last);
  if (next == h.strikes.end()) return out;
  // The swing is observed only when the hoof's cycle from this strike is complete (no unknown
  // frames): detect_cycles lists such cycles.
  const bool complete = std::any_of(h.cycles.begin(), h.cycles.end(), [&](const retrieval::FrameSpan& cy) {
    return cy.first == c->first && cy.last == *next - 1;
  });
  if (!complete) return out;
  out.swing_s = static_cast<double>(*next - c->last - 1) / fps;
  out.duty = out.stance_s / (out.stance_s + out.swing_s);
  return out;
}

// Circular mean direction (in [0, 1)) of phases, NaN without finite values.
double circular_mean(const std::vector<double>& phases) {
  double c = 0, s = 0;
  int n = 0;
  for (double p : phases)
    if (std::isfinite(p)) c += std::cos(2 * M_PI * p), s += std::sin(2 * M_PI * p), ++n;
  if (n == 0) return kNaN;
  const double a = std::atan2(s, c) / (2 * M_PI);
  return a - std::floor(a);
}

// Statistics of phases: each unwrapped to within half a stride of their circular mean, the
// mean wrapped back into [0, 1).
Stat phase_stat(std::vector<double> phases) {
  const double centre = circular_mean(phases);
  for (double& p : phases)
    if (std::isfinite(p)) p = centre + std::remainder(p - centre, 1.0);
  Stat st = stat(phases);
  if (std::isfinite(st.mean)) st.mean -= std::floor(st.mean);
  st.cv = kNaN;  // not meaningful for a circular quantity
  return st;
}

// Horizontal displacement (x, y) of marker m from frame a to frame b, NaN when unknown.
std::array<double, 2> displacement(const Motion& motion, int m, int64_t a, int64_t b) {
  if (m < 0 || b >= motion.num_frames) return {kNaN, kNaN};
  const float* p = motion.at(a, m);
  const float* q = motion.at(b, m);
  return {static_cast<double>(q[0]) - p[0], static_cast<double>(q[1]) - p[1]};
}

}  // namespace

std::string cue_name(ContactCue cue) { return cue == ContactCue::kHeight ? "height" : "height+speed"; }

ContactCue parse_cue(const std::string& name) {
  if (name == "height") return ContactCue::kHeight;
  if (name == "height+speed" || name == "height-speed") return ContactCue::kHeightAndSpeed;
  throw InvalidArgument("gait: unknown contact cue '" + name + "' (expected height or height+speed)");
}

bool GaitOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (reference_hoof < 0 || reference_hoof > 3) return fail("reference hoof must be lf, rf, lh or rh");
  if (!(height_tolerance_mm >= 0) || !(height_fraction >= 0 && height_fraction < 1) ||
      (height_tolerance_mm == 0 && height_fraction == 0))
    return fail("height tolerance must be >= 0 mm and the height fraction in [0, 1), not both zero");
  if (!std::isnan(belt_speed_mm_s) && !(belt_speed_mm_s > 0 && std::isfinite(belt_speed_mm_s)))
    return fail("belt speed must be > 0 (or not given)");
  if (!(outlier_ratio > 1)) return fail("outlier ratio must be > 1");
  if (!(min_swing_seconds >= 0 && min_contact_seconds >= 0 && max_gap_seconds >= 0))
    return fail("minimum swing, minimum contact and maximum gap must be >= 0 s");
  return true;
}

retrieval::CycleOptions GaitOptions::cycle_options() const {
  retrieval::CycleOptions c;  // height+speed: the `cycles` command's detector
  c.reference_hoof = reference_hoof;
  c.overground = overground;
  c.min_swing_seconds = min_swing_seconds;
  c.min_contact_seconds = min_contact_seconds;
  c.max_gap_seconds = max_gap_seconds;
  if (cue == ContactCue::kHeight) {
    // The recorded heights against a plain threshold: no smoothing, no limit on the hoof's
    // speed relative to the ground, no strike refinement.
    c.smoothing_seconds = 0;
    c.height_tolerance_mm = height_tolerance_mm;
    c.height_fraction = height_fraction;
    c.speed_tolerance_mm_s = std::numeric_limits<double>::infinity();
    c.refine_strikes = false;
  }
  return c;
}

Stat stat(const std::vector<double>& values) {
  Stat s;
  double sum = 0;
  for (double v : values)
    if (std::isfinite(v)) sum += v, ++s.n;
  if (s.n == 0) return s;
  s.mean = sum / s.n;
  double ss = 0;
  for (double v : values)
    if (std::isfinite(v)) ss += (v - s.mean) * (v - s.mean);
  s.sd = s.n > 1 ? std::sqrt(ss / (s.n - 1)) : 0.0;
  s.cv = s.mean != 0 ? s.sd / std::abs(s.mean) : kNaN;
  return s;
}

void summarise(GaitAnalysis& a, double outlier_ratio) {
  std::vector<double> durations;
  for (const auto& s : a.strides) durations.push_back(s.duration_s);
  const double med = median(durations);
  for (auto& s : a.strides) {
    s.outlier = false;
    s.outlier_reason.clear();
    if (s.duration_s > outlier_ratio * med || s.duration_s < med / outlier_ratio) {
      s.outlier = true;
      s.outlier_reason =
          fmt::format("duration {:.3f} s outside [{:.3f}, {:.3f}] s (median / {:g}, x {:g})", s.duration_s,
                      med / outlier_ratio, med * outlier_ratio, outlier_ratio, outlier_ratio);
      continue;
    }
    for (int h = 0; h < 4; ++h)
      if (s.hooves[h].strike < 0 && !s.truncated) {
        s.outlier = true;
        s.outlier_reason = fmt::format("hoof {}: no strike in the stride", retrieval::kHoofNames[h]);
        break;
      }
  }

  GaitSummary& g = a.summary;
  g = GaitSummary{};
  g.strides = static_cast<int>(a.strides.size());
  std::vector<double> dur, freq, len;
  std::array<std::vector<double>, 4> stance, swing, duty, phase;
  std::vector<double> rf_lf, rh_lh;
  for (const auto& s : a.strides) {
    if (s.outlier) continue;
    ++g.used;
    dur.push_back(s.duration_s);
    freq.push_back(s.frequency_hz);
    len.push_back(s.length_mm);
    for (int h = 0; h < 4; ++h) {
      stance[h].push_back(s.hooves[h].stance_s);
      swing[h].push_back(s.hooves[h].swing_s);
      duty[h].push_back(s.hooves[h].duty);
      phase[h].push_back(s.hooves[h].phase);
    }
    // Right after left, wrapped into [0, 1).
    auto after = [](double right, double left) {
      double d = right - left;
      return d - std::floor(d);
    };
    rf_lf.push_back(after(s.hooves[1].phase, s.hooves[0].phase));
    rh_lh.push_back(after(s.hooves[3].phase, s.hooves[2].phase));
  }
  g.duration_s = stat(dur);
  g.frequency_hz = stat(freq);
  g.length_mm = stat(len);
  for (int h = 0; h < 4; ++h) {
    g.stance_s[h] = stat(stance[h]);
    g.swing_s[h] = stat(swing[h]);
    g.duty[h] = stat(duty[h]);
    g.phase[h] = phase_stat(phase[h]);
  }
  g.si_stance_fore = robinson(g.stance_s[0].mean, g.stance_s[1].mean);
  g.si_stance_hind = robinson(g.stance_s[2].mean, g.stance_s[3].mean);
  g.si_duty_fore = robinson(g.duty[0].mean, g.duty[1].mean);
  g.si_duty_hind = robinson(g.duty[2].mean, g.duty[3].mean);
  g.rf_after_lf = phase_stat(rf_lf).mean;
  g.rh_after_lh = phase_stat(rh_lh).mean;
}

void build_strides(GaitAnalysis& a, const retrieval::TrialCycles& tc,
                   const std::function<double(int64_t, int64_t)>& length) {
  const auto& ref = tc.hooves[a.reference_hoof];
  // Each hoof's typical phase: the circular mean of its strikes' phases inside the strides.
  std::array<double, 4> phase0{};
  for (int h = 0; h < 4; ++h) {
    std::vector<double> phases;
    for (const auto& cy : ref.cycles)
      for (int64_t s : tc.hooves[h].strikes)
        if (s >= cy.first && s <= cy.last)
          phases.push_back(static_cast<double>(s - cy.first) / static_cast<double>(cy.length()));
    phase0[h] = phases.empty() ? 0.0 : circular_mean(phases);
  }
  for (const auto& cy : ref.cycles) {
    assert(cy.last >= cy.first);
    Stride s;
    s.first = cy.first;
    s.last = cy.last;
    s.start_s = static_cast<double>(cy.first) / a.fps;
    s.duration_s = static_cast<double>(cy.length()) / a.fps;
    s.frequency_hz = 1.0 / s.duration_s;
    s.length_mm = length(cy.first, cy.last);
    const double frames = static_cast<double>(cy.length());
    for (int h = 0; h < 4; ++h) {
      s.hooves[h] = hoof_in_stride(tc.hooves[h], cy.first, cy.last, phase0[h], a.fps);
      // A strike expected within half a stride of either end of the recording may lie outside it.
      const double expected = static_cast<double>(cy.first) + phase0[h] * frames;
      if (s.hooves[h].strike < 0 && (expected - 0.5 * frames < 0 || expected + 0.5 * frames > a.frames - 1))
        s.truncated = true;
    }
    a.strides.push_back(std::move(s));
  }
  for (int h = 0; h < 4; ++h) a.contacts[h] = tc.hooves[h].contacts;
}

GaitAnalysis analyse_gait(const Motion& motion, const RoleIndices& roles, const GaitOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("gait: " + error);
  const retrieval::TrialCycles tc = retrieval::detect_cycles(motion, roles, options.cycle_options());

  GaitAnalysis a;
  a.trial = motion.meta.name;
  a.label = motion.meta.label;
  a.source = motion.meta.source;
  a.fps = motion.fps;
  a.frames = motion.num_frames;
  a.reference_hoof = options.reference_hoof;
  a.cue = options.cue;
  a.overground = options.overground;
  a.noise_adapted = tc.noise_adapted;
  a.period_s = tc.noise_adapted ? tc.period_s : 0.0;

  // Ground velocity under the stance hooves: the treadmill belt (estimated by the cycles
  // detector from the low hooves; zero overground), or the given belt speed.
  std::array<double, 2> ground = tc.belt_velocity_mm_s;
  if (options.overground) ground = {0.0, 0.0};
  const bool given = !std::isnan(options.belt_speed_mm_s);
  a.belt_speed_mm_s = given ? options.belt_speed_mm_s : std::hypot(ground[0], ground[1]);
  const double fps = motion.fps;
  build_strides(a, tc, [&](int64_t first, int64_t last) {
    const double t = static_cast<double>(last - first + 1) / fps;
    if (given) return options.belt_speed_mm_s * t;
    // Travel over the ground: the body's displacement relative to the ground under it.
    const auto d = displacement(motion, roles.root, first, last + 1 < motion.num_frames ? last + 1 : last);
    if (!std::isfinite(d[0]) || !std::isfinite(d[1])) return kNaN;
    return std::hypot(d[0] - ground[0] * t, d[1] - ground[1] * t);
  });
  summarise(a, options.outlier_ratio);
  return a;
}

std::string GaitAnalysis::to_json() const {
  using nlohmann::json;
  auto num = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  auto stat_json = [&](const Stat& s) {
    return json{{"n", s.n}, {"mean", num(s.mean)}, {"sd", num(s.sd)}, {"cv", num(s.cv)}};
  };
  json j;
  j["trial"] = trial;
  j["label"] = label;
  j["source"] = source;
  j["input"] = input;
  j["fps"] = fps;
  j["frames"] = frames;
  j["reference_hoof"] = retrieval::kHoofNames[reference_hoof];
  j["cue"] = cue_name(cue);
  j["overground"] = overground;
  j["belt_speed_mm_s"] = num(belt_speed_mm_s);
  j["length_unit"] = length_unit;
  j["noise_adapted"] = noise_adapted;
  j["period_s"] = period_s;
  json s;
  s["strides"] = summary.strides;
  s["used"] = summary.used;
  s["duration_s"] = stat_json(summary.duration_s);
  s["frequency_hz"] = stat_json(summary.frequency_hz);
  s["length"] = stat_json(summary.length_mm);
  json hooves = json::object();
  for (int h = 0; h < 4; ++h)
    hooves[retrieval::kHoofNames[h]] = {{"stance_s", stat_json(summary.stance_s[h])},
                                        {"swing_s", stat_json(summary.swing_s[h])},
                                        {"duty", stat_json(summary.duty[h])},
                                        {"phase", stat_json(summary.phase[h])}};
  s["hooves"] = hooves;
  s["symmetry"] = {
      {"si_stance_fore", num(summary.si_stance_fore)}, {"si_stance_hind", num(summary.si_stance_hind)},
      {"si_duty_fore", num(summary.si_duty_fore)},     {"si_duty_hind", num(summary.si_duty_hind)},
      {"rf_after_lf", num(summary.rf_after_lf)},       {"rh_after_lh", num(summary.rh_after_lh)}};
  j["summary"] = s;
  json st = json::array();
  for (const auto& x : strides) {
    json hs = json::object();
    for (int h = 0; h < 4; ++h) {
      const auto& hh = x.hooves[h];
      hs[retrieval::kHoofNames[h]] = {{"strike", hh.strike},
                                      {"stance_s", num(hh.stance_s)},
                                      {"swing_s", num(hh.swing_s)},
                                      {"duty", num(hh.duty)},
                                      {"phase", num(hh.phase)}};
    }
    st.push_back({{"first", x.first},
                  {"last", x.last},
                  {"start_s", x.start_s},
                  {"duration_s", x.duration_s},
                  {"frequency_hz", x.frequency_hz},
                  {"length", num(x.length_mm)},
                  {"truncated", x.truncated},
                  {"outlier", x.outlier},
                  {"outlier_reason", x.outlier_reason},
                  {"hooves", hs}});
  }
  j["strides"] = st;
  json contact_json = json::object();
  for (int h = 0; h < 4; ++h) {
    json c = json::array();
    for (const auto& span : contacts[h]) c.push_back({span.first, span.last});
    contact_json[retrieval::kHoofNames[h]] = c;
  }
  j["contacts"] = contact_json;
  return j.dump(2);
}

std::string GaitAnalysis::to_csv(bool header) const {
  auto num = [](double x) { return std::isfinite(x) ? fmt::format("{:.6g}", x) : std::string(); };
  std::string out;
  if (header)
    out +=
        "trial,stride,first,last,start_s,duration_s,frequency_hz,length,outlier,outlier_reason,hoof,strike,"
        "stance_s,swing_s,duty,phase\n";
  for (size_t i = 0; i < strides.size(); ++i) {
    const Stride& s = strides[i];
    std::string reason = s.outlier_reason;
    std::replace(reason.begin(), reason.end(), ',', ';');
    for (int h = 0; h < 4; ++h) {
      const HoofStride& hh = s.hooves[h];
      out += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", trial, i, s.first, s.last,
                         num(s.start_s), num(s.duration_s), num(s.frequency_hz), num(s.length_mm),
                         s.outlier ? 1 : 0, reason, retrieval::kHoofNames[h],
                         hh.strike >= 0 ? std::to_string(hh.strike) : std::string(), num(hh.stance_s),
                         num(hh.swing_s), num(hh.duty), num(hh.phase));
    }
  }
  return out;
}

}  // namespace quadmotion::gait
