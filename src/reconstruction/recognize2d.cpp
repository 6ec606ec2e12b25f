// Robust recognition from real 2D keypoints (reconstruction.hpp "Robust recognition"):
// likelihood threshold, an exact search over the points present, left/right swap
// invariance, a size trend for walks towards / away from the camera, kNN and LNG voting over
// the multi-view index, and temporal smoothing of the votes.
#include "quadmotion/reconstruction/recognize2d.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "quadmotion/error.hpp"
#include "quadmotion/reconstruction/input2d.hpp"
#include "quadmotion/reconstruction/multiview_index.hpp"
#include "recognition/voting.hpp"

namespace quadmotion::reconstruction {

namespace {

using index::Neighbour;

// Point permutations of the four swap variants: identity, fore pair, hind pair, both
// (points: head, LF, RF, LH, RH).
constexpr std::array<std::array<int, 5>, 4> kSwaps = {{
    {0, 1, 2, 3, 4},
    {0, 2, 1, 3, 4},
    {0, 1, 2, 4, 3},
    {0, 2, 1, 4, 3},
}};

std::string fmt_number(double v) {
  std::ostringstream ss;
  ss << v;
  return ss.str();
}

bool by_distance(const Neighbour& a, const Neighbour& b) {
  return a.distance < b.distance || (a.distance == b.distance && a.row < b.row);
}

// `query` with its points permuted by `perm` (point i goes to slot perm[i]) and centred on
// the points present; returns the number present.
int permuted_centred(const float* query, const std::array<int, 5>& perm, float* out) {
  double cx = 0, cy = 0;
  int n = 0;
  for (int i = 0; i < 5; ++i) {
    const int s = perm[static_cast<size_t>(i)];
    out[s * 2] = query[i * 2];
    out[s * 2 + 1] = query[i * 2 + 1];
    if (std::isfinite(query[i * 2]) && std::isfinite(query[i * 2 + 1])) {
      cx += query[i * 2], cy += query[i * 2 + 1], ++n;
    } else {
      out[s * 2] = out[s * 2 + 1] = kMissing;
    }
  }
  if (n == 0) return 0;
  cx /= n, cy /= n;
  for (int s = 0; s < 5; ++s)
    if (!std::isnan(out[s * 2]))
      out[s * 2] -= static_cast<float>(cx), out[s * 2 + 1] -= static_cast<float>(cy);
  return n;
}

// Keeps the k best (distance, row) of a stream of candidates.
class TopK {
 public:
  explicit TopK(int k) : k_(static_cast<size_t>(k)) { heap_.reserve(k_ + 1); }
  double bound() const {
    return heap_.size() < k_ ? std::numeric_limits<double>::infinity() : heap_.front().d2;
  }
  void add(double d2, int64_t row) {
    if (heap_.size() == k_ && !(d2 < heap_.front().d2 || (d2 == heap_.front().d2 && row < heap_.front().row)))
      return;
    heap_.push_back({d2, row});
    std::push_heap(heap_.begin(), heap_.end(), less);
    if (heap_.size() > k_) {
      std::pop_heap(heap_.begin(), heap_.end(), less);
      heap_.pop_back();
    }
  }
  std::vector<Neighbour> sorted() const {
    std::vector<Neighbour> out;
    for (const auto& c : heap_) out.push_back({c.row, static_cast<float>(std::sqrt(std::max(0.0, c.d2)))});
    std::sort(out.begin(), out.end(), by_distance);
    return out;
  }

