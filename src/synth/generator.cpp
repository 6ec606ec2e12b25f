// The synthetic horse: gait table, morphology and the per-frame kinematics of one trial.
// See include/quadmotion/synth.hpp for the model and docs/synth.md for the sources of the
// numbers.
#include <algorithm>
#include <cassert>
#include <cmath>
#include <sstream>

#include "quadmotion/error.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/synth.hpp"
#include "synth/random.hpp"

namespace quadmotion::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kG = 9810.0;  // mm/s^2
constexpr double kDeg = kPi / 180.0;

// sin(pi p) for p in [0, 1] (Bhaskara I's approximation, error < 0.002): the stance
// "load" profile that drives the trunk, evaluated 4 times per frame.
inline double stance_load(double p) {
  const double q = p * (1.0 - p);
  return 16.0 * q / (5.0 - 4.0 * q);
}

// Vertical hoof path in swing, 0 at both ends and 1 at its peak (sigma = 0.4): a cubic
// that leaves the floor steeply at break-over and lands with some vertical speed, so that
// the marker does not hover just above the floor before touch-down.
inline double swing_arc(double s) { return s * (1.0 - s) * (1.6 - s) * (1.0 / 0.288); }

// Minimum-jerk progress 0 -> 1 with zero velocity and acceleration at both ends: the hoof
// leaves and reaches its footprint at rest relative to the ground.
inline double min_jerk(double s) { return s * s * s * (10.0 + s * (-15.0 + 6.0 * s)); }

const GaitPattern kPatterns[] = {
    // walk: lateral sequence LH, LF, RH, RF at quarter-stride intervals, duty ~0.63
    {{0.25, 0.75, 0.0, 0.5}, {0.62, 0.62, 0.60, 0.60}, 0.17, 0.36, {0.046, 0.042}, 0.045, true, 20.0},
    // trot: diagonal pairs (LH+RF, RH+LF) together, half a stride apart, duty ~0.41
    {{0.5, 0.0, 0.0, 0.5}, {0.42, 0.42, 0.38, 0.38}, 0.70, 0.57, {0.082, 0.047}, 0.045, false, -1.5},
    // pace: lateral pairs (LH+LF, RH+RF) together, half a stride apart
    {{0.0, 0.5, 0.0, 0.5}, {0.40, 0.40, 0.40, 0.40}, 0.85, 0.60, {0.070, 0.055}, 0.040, false, 1.5},
    // canter, left lead: RH, then LH+RF, then LF, then suspension
    {{0.25, 0.02, 0.0, 0.72}, {0.38, 0.38, 0.40, 0.40}, 2.00, 0.68, {0.100, 0.070}, 0.040, false, 4.0},
    // transverse gallop, left lead: RH, LH, RF, LF, then suspension
    {{0.45, 0.32, 0.0, 0.88}, {0.30, 0.30, 0.32, 0.32}, 5.00, 0.84, {0.120, 0.090}, 0.035, false, 4.0},
    // tölt: four-beat lateral sequence like the walk, but quick, with duty < 0.5 and always
    // at least one hoof on the ground, and a very steady trunk
    {{0.25, 0.75, 0.0, 0.5}, {0.42, 0.42, 0.46, 0.46}, 0.55, 0.72, {0.120, 0.060}, 0.004, false, 1.0},
};

// Mirrors a pattern left <-> right and re-references it to the (new) LH strike.
GaitPattern mirrored(const GaitPattern& p) {
  GaitPattern m = p;
  m.phase = {p.phase[1], p.phase[0], p.phase[3], p.phase[2]};
  m.duty = {p.duty[1], p.duty[0], p.duty[3], p.duty[2]};
  const double ref = m.phase[2];
  for (double& ph : m.phase) ph = ph - ref - std::floor(ph - ref);
  return m;
}

