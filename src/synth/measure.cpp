// Gait measurements from marker trajectories alone: hoof contacts (height near the floor
// and speed near the belt or ground speed), duty factors, limb phase offsets, stride
// frequency, hoof lift and head/withers amplitudes. Used to check the generator against the
// literature and the real VHDC recordings with the same yardstick.
#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

#include "quadmotion/error.hpp"
#include "quadmotion/synth.hpp"

namespace quadmotion::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

double median(std::vector<double> v) { return percentile(std::move(v), 0.5); }

// Flips runs of `value` shorter than min_len that have the other value on both sides.
void remove_short_runs(std::vector<char>& s, char value, int min_len) {
  const int64_t n = static_cast<int64_t>(s.size());
  int64_t i = 0;
  while (i < n) {
    int64_t j = i;
    while (j < n && s[j] == s[i]) ++j;
    if (s[i] == value && i > 0 && j < n && j - i < min_len)
      for (int64_t k = i; k < j; ++k) s[k] = static_cast<char>(!value);
    i = j;
  }
}

// Velocity by a 5-point central difference (less sensitive to marker noise). With `vz`, the
// vertical speed too: the smaller of the backward and forward two-frame rates, so the frame of
// touch-down (still for what follows) and of lift-off (still for what went before) count as
// stance while the frames of descent and rise do not. False where the neighbours are missing.
bool velocity(const Motion& motion, int mk, int64_t f, double& vx, double& vy, double* vz = nullptr) {
  const int64_t n = motion.num_frames;
  const double fps = motion.fps;
  if (f < 2 || f + 2 >= n || !motion.present(f - 2, mk) || !motion.present(f + 2, mk)) return false;
  const float* a = motion.at(f - 2, mk);
  const float* b = motion.at(f + 2, mk);
  vx = (b[0] - a[0]) * fps / 4.0;
  vy = (b[1] - a[1]) * fps / 4.0;
  if (vz) {
    const float* c = motion.at(f, mk);
    *vz = std::min(std::fabs(c[2] - a[2]), std::fabs(b[2] - c[2])) * fps / 2.0;
  }
  return true;
}

// The floor height per hoof and the belt (ground) velocity: the median velocity of the
// hooves near their floor.
struct Ground {
  std::array<double, 4> floor{};
  double belt_x = 0, belt_y = 0, belt = 0;
};

Ground find_ground(const Motion& motion, const std::array<int, 4>& hooves, const GaitMeasureOptions& opt) {
  const int64_t n = motion.num_frames;
  Ground gr;
  std::vector<double> bvx, bvy;
  for (int h = 0; h < 4; ++h) {
    std::vector<double> z;
    for (int64_t f = 0; f < n; ++f)
      if (motion.present(f, hooves[h])) z.push_back(motion.at(f, hooves[h])[2]);
    gr.floor[h] = percentile(z, 0.03);
    for (int64_t f = 0; f < n; ++f) {
      double vx, vy;
      if (motion.present(f, hooves[h]) &&
          motion.at(f, hooves[h])[2] < gr.floor[h] + opt.height_tolerance_mm &&
          velocity(motion, hooves[h], f, vx, vy)) {
        bvx.push_back(vx);
        bvy.push_back(vy);
      }
    }
  }
  gr.belt_x = bvx.empty() ? 0.0 : median(bvx);
  gr.belt_y = bvy.empty() ? 0.0 : median(bvy);
  gr.belt = std::hypot(gr.belt_x, gr.belt_y);
  return gr;
}

// Per frame, whether hoof marker `mk` stands: near its floor, moving with the belt and hardly
// moving vertically; short runs merged away, a stance cut short by the trial's end dropped.
std::vector<char> stance_of(const Motion& motion, int mk, double floor, const Ground& gr, double speed_tol,
                            const GaitMeasureOptions& opt) {
  const int64_t n = motion.num_frames;
  std::vector<char> s(n, 0);
  char last = 0;
  for (int64_t f = 0; f < n; ++f) {
    if (!motion.present(f, mk)) {
      s[f] = last;  // a gap keeps the state it started in
      continue;
    }
    const bool low = motion.at(f, mk)[2] < floor + opt.height_tolerance_mm;
    double vx = gr.belt_x, vy = gr.belt_y, vz = 0;
    const bool have_v = velocity(motion, mk, f, vx, vy, &vz);
    // On the belt: moving with it, and not still descending onto it or rising off it.
    const bool with_belt = !have_v || (std::hypot(vx - gr.belt_x, vy - gr.belt_y) < speed_tol &&
                                       vz < opt.vertical_speed_tolerance_mm_s);
    s[f] = last = static_cast<char>(low && with_belt);
  }
  remove_short_runs(s, 1, opt.min_run_frames);
  remove_short_runs(s, 0, opt.min_run_frames);
  // A stance cut short by the end of the trial is not trusted (no velocity there).
  for (int64_t f = n - 1, k = 0; f >= 0 && s[f]; --f, ++k)
    if (k + 1 >= opt.min_run_frames)
      break;
    else if (f == 0 || !s[f - 1])
      std::fill(s.begin() + f, s.end(), 0);
  return s;
}