 private:
  struct Cand {
    double d2;
    int64_t row;
  };
  static bool less(const Cand& a, const Cand& b) { return a.d2 < b.d2 || (a.d2 == b.d2 && a.row < b.row); }
  size_t k_;
  std::vector<Cand> heap_;
};

}  // namespace

bool Recognition2DOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (!recognizer.IsValid(error)) return false;
  if (!(min_likelihood >= 0 && min_likelihood <= 1))
    return fail("the likelihood threshold must lie in [0, 1], found " + fmt_number(min_likelihood));
  if (min_points < 2 || min_points > 5)
    return fail("min_points must lie in 2..5, found " + std::to_string(min_points));
  if (!(smooth_seconds >= 0) || !std::isfinite(smooth_seconds))
    return fail("the smoothing window must be >= 0 s, found " + fmt_number(smooth_seconds));
  if (!(scale >= 0) || !std::isfinite(scale))
    return fail("the scale must be >= 0, found " + fmt_number(scale));
  if (!(unswap_cost >= 0) || !std::isfinite(unswap_cost))
    return fail("the unswap cost must be >= 0, found " + fmt_number(unswap_cost));
  return true;
}

// The scan: d^2 = |q_S|^2 - 2 (r . w_x + u . w_y) + <G, r r^T + u u^T> per (pose row, view),
// where q_S is the query centred on the points present S, w_x = sum_i q_x,i P_i,
// w_y = sum_i q_y,i P_i and G = sum_i P_i P_i^T - |S| m m^T (m = mean of P_i over S) from
// the normalised 3D points P_i of the pose: the orthographic projection is linear, so
// centring the projected points on S is projecting the 3D points centred on S. The entries
// are exactly these projections (project_f2d10), so this is their distance, in double.
std::vector<Neighbour> subset_knn(const MultiViewIndex& mv, const float* query, int k, bool swap_invariant,
                                  const index::RowRanges* excluded) {
  return subset_knn(mv.prior(), query, k, swap_invariant, excluded);
}