// A slow wander: sum of two sinusoids with random periods and phases (amplitude = rms).
struct Wander {
  double a1 = 0, w1 = 0, p1 = 0, a2 = 0, w2 = 0, p2 = 0;
  Wander() = default;
  Wander(Rng& rng, double amplitude, double min_period_s, double max_period_s) {
    a1 = amplitude * rng.uniform(0.6, 1.1);
    a2 = amplitude * rng.uniform(0.3, 0.7);
    w1 = 2 * kPi / rng.uniform(min_period_s, max_period_s);
    w2 = 2 * kPi / rng.uniform(min_period_s, max_period_s) * 1.7;
    p1 = rng.uniform(0, 2 * kPi);
    p2 = rng.uniform(0, 2 * kPi);
  }
  double operator()(double t) const { return a1 * std::sin(w1 * t + p1) + a2 * std::sin(w2 * t + p2); }

  // Per-frame evaluation without libm: two phasors rotated by one frame each step. start(dt)
  // positions them at t = 0; value() is the wander at the current frame; step() advances.
  void start(double dt) {
    c1 = std::cos(p1), s1 = std::sin(p1), c2 = std::cos(p2), s2 = std::sin(p2);
    r1c = std::cos(w1 * dt), r1s = std::sin(w1 * dt), r2c = std::cos(w2 * dt), r2s = std::sin(w2 * dt);
  }
  double value() const { return a1 * s1 + a2 * s2; }
  void step() {
    const double n1 = c1 * r1c - s1 * r1s, m1 = s1 * r1c + c1 * r1s;
    const double n2 = c2 * r2c - s2 * r2s, m2 = s2 * r2c + c2 * r2s;
    c1 = n1, s1 = m1, c2 = n2, s2 = m2;
  }

 private:
  double c1 = 1, s1 = 0, c2 = 1, s2 = 0, r1c = 1, r1s = 0, r2c = 1, r2s = 0;
};

// sin and cos of a small angle (|x| < 0.6 rad) by Taylor series to x^9 (error < 1e-9).
inline void small_sincos(double x, double& s, double& c) {
  const double x2 = x * x;
  s = x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0))));
  c = 1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0 * (1.0 - x2 / 90.0))));
}

// sin(2 pi u) to within 0.002 (Bhaskara on each half period): used for the small
// stride-periodic yaw and surge terms.
inline double approx_sin_cycle(double u) {
  u -= std::floor(u);
  return u < 0.5 ? stance_load(2.0 * u) : -stance_load(2.0 * u - 1.0);
}

// One stance of one hoof: strike and lift-off times (s), footprint on the ground (mm, in
// the ground frame) and the lift height of the swing that follows it.
struct Stance {
  double strike = 0, liftoff = 0;
  double x = 0, y = 0;
  double lift = 0;
};

struct Stride {
  double start = 0, period = 0;  // LH strike time and duration
};

}  // namespace

std::string gait_name(Gait g) {
  switch (g) {
    case Gait::kWalk:
      return "walk";
    case Gait::kTrot:
      return "trot";
    case Gait::kPace:
      return "pace";
    case Gait::kCanter:
      return "canter";
    case Gait::kGallop:
      return "gallop";
    case Gait::kTolt:
      return "tolt";
  }
  return "?";
}

Gait parse_gait(const std::string& name) {
  std::string n;
  for (char c : name) n += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (n == "t\xc3\xb6lt" || n == "t\xc3\x96lt") return Gait::kTolt;
  for (Gait g : all_gaits())
    if (gait_name(g) == n) return g;
  throw InvalidArgument("unknown gait '" + name +
                        "', expected one of walk, trot, pace, canter, gallop, tolt");
}

std::vector<Gait> all_gaits() {
  return {Gait::kWalk, Gait::kTrot, Gait::kPace, Gait::kCanter, Gait::kGallop, Gait::kTolt};
}

const GaitPattern& gait_pattern(Gait g) { return kPatterns[static_cast<int>(g)]; }

