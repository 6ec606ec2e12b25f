// A small deterministic PRNG for the synthetic generator: splitmix64 to seed, xoshiro256**
// for the stream. Its output (and everything derived here) is the same on every platform and
// standard library, unlike std::normal_distribution.
#pragma once

#include <cmath>
#include <cstdint>
#include <initializer_list>

namespace quadmotion::synth {

inline uint64_t splitmix64(uint64_t& state) {
  uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Mixes several integers into one seed (order matters).
inline uint64_t mix_seed(std::initializer_list<uint64_t> parts) {
  uint64_t s = 0x51ed270b27a1c0deULL;
  for (uint64_t p : parts) {
    s ^= p + 0x9e3779b97f4a7c15ULL + (s << 6) + (s >> 2);
    (void)splitmix64(s);
  }
  return s;
}

class Rng {
 public:
  explicit Rng(uint64_t seed) {
    for (auto& w : s_) w = splitmix64(seed);
  }
  uint64_t next() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  // Uniform in [0, 1) with 53 bits.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Standard normal by Box-Muller (log, sqrt and cos are correctly rounded enough that the
  // generator is reproducible on one platform; only used for per-trial parameters).
  double normal() {
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  // Normal clipped to +-limit standard deviations.
  double normal_clipped(double limit = 2.5) {
    const double x = normal();
    return x > limit ? limit : (x < -limit ? -limit : x);
  }
  // A cheap approximately normal deviate (Irwin-Hall sum of four 16-bit uniforms, unit
  // variance, bounded to +-3.46): used for per-sample measurement noise in the hot loop.
  float fast_normal() {
    const uint64_t r = next();
    const uint32_t a = r & 0xffff, b = (r >> 16) & 0xffff, c = (r >> 32) & 0xffff, d = r >> 48;
    const float sum = static_cast<float>(a + b + c + d) * (1.0f / 65536.0f);
    return (sum - 2.0f) * 1.7320508f;
  }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4];
};

}  // namespace quadmotion::synth