// Over 80 lines: the per-pose coefficients and the scan over (trial, view) runs share them.
std::vector<Neighbour> subset_knn(const MultiViewPrior& mv, const float* query, int k, bool swap_invariant,
                                  const index::RowRanges* excluded) {
  if (k < 1) throw InvalidArgument("quadmotion: subset kNN: k must be >= 1, found " + std::to_string(k));
  const features::FeatureDatabase& pts = mv.poses().points;
  const int64_t poses = pts.rows();
  const int nvar = swap_invariant ? 4 : 1;
  // Per variant and pose row: |q|^2 (per variant), w_x (3), w_y (3), G (6: xx yy zz xy xz yz).
  std::vector<double> qq(static_cast<size_t>(nvar));
  std::vector<double> coef(static_cast<size_t>(nvar * poses * 12));
  int present = 0;
  for (int v = 0; v < nvar; ++v) {
    std::array<float, kDim2D> q{};
    present = permuted_centred(query, kSwaps[static_cast<size_t>(v)], q.data());
    double s = 0;
    for (int d = 0; d < kDim2D; ++d)
      if (!std::isnan(q[static_cast<size_t>(d)]))
        s += static_cast<double>(q[static_cast<size_t>(d)]) * q[static_cast<size_t>(d)];
    qq[static_cast<size_t>(v)] = s;
    for (int64_t r = 0; r < poses; ++r) {
      const float* P = pts.values().data() + r * features::kFeatureDim;
      double* c = coef.data() + (static_cast<size_t>(v) * poses + r) * 12;
      std::fill(c, c + 12, 0.0);
      double m[3] = {0, 0, 0};
      for (int i = 0; i < 5; ++i) {
        const float qx = q[static_cast<size_t>(i * 2)], qy = q[static_cast<size_t>(i * 2 + 1)];
        if (std::isnan(qx)) continue;
        const double X = P[i * 3], Y = P[i * 3 + 1], Z = P[i * 3 + 2];
        c[0] += qx * X, c[1] += qx * Y, c[2] += qx * Z;
        c[3] += qy * X, c[4] += qy * Y, c[5] += qy * Z;
        c[6] += X * X, c[7] += Y * Y, c[8] += Z * Z, c[9] += X * Y, c[10] += X * Z, c[11] += Y * Z;
        m[0] += X, m[1] += Y, m[2] += Z;
      }
      const double n = present;
      c[6] -= m[0] * m[0] / n, c[7] -= m[1] * m[1] / n, c[8] -= m[2] * m[2] / n;
      c[9] -= m[0] * m[1] / n, c[10] -= m[0] * m[2] / n, c[11] -= m[1] * m[2] / n;
    }
  }
  if (present < 2) throw InvalidArgument("quadmotion: subset kNN: the query needs at least two points");
  TopK top(k);
  // The (trial, view) runs of the entries in row order (the index's layout, MultiViewPrior).
  const int nv = mv.grid().size();
  for (size_t j = 0; j < pts.trials.size() * static_cast<size_t>(nv); ++j) {
    const features::FeatureTrial& t = pts.trials[j / static_cast<size_t>(nv)];
    if (t.num_rows <= 0) continue;
    const int view = static_cast<int>(j % static_cast<size_t>(nv));
    const int64_t first = nv * t.first_row + view * t.num_rows, count = t.num_rows;
    assert(mv.view_of(first) == view && mv.pose_row(first) == t.first_row);
    const ViewBasis b = view_basis(mv.grid().view(view));
    const double* R = b.right.data();
    const double* U = b.up.data();
    const double H[6] = {R[0] * R[0] + U[0] * U[0],       R[1] * R[1] + U[1] * U[1],
                         R[2] * R[2] + U[2] * U[2],       2 * (R[0] * R[1] + U[0] * U[1]),
                         2 * (R[0] * R[2] + U[0] * U[2]), 2 * (R[1] * R[2] + U[1] * U[2])};
    const int64_t pose0 = t.first_row;
    // Rows of this pseudo-trial that are excluded: none, all, or some (checked per row).
    bool partial = false;
    if (excluded && !excluded->empty()) {
      const bool a = excluded->contains(first), z = excluded->contains(first + count - 1);
      bool any = a || z;
      for (const auto& [lo, hi] : excluded->ranges) any = any || (lo < first + count && hi > first);
      if (a && z) {
        bool whole = false;
        for (const auto& [lo, hi] : excluded->ranges) whole = whole || (lo <= first && hi >= first + count);
        if (whole) continue;
      }
      partial = any;
    }
    for (int64_t i = 0; i < count; ++i) {
      if (partial && excluded->contains(first + i)) continue;
      double best = std::numeric_limits<double>::infinity();
      for (int v = 0; v < nvar; ++v) {
        const double* c = coef.data() + (static_cast<size_t>(v) * poses + pose0 + i) * 12;
        const double d2 =
            qq[static_cast<size_t>(v)] -
            2 * (R[0] * c[0] + R[1] * c[1] + R[2] * c[2] + U[0] * c[3] + U[1] * c[4] + U[2] * c[5]) +
            H[0] * c[6] + H[1] * c[7] + H[2] * c[8] + H[3] * c[9] + H[4] * c[10] + H[5] * c[11];
        best = std::min(best, d2);
      }
      top.add(std::max(0.0, best), first + i);
    }
  }
  return top.sorted();
}