Subject make_subject(uint64_t seed, int index, int count) {
  Rng rng(mix_seed({seed, 0x5ab1ec7ULL, static_cast<uint64_t>(index)}));
  // Stratify withers heights: a seed-dependent permutation of `count` equal slices of
  // 1.35-1.75 m, one animal per slice, so the first `count` animals differ by design.
  const int n = std::max(count, index + 1);
  std::vector<int> slot(n);
  for (int i = 0; i < n; ++i) slot[i] = i;
  Rng perm(mix_seed({seed, 0x9e77ULL, static_cast<uint64_t>(n)}));
  for (int i = n - 1; i > 0; --i) std::swap(slot[i], slot[perm.next() % static_cast<uint64_t>(i + 1)]);
  const double h = 1350.0 + 400.0 * (slot[index] + rng.uniform(0.15, 0.85)) / n;

  Subject s;
  s.name = std::to_string(index + 1);
  s.name.insert(s.name.begin(), 'H');
  s.withers_height = h;
  // Proportions after the VHDC horse (withers marker 1.30 m: withers-sacrum 0.75 m, fore
  // hooves 0.32 m ahead of the withers, hind hooves just behind the sacrum) and typical
  // conformation ranges (body length ~ height at withers, neck ~ 0.6 h, head ~ 0.4 h).
  s.body_length = h * rng.uniform(0.52, 0.60);
  s.sacrum_drop = h * rng.uniform(-0.02, 0.03);
  s.fore_reach = h * rng.uniform(0.20, 0.26);
  s.hind_reach = h * rng.uniform(0.01, 0.07);
  s.fore_half_width = h * rng.uniform(0.085, 0.105);
  s.hind_half_width = h * rng.uniform(0.095, 0.12);
  s.neck_length = h * rng.uniform(0.58, 0.68);
  s.neck_angle_deg = rng.uniform(30.0, 40.0);
  s.head_length = h * rng.uniform(0.36, 0.42);
  s.head_angle_deg = rng.uniform(55.0, 68.0);
  s.hoof_marker_height = rng.uniform(25.0, 40.0);
  s.action = rng.uniform(0.85, 1.2);
  s.tempo = rng.uniform(0.94, 1.06);
  return s;
}

bool SynthOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (horses < 1) return fail("--horses must be at least 1, found " + std::to_string(horses));
  if (horses > 100000) return fail("--horses must be at most 100000, found " + std::to_string(horses));
  if (gaits.empty()) return fail("--gaits needs at least one gait");
  if (trials < 1) return fail("--trials must be at least 1, found " + std::to_string(trials));
  if (!(seconds > 0) || !std::isfinite(seconds))
    return fail("--seconds must be positive, found " + std::to_string(seconds));
  if (!(fps > 0) || !std::isfinite(fps) || fps > 10000)
    return fail("--fps must be in (0, 10000], found " + std::to_string(fps));
  if (frames_per_trial() < 2) return fail("a trial needs at least 2 frames (seconds x fps)");
  if (frames_per_trial() > 100000000) return fail("a trial may hold at most 1e8 frames");
  if (markerset != "horse14" && markerset != "horse-vhdc")
    return fail("--markerset must be horse14 or horse-vhdc, found '" + markerset + "'");
  if (!(noise_mm >= 0) || !std::isfinite(noise_mm) || noise_mm > 1000)
    return fail("--noise-mm must be in [0, 1000], found " + std::to_string(noise_mm));
  if (!(gaps >= 0) || !(gaps < 1)) return fail("--gaps must be in [0, 1), found " + std::to_string(gaps));
  if (!(curve_radius_m >= 0) || !std::isfinite(curve_radius_m))
    return fail("--curve-radius must be >= 0, found " + std::to_string(curve_radius_m));
  if (curve_radius_m > 0 && !overground) return fail("--curve-radius needs --overground");
  if (curve_radius_m > 0 && curve_radius_m < 3) return fail("--curve-radius must be at least 3 m");
  if (session.empty()) return fail("session name must not be empty");
  return true;
}

int64_t SynthOptions::frames_per_trial() const {
  if (!(seconds > 0) || !(fps > 0) || !std::isfinite(seconds * fps)) return 0;
  return static_cast<int64_t>(std::llround(seconds * fps));
}

namespace {
// The generator places the markers of these built-in sets (by name, in the set's order).
const MarkerSet& synthetic_markerset(const std::string& markerset) {
  if (markerset != "horse14" && markerset != "horse-vhdc")
    throw InvalidArgument("unknown synthetic marker set '" + markerset + "', expected horse14 or horse-vhdc");
  return builtin_markerset(markerset);
}
}  // namespace

