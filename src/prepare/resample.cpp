// Resampling to another frame rate: a windowed-sinc anti-aliasing low-pass when the rate
// goes down, then Catmull-Rom cubic interpolation at the output times j / target_fps. Each
// run of present samples of a marker is processed on its own, extended past its ends by
// odd (point) reflection so that the filter sees neither a step nor a kink there.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "prepare_internal.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"

namespace quadmotion::prepare {

bool ResampleOptions::IsValid(std::string* error) const {
  if (!std::isfinite(target_fps) || target_fps <= 0.0 || target_fps > 100000.0) {
    if (error) *error = "target_fps must be in (0, 100000] Hz, found " + std::to_string(target_fps);
    return false;
  }
  return true;
}

int64_t resampled_frame_count(int64_t frames, double fps, double target_fps) {
  if (frames <= 0) return 0;
  // The small epsilon keeps exact ratios (1199 * 30 / 120 = 299.75, 599 * 0.5) from losing a
  // frame to rounding of the quotient.
  return static_cast<int64_t>(std::floor(static_cast<double>(frames - 1) * target_fps / fps + 1e-9)) + 1;
}

namespace detail {

std::vector<double> lowpass_kernel(double cutoff_cycles_per_sample, double transition_cycles_per_sample) {
  // Blackman window: about 74 dB stopband attenuation, transition width about 5.5 / taps.
  int taps = static_cast<int>(std::ceil(5.5 / transition_cycles_per_sample));
  if (taps % 2 == 0) ++taps;
  taps = std::max(taps, 3);
  const int half = taps / 2;
  std::vector<double> h(static_cast<size_t>(taps));
  double sum = 0.0;
  for (int k = 0; k < taps; ++k) {
    const double x = k - half;
    const double arg = 2.0 * cutoff_cycles_per_sample * x;
    const double sinc = x == 0 ? 1.0 : std::sin(std::numbers::pi * arg) / (std::numbers::pi * arg);
    const double w = 0.42 - 0.5 * std::cos(2.0 * std::numbers::pi * k / (taps - 1)) +
                     0.08 * std::cos(4.0 * std::numbers::pi * k / (taps - 1));
    h[static_cast<size_t>(k)] = 2.0 * cutoff_cycles_per_sample * sinc * w;
    sum += h[static_cast<size_t>(k)];
  }
  for (auto& v : h) v /= sum;  // unit gain at DC, so a standing marker keeps its position
  return h;
}

}  // namespace detail

namespace {

// Value at index k (any integer) of a run x[0..n) extended by odd reflection about both end
// samples: x[-k] = 2 x[0] - x[k], x[n-1+k] = 2 x[n-1] - x[n-1-k], repeated as needed.
double reflected(const std::vector<double>& x, int64_t k) {
  const int64_t n = static_cast<int64_t>(x.size());
  if (n == 1) return x[0];
  double acc = 0.0, sign = 1.0;
  for (;;) {
    if (k < 0) {
      acc += sign * 2.0 * x[0];
      sign = -sign;
      k = -k;
    } else if (k > n - 1) {
      acc += sign * 2.0 * x[static_cast<size_t>(n - 1)];
      sign = -sign;
      k = 2 * (n - 1) - k;
    } else {
      return acc + sign * x[static_cast<size_t>(k)];
    }
  }
}

double catmull_rom(double p0, double p1, double p2, double p3, double t) {
  const double t2 = t * t, t3 = t2 * t;
  return 0.5 * ((2.0 * p1) + (-p0 + p2) * t + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2 +
                (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * t3);
}

}  // namespace

Motion resample(const Motion& motion, const ResampleOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("resampling: " + error);
  motion.validate();
  const double fps = motion.fps, target = options.target_fps;
  const int64_t n_in = motion.num_frames;
  const int64_t n_out = resampled_frame_count(n_in, fps, target);
  Motion out(n_out, motion.markers, target);
  out.meta = motion.meta;
  if (n_out == 0) return out;

  const bool down = target < fps;
  std::vector<double> kernel;
  if (down) {
    const double nyquist_new = 0.5 * target / fps;  // cycles per input sample
    kernel = detail::lowpass_kernel(0.9 * nyquist_new, 0.2 * nyquist_new);
  }
  const int64_t half = static_cast<int64_t>(kernel.size() / 2);
  const double step = fps / target;  // input frames per output frame

  std::vector<double> run, smooth;
  for (int m = 0; m < motion.num_markers(); ++m) {
    int64_t s = 0;
    while (s < n_in) {
      if (!detail::sample_present(motion, s, m)) {
        ++s;
        continue;
      }
      int64_t e = s;
      while (e + 1 < n_in && detail::sample_present(motion, e + 1, m)) ++e;
      const int64_t len = e - s + 1;
      // Output frames whose time falls inside [s, e].
      const int64_t j0 = static_cast<int64_t>(std::ceil(static_cast<double>(s) / step - 1e-9));
      const int64_t j1 =
          std::min(n_out - 1, static_cast<int64_t>(std::floor(static_cast<double>(e) / step + 1e-9)));
      for (int ax = 0; ax < 3 && j0 <= j1; ++ax) {
        run.resize(static_cast<size_t>(len));
        for (int64_t f = 0; f < len; ++f) run[static_cast<size_t>(f)] = motion.at(s + f, m)[ax];
        // smooth[i + 1] holds the (filtered) value at run index i, for i in [-1, len].
        smooth.assign(static_cast<size_t>(len + 3), 0.0);
        for (int64_t i = -1; i <= len + 1; ++i) {
          double v;
          if (down) {
            v = 0.0;
            for (int64_t k = -half; k <= half; ++k)
              v += kernel[static_cast<size_t>(k + half)] * reflected(run, i - k);
          } else {
            v = reflected(run, i);
          }
          smooth[static_cast<size_t>(i + 1)] = v;
        }
        for (int64_t j = j0; j <= j1; ++j) {
          double u = std::clamp(static_cast<double>(j) * step - static_cast<double>(s), 0.0,
                                static_cast<double>(len - 1));
          int64_t i = static_cast<int64_t>(std::floor(u));
          if (i >= len - 1) i = std::max<int64_t>(0, len - 2);
          const double t = std::clamp(u - static_cast<double>(i), 0.0, 1.0);
          const double* p = smooth.data() + i;  // p[0] is index i - 1
          const double v = len == 1 ? smooth[1] : catmull_rom(p[0], p[1], p[2], p[3], t);
          out.at(j, m)[ax] = static_cast<float>(v);
        }
      }
      s = e + 1;
    }
  }
  return out;
}

}  // namespace quadmotion::prepare