int64_t unswap_track(std::vector<float>& points, std::vector<float>& likelihood, int64_t frames,
                     double cost) {
  if (frames < 2) return 0;
  // The track's size: the median RMS size of its complete frames.
  std::vector<double> sizes;
  for (int64_t f = 0; f < frames; ++f) {
    const float* p = points.data() + f * kDim2D;
    bool ok = true;
    for (int d = 0; d < kDim2D; ++d) ok = ok && std::isfinite(p[d]);
    if (!ok) continue;
    double cx = 0, cy = 0, s2 = 0;
    for (int i = 0; i < 5; ++i) cx += p[i * 2] / 5.0, cy += p[i * 2 + 1] / 5.0;
    for (int i = 0; i < 5; ++i) s2 += std::pow(p[i * 2] - cx, 2) + std::pow(p[i * 2 + 1] - cy, 2);
    sizes.push_back(std::sqrt(s2 / 5));
  }
  if (sizes.empty()) return 0;
  std::nth_element(sizes.begin(), sizes.begin() + static_cast<std::ptrdiff_t>(sizes.size() / 2), sizes.end());
  const double size = sizes[sizes.size() / 2];
  if (!(size > 0)) return 0;
  int64_t exchanged = 0;
  for (int a : {1, 3}) {
    const int b = a + 1;
    // Point i of frame f under state s (0 as given, 1 exchanged): NaN when missing.
    auto at = [&](int64_t f, int i, int s) -> const float* {
      const int k = s == 0 ? i : (i == a ? b : a);
      return points.data() + f * kDim2D + k * 2;
    };
    auto motion = [&](int64_t f, int s_prev, int s) {
      double c = 0;
      for (int i : {a, b}) {
        const float* p = at(f, i, s);
        const float* q = at(f - 1, i, s_prev);
        if (std::isfinite(p[0]) && std::isfinite(q[0])) c += std::hypot(p[0] - q[0], p[1] - q[1]) / size;
      }
      return c;
    };
    std::vector<std::array<double, 2>> best(static_cast<size_t>(frames));
    std::vector<std::array<int, 2>> from(static_cast<size_t>(frames));
    best[0] = {0.0, cost};
    for (int64_t f = 1; f < frames; ++f)
      for (int s = 0; s < 2; ++s) {
        const double c0 = best[static_cast<size_t>(f - 1)][0] + motion(f, 0, s);
        const double c1 = best[static_cast<size_t>(f - 1)][1] + motion(f, 1, s);
        // A tie keeps the labels as given.
        const int prev = c1 < c0 ? 1 : 0;
        best[static_cast<size_t>(f)][static_cast<size_t>(s)] = std::min(c0, c1) + (s == 1 ? cost : 0.0);
        from[static_cast<size_t>(f)][static_cast<size_t>(s)] = prev;
      }
    int s = best[static_cast<size_t>(frames - 1)][1] < best[static_cast<size_t>(frames - 1)][0] ? 1 : 0;
    for (int64_t f = frames - 1; f >= 0; --f) {
      if (s == 1) {
        float* p = points.data() + f * kDim2D;
        std::swap(p[a * 2], p[b * 2]);
        std::swap(p[a * 2 + 1], p[b * 2 + 1]);
        if (!likelihood.empty())
          std::swap(likelihood[static_cast<size_t>(f * 5 + a)], likelihood[static_cast<size_t>(f * 5 + b)]);
        ++exchanged;
      }
      if (f > 0) s = from[static_cast<size_t>(f)][static_cast<size_t>(s)];
    }
  }
  return exchanged;
}

namespace {

double rms_size(const float* q10) {
  double cx = 0, cy = 0;
  for (int i = 0; i < 5; ++i) cx += q10[i * 2], cy += q10[i * 2 + 1];
  cx /= 5, cy /= 5;
  double s = 0;
  for (int i = 0; i < 5; ++i)
    s += (q10[i * 2] - cx) * (q10[i * 2] - cx) + (q10[i * 2 + 1] - cy) * (q10[i * 2 + 1] - cy);
  return std::sqrt(s / 5);
}

bool complete(const float* q10) {
  for (int d = 0; d < kDim2D; ++d)
    if (std::isnan(q10[d])) return false;
  return true;
}

// Least squares line y = a + b x; returns b (0 with fewer than two distinct x).
double slope(const std::vector<double>& x, const std::vector<double>& y, double* intercept) {
  const size_t n = x.size();
  double mx = 0, my = 0;
  for (size_t i = 0; i < n; ++i) mx += x[i], my += y[i];
  mx /= static_cast<double>(n), my /= static_cast<double>(n);
  double sxx = 0, sxy = 0;
  for (size_t i = 0; i < n; ++i) sxx += (x[i] - mx) * (x[i] - mx), sxy += (x[i] - mx) * (y[i] - my);
  const double b = sxx > 0 ? sxy / sxx : 0;
  *intercept = my - b * mx;
  return b;
}

// Least squares line y = a + b x with one refit without the points far off it (a swapped or
// wild frame): residuals beyond 3 robust standard deviations (1.4826 x their median).
void robust_line(const std::vector<double>& x, const std::vector<double>& y, double* a, double* b) {
  *b = slope(x, y, a);
  std::vector<double> res;
  for (size_t i = 0; i < x.size(); ++i) res.push_back(std::abs(y[i] - *a - *b * x[i]));
  std::vector<double> sorted = res;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2),
                   sorted.end());
  const double cut = 3.0 * 1.4826 * sorted[sorted.size() / 2];
  std::vector<double> x2, y2;
  for (size_t i = 0; i < x.size(); ++i)
    if (res[i] <= cut) x2.push_back(x[i]), y2.push_back(y[i]);
  if (x2.size() >= 8) *b = slope(x2, y2, a);
}