// Stances as [first, last] runs and strikes (stance starts after frame 0).
HoofContacts contacts_of(const std::vector<char>& s) {
  const int64_t n = static_cast<int64_t>(s.size());
  HoofContacts c;
  for (int64_t f = 0; f < n;) {
    if (!s[f]) {
      ++f;
      continue;
    }
    int64_t e = f;
    while (e + 1 < n && s[e + 1]) ++e;
    c.stances.push_back({f, e});
    if (f > 0) c.strikes.push_back(f);
    f = e + 1;
  }
  return c;
}

// Strides from LH strike to LH strike: the stride frequency and the phase offsets as
// circular means.
void stride_phases(double fps, GaitMeasurement* g) {
  const auto& lh = g->contacts[2].strikes;
  std::vector<double> durations;
  for (size_t k = 0; k + 1 < lh.size(); ++k) durations.push_back(static_cast<double>(lh[k + 1] - lh[k]));
  g->strides = static_cast<int>(durations.size());
  if (durations.empty()) return;
  g->stride_frequency_hz = fps / median(durations);
  for (int h = 0; h < 4; ++h) {
    double sc = 0, ss = 0;
    for (size_t k = 0; k + 1 < lh.size(); ++k)
      for (int64_t s : g->contacts[h].strikes)
        if (s >= lh[k] && s < lh[k + 1]) {
          const double ph = static_cast<double>(s - lh[k]) / static_cast<double>(lh[k + 1] - lh[k]);
          sc += std::cos(2 * kPi * ph);
          ss += std::sin(2 * kPi * ph);
        }
    double ph = std::atan2(ss, sc) / (2 * kPi);
    if (ph < 0) ph += 1.0;
    if (ph > 0.995) ph -= 1.0;  // report a phase just below 1 as just below 0
    g->phase[h] = (sc == 0 && ss == 0) ? std::nan("") : ph;
  }
}

// Horizontal travel speed of the withers (overground), sampled at about 10 Hz; nullopt when
// the withers is never seen twice.
std::optional<double> travel_speed(const Motion& motion, int withers) {
  const int64_t n = motion.num_frames;
  const double fps = motion.fps;
  double path = 0;
  int64_t used = 0, prev = -1;
  const int64_t step = std::max<int64_t>(1, static_cast<int64_t>(fps / 10));
  for (int64_t f = 0; f < n; f += step) {
    if (!motion.present(f, withers)) continue;
    if (prev >= 0) {
      const float* a = motion.at(prev, withers);
      const float* b = motion.at(f, withers);
      path += std::hypot(b[0] - a[0], b[1] - a[1]);
      used += f - prev;
    }
    prev = f;
  }
  if (used == 0) return std::nullopt;
  return path / (static_cast<double>(used) / fps);
}

// Median peak height above the floor of the swings between two stances.
double swing_lift(const Motion& motion, int mk, double floor, const HoofContacts& c) {
  const auto& st = c.stances;
  std::vector<double> peaks;
  for (size_t k = 0; k + 1 < st.size(); ++k) {
    double peak = -1e300;
    for (int64_t f = st[k].second + 1; f < st[k + 1].first; ++f)
      if (motion.present(f, mk)) peak = std::max(peak, static_cast<double>(motion.at(f, mk)[2]));
    if (peak > -1e300) peaks.push_back(peak - floor);
  }
  return peaks.empty() ? 0.0 : median(peaks);
}