std::vector<std::string> marker_names(const std::string& markerset) {
  std::vector<std::string> names;
  for (const auto& [name, role] : synthetic_markerset(markerset).markers) names.push_back(name);
  return names;
}

std::vector<std::pair<std::string, std::string>> stick_edges(const std::string& markerset) {
  return synthetic_markerset(markerset).edges;
}

SynthTrial generate_trial(const SynthOptions& options, int horse, Gait gait, int take) {
  SynthTrial out;
  generate_trial(options, horse, gait, take, out);
  return out;
}

namespace {

// Everything about one trial that is drawn before its frames: the gait pattern (mirrored for
// a right lead), speed and stride timing, the slow wanders, the path and the hoof stances with
// their footprints. The draws keep one order, so a seed gives the same trial.
struct TrialPlan {
  Subject subj;
  GaitPattern pat;
  double h = 0, speed = 0, period = 0, curve = 0;
  std::vector<Stride> strides;
  Wander drift_x, drift_y, neck_wander, head_wander, head_yaw;
  double yaw_amp = 0, yaw_phase = 0, surge_amp = 0;
  std::array<std::vector<Stance>, 4> stances;

  // Body progression along the path (mm).
  double progression(double t) const { return speed * t + drift_x(t); }
  // The ground-frame pose of the path at s, offset (dx along, dy across).
  void path(double s, double dx, double dy, double& x, double& y) const {
    if (curve == 0.0) {
      x = s + dx;
      y = dy;
      return;
    }
    const double psi = s * curve, c = std::cos(psi), sn = std::sin(psi);
    x = std::sin(psi) / curve + dx * c - dy * sn;
    y = (1.0 - std::cos(psi)) / curve + dx * sn + dy * c;
  }
};

constexpr double kSide[4] = {1, -1, 1, -1};  // +Y is left

// LH strikes from two strides before 0 to two after the end.
std::vector<Stride> stride_schedule(Rng& rng, double period, double duration) {
  std::vector<Stride> strides;
  double t = -period * (2.0 + rng.uniform());
  while (t < duration + 2.0 * period) {
    const double p = period * (1.0 + 0.022 * rng.normal_clipped());
    strides.push_back({t, p});
    t += p;
  }
  return strides;
}

// Per-hoof stances with footprints.
void plan_stances(Rng& rng, TrialPlan& plan) {
  const Subject& subj = plan.subj;
  const GaitPattern& pat = plan.pat;
  const double h = plan.h;
  const double reach[4] = {subj.fore_reach, subj.fore_reach, -subj.body_length - subj.hind_reach,
                           -subj.body_length - subj.hind_reach};
  const double half_width[4] = {subj.fore_half_width, subj.fore_half_width, subj.hind_half_width,
                                subj.hind_half_width};
  for (int hf = 0; hf < 4; ++hf) {
    const bool fore = hf < 2;
    for (size_t k = 0; k < plan.strides.size(); ++k) {
      const auto& st = plan.strides[k];
      Stance s;
      s.strike = st.start + pat.phase[hf] * st.period + 0.008 * st.period * rng.normal_clipped();
      s.liftoff = s.strike + pat.duty[hf] * st.period * (1.0 + 0.02 * rng.normal_clipped());
      const double mid = 0.5 * (s.strike + s.liftoff);
      plan.path(plan.progression(mid), reach[hf] + 0.008 * h * rng.normal_clipped(),
                plan.drift_y(mid) + kSide[hf] * half_width[hf] + 0.005 * h * rng.normal_clipped(), s.x, s.y);
      s.lift = pat.lift[fore ? 0 : 1] * h * subj.action * (1.0 + 0.08 * rng.normal_clipped());
      plan.stances[hf].push_back(s);
    }
    // Keep every swing at least 15% of a stride long whatever the jitter did.
    auto& list = plan.stances[hf];
    for (size_t k = 0; k + 1 < list.size(); ++k)
      list[k].liftoff = std::min(list[k].liftoff, list[k + 1].strike - 0.15 * plan.period);
  }
}

TrialPlan plan_trial(const SynthOptions& options, int horse, Gait gait, int take, SynthTrial& out) {
  TrialPlan plan;
  plan.subj = make_subject(options.seed, horse, options.horses);
  out.subject = plan.subj;
  const Subject& subj = plan.subj;
  Rng rng(mix_seed({options.seed, 0x7121aULL, static_cast<uint64_t>(horse), static_cast<uint64_t>(gait),
                    static_cast<uint64_t>(take)}));

  const double h = plan.h = subj.withers_height;
  const bool left_lead = rng.uniform() < 0.5;
  plan.pat = gait_pattern(gait);
  const bool has_lead = gait == Gait::kCanter || gait == Gait::kGallop;
  if (has_lead && !left_lead) plan.pat = mirrored(plan.pat);
  const GaitPattern& pat = plan.pat;

  // Speed and stride frequency by dynamic similarity with the withers height, plus a
  // per-trial variation of a few percent (the treadmill is set per trial).
  plan.speed = std::sqrt(pat.froude * kG * h) * (1.0 + 0.04 * rng.normal_clipped());
  const double freq =
      pat.frequency_hat * std::sqrt(kG / h) * subj.tempo * (1.0 + 0.025 * rng.normal_clipped());
  plan.period = 1.0 / freq;
  out.speed_mm_s = plan.speed;

  plan.strides = stride_schedule(rng, plan.period, options.seconds);
  double mean_period = 0;
  for (const auto& s : plan.strides) mean_period += s.period;
  out.stride_frequency_hz = plan.strides.size() / mean_period;

  // Slow wanders: the horse drifts on the belt and moves its head about.
  plan.drift_x = Wander(rng, 0.025 * h, 4.0, 9.0);
  plan.drift_y = Wander(rng, 0.015 * h, 5.0, 11.0);
  plan.neck_wander = Wander(rng, 2.0, 6.0, 15.0);
  plan.head_wander = Wander(rng, 2.0, 5.0, 12.0);
  plan.head_yaw = Wander(rng, 4.0, 4.0, 12.0);
  plan.yaw_amp = rng.uniform(0.8, 1.6) * kDeg;
  plan.yaw_phase = rng.uniform();
  plan.surge_amp = 0.006 * h;
  plan.curve =
      options.overground && options.curve_radius_m > 0 ? 1.0 / (options.curve_radius_m * 1000.0) : 0.0;

  plan_stances(rng, plan);
  return plan;
}

// Ground truth annotations: the gait, per-hoof contacts and strikes, left-fore cycles.
void add_ground_truth(const TrialPlan& plan, Gait gait, int64_t n, double fps, SynthTrial& out) {
  const auto& stances = plan.stances;
  auto frame_at_or_after = [&](double t) { return static_cast<int64_t>(std::ceil(t * fps - 1e-9)); };
  out.annotations.push_back({0, 0, 0, n - 1, "class", gait_name(gait), "synth"});
  for (int hf = 0; hf < 4; ++hf) {
    for (const auto& s : stances[hf]) {
      const int64_t a = std::max<int64_t>(0, frame_at_or_after(s.strike));
      const int64_t b = std::min<int64_t>(n - 1, frame_at_or_after(s.liftoff) - 1);
      if (b < a) continue;
      out.annotations.push_back({0, 0, a, b, "contact", kHoofLabels[hf], "synth"});
    }
  }
  for (int hf = 0; hf < 4; ++hf)
    for (const auto& s : stances[hf]) {
      const int64_t a = frame_at_or_after(s.strike);
      if (s.strike >= 0 && a < n) out.annotations.push_back({0, 0, a, a, "strike", kHoofLabels[hf], "synth"});
    }
  std::vector<int64_t> lf;
  for (const auto& s : stances[0]) {
    const int64_t a = frame_at_or_after(s.strike);
    if (s.strike >= 0 && a < n) lf.push_back(a);
  }
  for (size_t i = 0; i + 1 < lf.size(); ++i)
    out.annotations.push_back({0, 0, lf[i], lf[i + 1] - 1, "cycle", "lf", "synth"});
}

// The trial's Motion: every sample missing, the names of the marker set, the metadata.
void reset_motion(const SynthOptions& options, const Subject& subj, Gait gait, int take, int64_t n,
                  Motion& m) {
  // Reuse the buffer of the trial passed in (the streaming writer recycles them): a fresh
  // allocation per trial costs page faults that showed up as 10% of `synth`'s CPU time.
  std::vector<float> buffer = std::move(m.xyz);
  m = Motion();
  m.fps = options.fps;
  m.markers = marker_names(options.markerset);
  m.num_frames = n;
  buffer.assign(static_cast<size_t>(n) * m.markers.size() * 3, kMissing);
  m.xyz = std::move(buffer);
  m.meta.subject = subj.name;
  m.meta.session = options.session;
  m.meta.label = gait_name(gait);
  m.meta.take = std::to_string(take);
  m.meta.name = subj.name + "_" + gait_name(gait) + "_" + std::to_string(take);
  m.meta.source = "synth";
}

// Per-frame kinematics: hooves, trunk, neck and head of every frame into m.xyz, in the marker
// order of the set. One loop body on purpose: it is the generator's hot path and its values
// (loads, trunk pose, head frame) feed each other within the frame.
void write_frames(TrialPlan& plan, const SynthOptions& options, Motion& m) {
  const Subject& subj = plan.subj;
  const GaitPattern& pat = plan.pat;
  const auto& strides = plan.strides;
  const auto& stances = plan.stances;
  const double h = plan.h, speed = plan.speed, curve = plan.curve;
  const double yaw_amp = plan.yaw_amp, yaw_phase = plan.yaw_phase, surge_amp = plan.surge_amp;
  Wander& drift_x = plan.drift_x;
  Wander& drift_y = plan.drift_y;
  Wander& neck_wander = plan.neck_wander;
  Wander& head_wander = plan.head_wander;
  Wander& head_yaw = plan.head_yaw;
  const int64_t n = m.num_frames;
  const double fps = options.fps;
  const bool vhdc = options.markerset == "horse-vhdc";
  const double* side = kSide;

  const double mean_fore = (pat.duty[0] + pat.duty[1]) * (2.0 / kPi);
  const double mean_hind = (pat.duty[2] + pat.duty[3]) * (2.0 / kPi);
  const double bounce = pat.bounce * h * (pat.vaulting ? 1.0 : -1.0);
  const double sway = (pat.vaulting ? 0.010 : 0.005) * h;
  const double nod = pat.nod_deg * kDeg;
  const double floor_z = subj.hoof_marker_height;
  // Neck base (C7-T1) in front of and below the withers marker.
  const double base_dx = 0.12 * h, base_dz = -0.11 * h;
  // Positions of the six neck markers along the neck (Neck1 nearest the head) and the
  // crest bulge of the neck curve.
  constexpr double kNeckU[6] = {0.93, 0.80, 0.66, 0.52, 0.38, 0.24};
  const double crest = 0.07 * subj.neck_length;

  const double ct0 = std::cos(subj.neck_angle_deg * kDeg), st0 = std::sin(subj.neck_angle_deg * kDeg);
  const double ca0 = std::cos(subj.head_angle_deg * kDeg), sa0 = std::sin(subj.head_angle_deg * kDeg);
  for (Wander* w : {&drift_x, &drift_y, &neck_wander, &head_wander, &head_yaw}) w->start(1.0 / fps);
  std::array<size_t, 4> cur{};  // index of the latest stance whose strike <= t, per hoof
  size_t cur_stride = 0;
  const int M = m.num_markers();
  float* out_xyz = m.xyz.data();
  for (int64_t f = 0; f < n; ++f) {
    const double t = static_cast<double>(f) / fps;
    while (cur_stride + 1 < strides.size() && strides[cur_stride + 1].start <= t) ++cur_stride;
    const double phi = (t - strides[cur_stride].start) / strides[cur_stride].period;

    // Hooves (ground frame) and their stance loads.
    double hx[4], hy[4], hz[4], load[4];
    for (int hf = 0; hf < 4; ++hf) {
      const auto& list = stances[hf];
      size_t& k = cur[hf];
      while (k + 1 < list.size() && list[k + 1].strike <= t) ++k;
      const Stance& s = list[k];
      if (t < s.liftoff) {
        hx[hf] = s.x;
        hy[hf] = s.y;
        hz[hf] = floor_z;
        load[hf] = stance_load((t - s.strike) / (s.liftoff - s.strike));
      } else {
        const Stance& nx = list[k + 1];
        const double sg = (t - s.liftoff) / (nx.strike - s.liftoff);
        const double u = min_jerk(sg);
        hx[hf] = s.x + (nx.x - s.x) * u;
        hy[hf] = s.y + (nx.y - s.y) * u + side[hf] * 0.012 * h * stance_load(sg);
        hz[hf] = floor_z + s.lift * swing_arc(sg);
        load[hf] = 0.0;
      }
    }
    const double fore_load = load[0] + load[1] - mean_fore;
    const double hind_load = load[2] + load[3] - mean_hind;
    const double lateral = (load[0] + load[2]) - (load[1] + load[3]);

    // Trunk: withers and sacrum.
    const double sb = speed * t + drift_x.value() + surge_amp * approx_sin_cycle(2.0 * phi);
    const double psi = curve * sb;
    const double yaw_osc = yaw_amp * approx_sin_cycle(phi + yaw_phase);
    const double yaw = psi + yaw_osc;
    double cy, sy;
    if (curve == 0.0)
      small_sincos(yaw, sy, cy);
    else
      cy = std::cos(yaw), sy = std::sin(yaw);
    double wx, wy;
    plan.path(sb, 0.0, drift_y.value() + sway * lateral, wx, wy);
    const double wz = h + bounce * fore_load;
    const double sx = wx - subj.body_length * cy, sy_ = wy - subj.body_length * sy;
    const double sz = h - subj.sacrum_drop + bounce * hind_load;

    // Neck and head in the sagittal plane of the head (yaw of the trunk plus a wander).
    double chy, shy;
    const double hyaw_rel = yaw_osc + head_yaw.value() * kDeg;  // head yaw off the path direction
    if (curve == 0.0) {
      small_sincos(hyaw_rel, shy, chy);
    } else {
      chy = std::cos(psi + hyaw_rel), shy = std::sin(psi + hyaw_rel);
    }
    // Neck and head angles: resting angle (precomputed sin/cos) plus a small deviation.
    double dst, dct, dsa, dca;
    small_sincos(neck_wander.value() * kDeg - nod * fore_load, dst, dct);
    small_sincos(head_wander.value() * kDeg + 0.5 * nod * fore_load, dsa, dca);
    const double ct = ct0 * dct - st0 * dst, st = st0 * dct + ct0 * dst;
    const double ca = ca0 * dca - sa0 * dsa, sa = sa0 * dca + ca0 * dsa;
    drift_x.step(), drift_y.step(), neck_wander.step(), head_wander.step(), head_yaw.step();
    // Sagittal (forward d, up z) coordinates relative to the withers.
    const double bx = base_dx, bz = base_dz;
    const double px = bx + subj.neck_length * ct, pz = bz + subj.neck_length * st;  // poll
    auto place = [&](double d, double lat, double z, float* p) {
      p[0] = static_cast<float>(wx + d * chy - lat * shy);
      p[1] = static_cast<float>(wy + d * shy + lat * chy);
      p[2] = static_cast<float>(wz + z);
    };

    // Treadmill: the ground (belt) frame moves back under a horse that stays near the origin.
    const double shift = options.overground ? 0.0 : speed * t;
    float* row = out_xyz + f * M * 3;
    auto put = [&](int idx, double x, double y, double z) {
      row[idx * 3 + 0] = static_cast<float>(x - shift);
      row[idx * 3 + 1] = static_cast<float>(y);
      row[idx * 3 + 2] = static_cast<float>(z);
    };
    int i = 0;
    if (vhdc) {
      // Head marker on the forehead, a third of the way from the poll to the muzzle.
      float tmp[3];
      place(px + 0.33 * subj.head_length * ca, 0.0, pz - 0.33 * subj.head_length * sa + 0.03 * h, tmp);
      put(i++, tmp[0], tmp[1], tmp[2]);
    } else {
      // Crista facialis: half way down the head, below its axis, on both cheeks.
      const double d = 0.50 * subj.head_length, below = 0.10 * subj.head_length;
      const double cx = px + d * ca - below * sa, cz = pz - d * sa - below * ca;
      const double lat = 0.055 * h;
      float tmp[3];
      place(cx, lat, cz, tmp);
      put(i++, tmp[0], tmp[1], tmp[2]);
      place(cx, -lat, cz, tmp);
      put(i++, tmp[0], tmp[1], tmp[2]);
      // Neck: quadratic Bezier from base to poll bulging upward (the crest).
      const double mx = 0.5 * (bx + px) - crest * st, mz = 0.5 * (bz + pz) + crest * ct;
      for (int j = 0; j < 6; ++j) {
        const double u = kNeckU[j], a = (1 - u) * (1 - u), b = 2 * u * (1 - u), c = u * u;
        place(a * bx + b * mx + c * px, 0.02 * h, a * bz + b * mz + c * pz, tmp);
        put(i++, tmp[0], tmp[1], tmp[2]);
      }
    }
    put(i++, wx, wy, wz);
    put(i++, sx, sy_, sz);
    for (int hf = 0; hf < 4; ++hf) put(i++, hx[hf], hy[hf], hz[hf]);
    assert(i == M);  // the marker set's order: head(s), neck, withers, sacrum, hooves
  }
}

// Measurement noise and occlusion gaps, each from its own seed (so noise does not move gaps).
void add_noise_and_gaps(const SynthOptions& options, int horse, Gait gait, int take, Motion& m) {
  const int64_t n = m.num_frames;
  const double fps = options.fps;
  const int M = m.num_markers();
  if (options.noise_mm > 0) {
    Rng nr(mix_seed({options.seed, 0x40153ULL, static_cast<uint64_t>(horse), static_cast<uint64_t>(gait),
                     static_cast<uint64_t>(take)}));
    const float sd = static_cast<float>(options.noise_mm);
    for (float& v : m.xyz) v += sd * nr.fast_normal();
  }
  if (options.gaps > 0) {
    Rng gr(mix_seed({options.seed, 0x6a95ULL, static_cast<uint64_t>(horse), static_cast<uint64_t>(gait),
                     static_cast<uint64_t>(take)}));
    for (int mk = 0; mk < M; ++mk) {
      // Place runs until the requested fraction of this marker's samples is missing.
      const int64_t target = static_cast<int64_t>(std::llround(options.gaps * n));
      int64_t missing = 0;
      int guard = 0;
      while (missing < target && guard++ < 100000) {
        const int64_t len = std::max<int64_t>(1, std::llround(gr.uniform(0.05, 0.30) * fps));
        const int64_t start = static_cast<int64_t>(gr.uniform() * static_cast<double>(n));
        for (int64_t f = start; f < std::min(n, start + len) && missing < target; ++f) {
          float* p = m.at(f, mk);
          if (std::isnan(p[0])) continue;
          p[0] = p[1] = p[2] = kMissing;
          ++missing;
        }
      }
    }
  }
}

}  // namespace

void generate_trial(const SynthOptions& options, int horse, Gait gait, int take, SynthTrial& out) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument(error);
  if (horse < 0 || take < 1) throw InvalidArgument("generate_trial: horse must be >= 0 and take >= 1");

  out.annotations.clear();
  TrialPlan plan = plan_trial(options, horse, gait, take, out);
  const int64_t n = options.frames_per_trial();
  add_ground_truth(plan, gait, n, options.fps, out);
  reset_motion(options, plan.subj, gait, take, n, out.motion);
  write_frames(plan, options, out.motion);
  add_noise_and_gaps(options, horse, gait, take, out.motion);
}

}  // namespace quadmotion::synth