double median_of(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// The database's withers height over its lowest hoof (mm): the median over its frames of
// -min z of the four hooves in the normalised frame (root = withers at the origin).
double withers_height(const MultiViewPrior& mv) {
  const features::FeatureDatabase& pts = mv.poses().points;
  std::vector<double> h;
  const int64_t step = std::max<int64_t>(1, pts.rows() / 5000);
  for (int64_t r = 0; r < pts.rows(); r += step) {
    const float* P = pts.values().data() + r * features::kFeatureDim;
    double low = std::numeric_limits<double>::infinity();
    for (int i = 1; i < 5; ++i) low = std::min(low, static_cast<double>(P[i * 3 + 2]));
    if (std::isfinite(low)) h.push_back(-low);
  }
  return h.empty() ? 1.0 : median_of(h);
}

// The smoothed decision of one method: sum of the vote shares over the window.
void smooth(std::vector<recognition::FrameResult>& frames, recognition::Method m, int half, int classes,
            const recognition::RecognizerOptions& o) {
  const size_t n = frames.size();
  std::vector<std::vector<double>> share(n, std::vector<double>(static_cast<size_t>(classes), 0.0));
  std::vector<char> votes(n, 0);
  for (size_t f = 0; f < n; ++f) {
    const recognition::Votes& v = frames[f].votes(m);
    if (!frames[f].valid || v.voters < std::max(1, o.min_votes)) continue;
    votes[f] = 1;
    for (int c = 0; c < classes; ++c)
      share[f][static_cast<size_t>(c)] = static_cast<double>(v.counts[static_cast<size_t>(c)]) / v.voters;
  }
  std::vector<int> label(n, -1);
  for (size_t f = 0; f < n; ++f) {
    std::vector<double> sum(static_cast<size_t>(classes), 0.0);
    double total = 0;
    const size_t lo = f >= static_cast<size_t>(half) ? f - static_cast<size_t>(half) : 0;
    const size_t hi = std::min(n - 1, f + static_cast<size_t>(half));
    for (size_t g = lo; g <= hi; ++g) {
      if (!votes[g]) continue;
      for (int c = 0; c < classes; ++c) sum[static_cast<size_t>(c)] += share[g][static_cast<size_t>(c)];
      total += 1;
    }
    if (total == 0) continue;
    int best = -1;
    double b1 = -1, b2 = -1;
    for (int c = 0; c < classes; ++c) {
      const double s = sum[static_cast<size_t>(c)];
      if (s > b1)
        b2 = b1, b1 = s, best = c;
      else if (s > b2)
        b2 = s;
    }
    const double lead = b1 - std::max(0.0, b2);
    if (lead <= 1e-12 || lead < o.margin * total) continue;
    label[f] = best;
  }
  for (size_t f = 0; f < n; ++f) {
    recognition::Votes& v = frames[f].votes(m);
    v.label = label[f];
  }
}

}  // namespace

Recognition2DResult recognize_2d(const MultiViewIndex& mv, const Input2D& input,
                                 const Recognition2DOptions& options, const index::RowRanges& excluded) {
  const IndexNeighbours source(mv.index());
  return recognize_2d(mv.prior(), mv.entries(), source, input, options, excluded);
}

