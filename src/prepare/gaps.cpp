// Gap filling: short interior gaps of a marker are bridged by a cubic through the two valid
// samples on each side; long gaps and gaps at the start or end stay NaN and are reported.
#include <cmath>

#include "prepare_internal.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"

namespace quadmotion::prepare {

bool GapFillOptions::IsValid(std::string* error) const {
  if (!std::isfinite(max_gap_seconds) || max_gap_seconds < 0.0) {
    if (error)
      *error = "max_gap_seconds must be a finite number >= 0, found " + std::to_string(max_gap_seconds);
    return false;
  }
  return true;
}

namespace detail {

std::vector<GapRun> find_gaps(const Motion& motion, int m) {
  std::vector<GapRun> runs;
  const int64_t n = motion.num_frames;
  int64_t f = 0;
  while (f < n) {
    if (sample_present(motion, f, m)) {
      ++f;
      continue;
    }
    int64_t start = f;
    while (f < n && !sample_present(motion, f, m)) ++f;
    runs.push_back({start, f - start});
  }
  return runs;
}

}  // namespace detail

namespace {

// Interpolates the gap (a, b) exclusive of marker m, where a and b are valid frames. With
// valid frames a-1 and b+1 as well, the cubic through the four samples (a-1, a, b, b+1) is
// used: it reproduces cubic polynomials exactly and matches both end slopes to second
// order. Otherwise the gap is bridged by a straight line from a to b. `cubic` says whether
// a - 1 and b + 1 were valid in the original data (a filled gap never feeds another one).
void fill_one(Motion& motion, int m, int64_t a, int64_t b, bool cubic) {
  const double t[4] = {static_cast<double>(a - 1), static_cast<double>(a), static_cast<double>(b),
                       static_cast<double>(b + 1)};
  for (int64_t f = a + 1; f < b; ++f) {
    float* out = motion.at(f, m);
    const double x = static_cast<double>(f);
    if (cubic) {
      double w[4];
      for (int i = 0; i < 4; ++i) {
        double li = 1.0;
        for (int k = 0; k < 4; ++k)
          if (k != i) li *= (x - t[k]) / (t[i] - t[k]);
        w[i] = li;
      }
      const float* p[4] = {motion.at(a - 1, m), motion.at(a, m), motion.at(b, m), motion.at(b + 1, m)};
      for (int ax = 0; ax < 3; ++ax)
        out[ax] = static_cast<float>(w[0] * p[0][ax] + w[1] * p[1][ax] + w[2] * p[2][ax] + w[3] * p[3][ax]);
    } else {
      const double u = (x - t[1]) / (t[2] - t[1]);
      const float* pa = motion.at(a, m);
      const float* pb = motion.at(b, m);
      for (int ax = 0; ax < 3; ++ax) out[ax] = static_cast<float>((1.0 - u) * pa[ax] + u * pb[ax]);
    }
  }
}

}  // namespace

GapFillSummary fill_gaps(Motion& motion, const GapFillOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("gap filling: " + error);
  motion.validate();
  const int64_t max_frames = static_cast<int64_t>(std::floor(options.max_gap_seconds * motion.fps + 1e-9));
  GapFillSummary summary;
  for (int m = 0; m < motion.num_markers(); ++m) {
    // Gaps are found on the original data first, so a filled gap never feeds another one.
    const auto runs = detail::find_gaps(motion, m);
    if (runs.empty()) continue;
    MarkerGaps g;
    g.marker = motion.markers[static_cast<size_t>(m)];
    for (size_t i = 0; i < runs.size(); ++i) {
      const auto& run = runs[i];
      const int64_t a = run.start - 1, b = run.start + run.length;  // valid neighbours
      const bool interior = a >= 0 && b < motion.num_frames;
      if (interior && run.length <= max_frames) {
        const bool left2 = a >= 1 && (i == 0 || runs[i - 1].start + runs[i - 1].length < a);
        const bool right2 = b + 1 < motion.num_frames && (i + 1 == runs.size() || runs[i + 1].start > b + 1);
        fill_one(motion, m, a, b, left2 && right2);
        ++g.filled;
        summary.samples_filled += run.length;
      } else {
        ++g.left;
        g.frames_left += run.length;
        g.longest_left = std::max(g.longest_left, run.length);
      }
    }
    summary.markers.push_back(g);
  }
  return summary;
}

}  // namespace quadmotion::prepare