// Median vertical range within each stride of the mean of `markers`.
double stride_amplitude(const Motion& motion, const std::vector<int>& markers,
                        const std::vector<int64_t>& lh) {
  if (markers.empty() || lh.size() < 2) return 0.0;
  std::vector<double> ranges;
  for (size_t k = 0; k + 1 < lh.size(); ++k) {
    double lo = 1e300, hi = -1e300;
    for (int64_t f = lh[k]; f < lh[k + 1]; ++f) {
      double z = 0;
      bool ok = true;
      for (int mk : markers) {
        if (!motion.present(f, mk))
          ok = false;
        else
          z += motion.at(f, mk)[2];
      }
      if (!ok) continue;
      z /= static_cast<double>(markers.size());
      lo = std::min(lo, z);
      hi = std::max(hi, z);
    }
    if (hi >= lo) ranges.push_back(hi - lo);
  }
  return ranges.empty() ? 0.0 : median(ranges);
}

}  // namespace

bool GaitMeasureOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = "measure_gait: " + what;
    return false;
  };
  for (double v :
       {height_tolerance_mm, speed_tolerance, min_speed_tolerance_mm_s, vertical_speed_tolerance_mm_s})
    if (!(v >= 0) || !std::isfinite(v)) return fail("tolerances must be finite and >= 0");
  if (min_run_frames < 1) return fail("min_run_frames must be >= 1, found " + std::to_string(min_run_frames));
  return true;
}

GaitMeasurement measure_gait(const Motion& motion, const std::array<int, 4>& hooves,
                             const std::vector<int>& head, int withers, const GaitMeasureOptions& opt) {
  std::string error;
  if (!opt.IsValid(&error)) throw InvalidArgument(error);
  GaitMeasurement g;
  const int64_t n = motion.num_frames;
  const double fps = motion.fps;
  if (n < 8 || !(fps > 0)) return g;
  for (int idx : hooves)
    if (idx < 0 || idx >= motion.num_markers())
      throw InvalidArgument("measure_gait: hoof marker index out of range");

  const Ground gr = find_ground(motion, hooves, opt);
  const double speed_tol = std::max(opt.min_speed_tolerance_mm_s, opt.speed_tolerance * gr.belt);
  std::array<std::vector<char>, 4> stance;
  for (int h = 0; h < 4; ++h) {
    stance[h] = stance_of(motion, hooves[h], gr.floor[h], gr, speed_tol, opt);
    int64_t count = 0;
    for (int64_t f = 0; f < n; ++f) count += stance[h][f];
    g.duty[h] = static_cast<double>(count) / static_cast<double>(n);
    g.contacts[h] = contacts_of(stance[h]);
  }
  int64_t airborne = 0;
  for (int64_t f = 0; f < n; ++f)
    if (!stance[0][f] && !stance[1][f] && !stance[2][f] && !stance[3][f]) ++airborne;
  g.suspension = static_cast<double>(airborne) / static_cast<double>(n);

  stride_phases(fps, &g);

  // Speed: the belt speed on a treadmill, else the travel speed of the withers.
  g.speed_mm_s = gr.belt;
  if (gr.belt < 100.0 && withers >= 0) {
    if (const auto travel = travel_speed(motion, withers)) g.speed_mm_s = *travel;
  }
  if (g.stride_frequency_hz > 0) g.stride_length_mm = g.speed_mm_s / g.stride_frequency_hz;

  for (int h = 0; h < 4; ++h) g.lift_mm[h] = swing_lift(motion, hooves[h], gr.floor[h], g.contacts[h]);

  // Vertical range of the head (mean of its markers) and the withers within each stride.
  const auto& lh = g.contacts[2].strikes;
  g.head_amplitude_mm = stride_amplitude(motion, head, lh);
  if (withers >= 0) g.withers_amplitude_mm = stride_amplitude(motion, {withers}, lh);
  return g;
}

GaitMeasurement measure_gait(const Motion& motion, const GaitMeasureOptions& options) {
  std::array<int, 4> hooves{};
  const char* names[4] = {"HFL", "HFR", "HHL", "HHR"};
  for (int h = 0; h < 4; ++h) {
    hooves[h] = motion.marker_index(names[h]);
    if (hooves[h] < 0) throw InvalidArgument(std::string("measure_gait: marker ") + names[h] + " not found");
  }
  std::vector<int> head;
  for (const char* nm : {"Head", "HeadL", "HeadR"})
    if (motion.marker_index(nm) >= 0) head.push_back(motion.marker_index(nm));
  return measure_gait(motion, hooves, head, motion.marker_index("Withers"), options);
}

}  // namespace quadmotion::synth