// Over 80 lines: one pass per track whose stages (unswap, scale, merged kNN, LNG, smoothing) share per-frame
// buffers.
Recognition2DResult recognize_2d(const MultiViewPrior& mv, const features::RowMap& entries,
                                 const NeighbourSource& source, const Input2D& input,
                                 const Recognition2DOptions& options, const index::RowRanges& excluded) {
  if (entries.rows() != mv.size())
    throw InvalidArgument("quadmotion: recognition from 2D: the entry map has " +
                          std::to_string(entries.rows()) + " rows, the prior " + std::to_string(mv.size()) +
                          " entries");
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: recognition from 2D: " + error);
  if (input.points.size() != static_cast<size_t>(input.frames) * kDim2D)
    throw InvalidArgument("quadmotion: 2D input '" + input.source +
                          "': " + std::to_string(input.points.size()) + " values for " +
                          std::to_string(input.frames) + " frames of 10");
  if (!(input.fps > 0)) throw InvalidArgument("quadmotion: 2D input '" + input.source + "': no frame rate");
  const auto t0 = std::chrono::steady_clock::now();
  const int64_t n = input.frames;
  const bool has_lk = input.likelihood.size() == static_cast<size_t>(n) * 5;
  // 1. Points below the likelihood threshold are missing; a frame is usable with min_points.
  std::vector<float> pts(input.points);
  std::vector<char> usable(static_cast<size_t>(n), 0);
  Recognition2DResult out;
  const int need = options.missing_search ? options.min_points : 5;
  for (int64_t f = 0; f < n; ++f) {
    int present = 0;
    for (int i = 0; i < 5; ++i) {
      float* p = pts.data() + f * kDim2D + i * 2;
      const bool low =
          has_lk && !(input.likelihood[static_cast<size_t>(f * 5 + i)] >= options.min_likelihood);
      if (low || !std::isfinite(p[0]) || !std::isfinite(p[1]))
        p[0] = p[1] = kMissing;
      else
        ++present;
    }
    if (present >= need) usable[static_cast<size_t>(f)] = 1, ++out.usable;
    if (present == 5) ++out.complete;
  }
  if (out.usable == 0)
    throw InvalidArgument(
        "quadmotion: 2D input '" + input.source + "': no usable frame: each of its " + std::to_string(n) +
        " frames has fewer than " + std::to_string(need) + " of the five points (head, four hooves)" +
        (has_lk ? " at likelihood >= " + fmt_number(options.min_likelihood) : std::string()));
  // Identity repair on the points kept (the missing ones stay missing).
  if (options.unswap) {
    std::vector<float> lk;
    out.unswapped = unswap_track(pts, lk, n, options.unswap_cost);
  }
  // 2. Scale per frame: known, or estimated after dividing out the size trend.
  std::vector<double> frame_scale(static_cast<size_t>(n), 1.0);
  const double t_mid = 0.5 * static_cast<double>(n - 1) / input.fps;
  if (options.scale > 0 || input.units == "mm") {
    out.scale = options.scale > 0 ? options.scale : 1.0;
    std::fill(frame_scale.begin(), frame_scale.end(), out.scale);
  } else {
    if (out.complete == 0)
      throw InvalidArgument(
          "quadmotion: 2D input '" + input.source +
          "': no frame has all five points above the likelihood threshold, so its scale cannot be "
          "estimated (give the scale)");
    double b = 0;
    if (options.size_trend && out.complete >= 8) {
      std::vector<double> x, y;
      for (int64_t f = 0; f < n; ++f)
        if (complete(pts.data() + f * kDim2D)) {
          x.push_back(static_cast<double>(f) / input.fps - t_mid);
          y.push_back(std::log(std::max(1e-9, rms_size(pts.data() + f * kDim2D))));
        }
      double a = 0;
      if (x.back() - x.front() >= 1.0) robust_line(x, y, &a, &b);
    }
    out.scale = 0;
    if (options.withers_scale && input.trunk.size() == static_cast<size_t>(n) * kDimTrunk) {
      // Withers above the lowest hoof, per frame with the withers and >= 3 hooves kept.
      const bool tlk = input.trunk_likelihood.size() == static_cast<size_t>(n) * 2;
      std::vector<double> x, y;
      for (int64_t f = 0; f < n; ++f) {
        const float* w = input.trunk.data() + f * kDimTrunk;
        if (!std::isfinite(w[0]) || !std::isfinite(w[1])) continue;
        if (tlk && !(input.trunk_likelihood[static_cast<size_t>(f * 2)] >= options.min_likelihood)) continue;
        int hooves = 0;
        double low = std::numeric_limits<double>::infinity();
        for (int i = 1; i < 5; ++i) {
          const float* p = pts.data() + f * kDim2D + i * 2;
          if (std::isnan(p[1])) continue;
          ++hooves;
          low = std::min(low, static_cast<double>(p[1]));
        }
        if (hooves < 3 || !(w[1] - low > 0)) continue;
        x.push_back(static_cast<double>(f) / input.fps - t_mid);
        y.push_back(std::log(w[1] - low));
      }
      if (x.size() >= 8) {
        double a = 0, bw = 0;
        if (options.size_trend && x.back() - x.front() >= 1.0)
          robust_line(x, y, &a, &bw);
        else
          a = median_of(y);
        b = bw;
        out.scale = withers_height(mv) / std::exp(a);
      }
    }
    if (out.scale == 0) {
      Input2D flat;
      flat.source = input.source;
      flat.fps = input.fps;
      flat.frames = n;
      flat.units = input.units;
      flat.points = pts;
      for (int64_t f = 0; f < n; ++f) {
        const double g = std::exp(-b * (static_cast<double>(f) / input.fps - t_mid));
        for (int d = 0; d < kDim2D; ++d)
          flat.points[static_cast<size_t>(f * kDim2D + d)] *= static_cast<float>(g);
      }
      out.scale = estimate_scale(mv, source, flat, 3, excluded.empty() ? nullptr : &excluded);
    }
    out.size_trend_per_s = b;
    for (int64_t f = 0; f < n; ++f)
      frame_scale[static_cast<size_t>(f)] =
          out.scale * std::exp(-b * (static_cast<double>(f) / input.fps - t_mid));
  }
  // 3. Per frame: neighbours under the swap-invariant distance over the points present.
  recognition::RecognizerOptions ro = options.recognizer;
  const double index_fps = mv.options().fps > 0 ? mv.options().fps : input.fps;
  ro.graph.s_max = std::max(1, static_cast<int>(std::ceil(ro.graph.s_max * index_fps / input.fps - 1e-9)));
  retrieval::LngGraphOptions go;
  go.s_max = ro.graph.s_max;
  go.allow_zero_step = ro.graph.allow_zero_step;
  go.window = ro.graph.window;
  retrieval::LngGraph graph(entries, go);
  const recognition::ClassMap classes = recognition::class_map(entries);
  const int nc = classes.size();
  const index::RowRanges* ex = excluded.empty() ? nullptr : &excluded;
  const int nvar = options.swap_invariant ? 4 : 1;
  // The methods of recognition::kMethods vote as in the Recognizer, under the 2D rule: no
  // gate (its radius is calibrated on 3D features), and only paths over the whole window vote,
  // each one (no shorter-path fallback, no joining of overlapping paths, no time-warp bound).
  recognition::RecognizerOptions vote_options = ro;
  vote_options.path_fraction = 1.0;
  vote_options.distinct_paths = false;
  vote_options.max_warp = 0;  // the time-warp bound was cross-validated on 3D features only
  constexpr double kNoGate = std::numeric_limits<double>::infinity();
  std::vector<std::pair<int64_t, int64_t>> segments;
  std::vector<Neighbour> knn, merged, by_row;
  std::vector<recognition::FrameResult> frames(static_cast<size_t>(n));
  for (int64_t f = 0; f < n; ++f) {
    recognition::FrameResult& r = frames[static_cast<size_t>(f)];
    r.frame = f;
    for (const recognition::MethodInfo& m : recognition::kMethods)
      r.votes(m.method).counts.assign(static_cast<size_t>(nc), 0);
    r.nearest = r.best_path = std::numeric_limits<double>::infinity();
    r.valid = usable[static_cast<size_t>(f)] != 0;
    if (!r.valid) {
      graph.reset();
      continue;
    }
    std::array<float, kDim2D> q{};
    for (int d = 0; d < kDim2D; ++d)
      q[static_cast<size_t>(d)] =
          static_cast<float>(pts[static_cast<size_t>(f * kDim2D + d)] * frame_scale[static_cast<size_t>(f)]);
    if (complete(q.data())) {
      merged.clear();
      // The swap variants' searches in one batch (one round trip to a sharded source).
      std::array<float, 4 * kDim2D> qv{};
      for (int v = 0; v < nvar; ++v)
        permuted_centred(q.data(), kSwaps[static_cast<size_t>(v)], qv.data() + v * kDim2D);
      std::vector<std::vector<Neighbour>> found = source.knn_batch(qv.data(), nvar, ro.k, ex);
      float best_id = std::numeric_limits<float>::infinity(), best_swap = best_id;
      for (int v = 0; v < nvar; ++v) {
        knn = std::move(found[static_cast<size_t>(v)]);
        if (!knn.empty())
          (v == 0 ? best_id : best_swap) = std::min(v == 0 ? best_id : best_swap, knn.front().distance);
        merged.insert(merged.end(), knn.begin(), knn.end());
      }
      if (best_swap < best_id) ++out.swapped;
      // The least distance per row, then the k best.
      std::sort(merged.begin(), merged.end(), [](const Neighbour& a, const Neighbour& b) {
        return a.row < b.row || (a.row == b.row && a.distance < b.distance);
      });
      merged.erase(std::unique(merged.begin(), merged.end(),
                               [](const Neighbour& a, const Neighbour& b) { return a.row == b.row; }),
                   merged.end());
      std::sort(merged.begin(), merged.end(), by_distance);
      if (merged.size() > static_cast<size_t>(ro.k)) merged.resize(static_cast<size_t>(ro.k));
      knn.swap(merged);
    } else {
      knn = subset_knn(mv, q.data(), ro.k, options.swap_invariant, ex);
      if (options.swap_invariant && !knn.empty()) {
        const std::vector<Neighbour> id = subset_knn(mv, q.data(), 1, false, ex);
        if (!id.empty() && knn.front().distance < id.front().distance) ++out.swapped;
      }
    }
    if (!knn.empty()) r.nearest = knn.front().distance;
    if (ro.lng) {
      by_row = knn;  // the graph takes a layer in row order; the kNN votes keep distance order
      std::sort(by_row.begin(), by_row.end(),
                [](const Neighbour& a, const Neighbour& b) { return a.row < b.row; });
      graph.push(by_row);
    }
    const recognition::VoteContext context{
        knn, graph, classes.row_class.data(), entries.row_trial, vote_options, kNoGate, kNoGate, segments};
    for (const recognition::MethodInfo& m : recognition::kMethods) {
      if (m.uses_graph && !ro.lng) continue;
      recognition::Votes& v = r.votes(m.method);
      m.vote(context, v, r);
      v.label = recognition::decide(v.counts, v.voters, ro);
    }
  }
  out.raw.classes = classes.names;
  out.raw.frames = frames;
  // 4. Temporal smoothing of the votes.
  const int half = static_cast<int>(std::lround(options.smooth_seconds * input.fps / 2));
  if (half > 0) {
    for (const recognition::MethodInfo& m : recognition::kMethods)
      if (!m.uses_graph || ro.lng) smooth(frames, m.method, half, nc, ro);
  }
  out.result.classes = classes.names;
  out.result.frames = std::move(frames);
  out.result.seconds = out.raw.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace quadmotion::reconstruction
