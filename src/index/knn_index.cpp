// Exact kNN: our kd-tree for large databases, a blocked brute-force scan for small ones, and
// nanoflann's kd-tree for comparison (IndexMethod::kNanoflann). All rank candidates with the same
// squared_distance() and the same (distance, row) order, so they return identical answers
// (tests/index/knn_index_test.cpp checks this).
#include <immintrin.h>

#include <algorithm>
#include <atomic>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <nanoflann.hpp>
#include <thread>

#include "quadmotion/error.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/parallel.hpp"

namespace quadmotion::index {

bool IndexOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (leaf_size < 1) return fail("leaf size must be >= 1, found " + std::to_string(leaf_size));
  if (brute_force_max_rows < -1)
    return fail("brute_force_max_rows must be -1 (by rows, k and dimension) or >= 0, found " +
                std::to_string(brute_force_max_rows));
  return true;
}

bool RowRanges::contains(int64_t row) const {
  // First range whose end is beyond the row.
  auto it =
      std::upper_bound(ranges.begin(), ranges.end(), row,
                       [](int64_t r, const std::pair<int64_t, int64_t>& range) { return r < range.second; });
  return it != ranges.end() && it->first <= row;
}

void RowRanges::add(int64_t first, int64_t last) {
  if (last <= first) return;
  ranges.emplace_back(first, last);
  std::sort(ranges.begin(), ranges.end());
  std::vector<std::pair<int64_t, int64_t>> merged;
  for (const auto& r : ranges) {
    if (!merged.empty() && r.first <= merged.back().second)
      merged.back().second = std::max(merged.back().second, r.second);
    else
      merged.push_back(r);
  }
  ranges = std::move(merged);
}

float squared_distance(const float* a, const float* b, int dim) {
  // Sequential accumulation in float: the brute-force scan vectorises across rows (one lane
  // per row, dimensions in this same order), so its sums are bit-identical to this one.
  float s = 0.0f;
  for (int d = 0; d < dim; ++d) {
    const float diff = a[d] - b[d];
    s += diff * diff;
  }
  return s;
}

namespace {

// (squared distance, row) pairs ordered lexicographically; the heap keeps the k smallest.
struct Candidate {
  float d2;
  int64_t row;
  bool operator<(const Candidate& o) const { return d2 < o.d2 || (d2 == o.d2 && row < o.row); }
};

// Bounded max-heap of the k best candidates so far.
class TopK {
 public:
  TopK(int k, std::vector<Candidate>& storage) : k_(static_cast<size_t>(k)), heap_(storage) { heap_.clear(); }
  bool full() const { return heap_.size() >= k_; }
  size_t size() const { return heap_.size(); }
  // Candidates strictly worse than this cannot enter.
  float worst() const { return full() ? heap_.front().d2 : std::numeric_limits<float>::infinity(); }
  void offer(float d2, int64_t row) {
    if (!full()) {
      heap_.push_back({d2, row});
      std::push_heap(heap_.begin(), heap_.end());
    } else if (Candidate{d2, row} < heap_.front()) {
      std::pop_heap(heap_.begin(), heap_.end());
      heap_.back() = {d2, row};
      std::push_heap(heap_.begin(), heap_.end());
    }
  }
  void finish(std::vector<Neighbour>& out) {
    std::sort(heap_.begin(), heap_.end());
    out.resize(heap_.size());
    for (size_t i = 0; i < heap_.size(); ++i) out[i] = {heap_[i].row, std::sqrt(heap_[i].d2)};
  }

 private:
  size_t k_;
  std::vector<Candidate>& heap_;
};

// nanoflann result-set interface over TopK. worstDist() is widened by a relative 1e-5 so
// that points tying with the current k-th (and subtrees whose float lower bound rounds a
// hair above it) are still offered; TopK then decides exactly.
class TreeResultSet {
 public:
  TreeResultSet(TopK& top, const RowRanges* excluded, const uint32_t* row_of)
      : top_(top), excluded_(excluded), row_of_(row_of) {}
  size_t size() const { return top_.size(); }
  bool full() const { return top_.full(); }
  // `position` is a point's place in the leaf-ordered copy; row_of_ maps it to its row.
  bool addPoint(float d2, uint32_t position) {
    const int64_t row = row_of_[position];
    if (excluded_ && excluded_->contains(row)) return true;
    top_.offer(d2, row);
    return true;
  }
  float worstDist() const {
    const float w = top_.worst();
    return std::isinf(w) ? w : w + w * 1e-5f + FLT_MIN;
  }

 private:
  TopK& top_;
  const RowRanges* excluded_;
  const uint32_t* row_of_;
};

struct DataAdaptor {
  const float* data;
  int64_t rows;
  int dim;
  size_t kdtree_get_point_count() const { return static_cast<size_t>(rows); }
  float kdtree_get_pt(size_t idx, size_t d) const { return data[idx * dim + d]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

struct Metric {
  using ElementType = float;
  using DistanceType = float;
  const DataAdaptor& source;
  explicit Metric(const DataAdaptor& s) : source(s) {}
  float evalMetric(const float* a, size_t b, size_t size) const {
    return squared_distance(a, source.data + b * source.dim, static_cast<int>(size));
  }
  template <typename U, typename V>
  float accum_dist(const U a, const V b, size_t) const {
    return (a - b) * (a - b);
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<Metric, DataAdaptor, -1, uint32_t>;

constexpr int kBlock = 16;  // rows per brute-force block (one AVX-512 or two AVX2 registers)

// Copies rows into blocks of kBlock rows stored dimension-major (block b, dimension d,
// lane l at ((b * dim) + d) * kBlock + l), so that one vector holds one dimension of 16 (8)
// rows; the last block is padded with zeros (its extra lanes are never offered).
std::vector<float> to_blocks(const float* data, int64_t rows, int dim) {
  const int64_t nb = (rows + kBlock - 1) / kBlock;
  std::vector<float> blocks(static_cast<size_t>(nb * dim * kBlock));
  float* out = blocks.data();
  for (int64_t b = 0; b < nb; ++b) {
    const int64_t r0 = b * kBlock;
    const int lanes = static_cast<int>(std::min<int64_t>(kBlock, rows - r0));
    for (int d = 0; d < dim; ++d, out += kBlock) {
      for (int l = 0; l < lanes; ++l) out[l] = data[(r0 + l) * dim + d];
      for (int l = lanes; l < kBlock; ++l) out[l] = 0.0f;
    }
  }
  return blocks;
}

// Squared distances of the rows of blocks [b0, b1) into d2. Lanes are rows and each lane
// accumulates in dimension order exactly like squared_distance(), so the sums are
// bit-identical (no FMA: it would round differently). The AVX2 version keeps four blocks in
// flight, so the adds of one block do not wait for the previous one.
void block_distances_scalar(const float* blocks, int dim, int64_t b0, int64_t b1, const float* q, float* d2) {
  for (int64_t b = b0; b < b1; ++b) {
    const float* base = blocks + b * dim * kBlock;
    float acc[kBlock] = {};
    for (int d = 0; d < dim; ++d) {
      const float qd = q[d];
      for (int l = 0; l < kBlock; ++l) {
        const float diff = qd - base[d * kBlock + l];
        acc[l] += diff * diff;
      }
    }
    for (int l = 0; l < kBlock; ++l) d2[(b - b0) * kBlock + l] = acc[l];
  }
}

// AVX2: a 16-row block is two registers; two blocks in flight.
__attribute__((target("avx2"))) void block_distances_avx2(const float* blocks, int dim, int64_t b0,
                                                          int64_t b1, const float* q, float* d2) {
  const int64_t stride = static_cast<int64_t>(dim) * kBlock;
  int64_t b = b0;
  for (; b + 2 <= b1; b += 2) {
    const float* base = blocks + b * stride;
    __m256 a0 = _mm256_setzero_ps(), a1 = a0, a2 = a0, a3 = a0;
    for (int d = 0; d < dim; ++d) {
      const __m256 qd = _mm256_set1_ps(q[d]);
      const float* p = base + d * kBlock;
      const __m256 x0 = _mm256_sub_ps(qd, _mm256_loadu_ps(p));
      const __m256 x1 = _mm256_sub_ps(qd, _mm256_loadu_ps(p + 8));
      const __m256 x2 = _mm256_sub_ps(qd, _mm256_loadu_ps(p + stride));
      const __m256 x3 = _mm256_sub_ps(qd, _mm256_loadu_ps(p + stride + 8));
      a0 = _mm256_add_ps(a0, _mm256_mul_ps(x0, x0));
      a1 = _mm256_add_ps(a1, _mm256_mul_ps(x1, x1));
      a2 = _mm256_add_ps(a2, _mm256_mul_ps(x2, x2));
      a3 = _mm256_add_ps(a3, _mm256_mul_ps(x3, x3));
    }
    float* out = d2 + (b - b0) * kBlock;
    _mm256_storeu_ps(out, a0);
    _mm256_storeu_ps(out + 8, a1);
    _mm256_storeu_ps(out + 16, a2);
    _mm256_storeu_ps(out + 24, a3);
  }
  for (; b < b1; ++b) {
    const float* base = blocks + b * stride;
    __m256 a0 = _mm256_setzero_ps(), a1 = a0;
    for (int d = 0; d < dim; ++d) {
      const __m256 qd = _mm256_set1_ps(q[d]);
      const __m256 x0 = _mm256_sub_ps(qd, _mm256_loadu_ps(base + d * kBlock));
      const __m256 x1 = _mm256_sub_ps(qd, _mm256_loadu_ps(base + d * kBlock + 8));
      a0 = _mm256_add_ps(a0, _mm256_mul_ps(x0, x0));
      a1 = _mm256_add_ps(a1, _mm256_mul_ps(x1, x1));
    }
    _mm256_storeu_ps(d2 + (b - b0) * kBlock, a0);
    _mm256_storeu_ps(d2 + (b - b0) * kBlock + 8, a1);
  }
}

// AVX-512: a block is one register; four blocks in flight.
__attribute__((target("avx512f"))) void block_distances_avx512(const float* blocks, int dim, int64_t b0,
                                                               int64_t b1, const float* q, float* d2) {
  const int64_t stride = static_cast<int64_t>(dim) * kBlock;
  int64_t b = b0;
  for (; b + 4 <= b1; b += 4) {
    const float* base = blocks + b * stride;
    __m512 a0 = _mm512_setzero_ps(), a1 = a0, a2 = a0, a3 = a0;
    for (int d = 0; d < dim; ++d) {
      const __m512 qd = _mm512_set1_ps(q[d]);
      const float* p = base + d * kBlock;
      const __m512 x0 = _mm512_sub_ps(qd, _mm512_loadu_ps(p));
      const __m512 x1 = _mm512_sub_ps(qd, _mm512_loadu_ps(p + stride));
      const __m512 x2 = _mm512_sub_ps(qd, _mm512_loadu_ps(p + 2 * stride));
      const __m512 x3 = _mm512_sub_ps(qd, _mm512_loadu_ps(p + 3 * stride));
      a0 = _mm512_add_ps(a0, _mm512_mul_ps(x0, x0));
      a1 = _mm512_add_ps(a1, _mm512_mul_ps(x1, x1));
      a2 = _mm512_add_ps(a2, _mm512_mul_ps(x2, x2));
      a3 = _mm512_add_ps(a3, _mm512_mul_ps(x3, x3));
    }
    float* out = d2 + (b - b0) * kBlock;
    _mm512_storeu_ps(out, a0);
    _mm512_storeu_ps(out + 16, a1);
    _mm512_storeu_ps(out + 32, a2);
    _mm512_storeu_ps(out + 48, a3);
  }
  for (; b < b1; ++b) {
    const float* base = blocks + b * stride;
    __m512 a = _mm512_setzero_ps();
    for (int d = 0; d < dim; ++d) {
      const __m512 x = _mm512_sub_ps(_mm512_set1_ps(q[d]), _mm512_loadu_ps(base + d * kBlock));
      a = _mm512_add_ps(a, _mm512_mul_ps(x, x));
    }
    _mm512_storeu_ps(d2 + (b - b0) * kBlock, a);
  }
}

// Which kernels run: the CPU's best (0 scalar, 1 AVX2, 2 AVX-512), capped by
// detail::set_simd_cap_for_testing() so that tests can check every path on one machine.
const int kCpuSimd = [] {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") ? 2 : __builtin_cpu_supports("avx2") ? 1 : 0;
}();
std::atomic<int> g_simd_cap{2};
inline int simd_level() { return std::min(kCpuSimd, g_simd_cap.load(std::memory_order_relaxed)); }

void block_distances(const float* blocks, int dim, int64_t b0, int64_t b1, const float* q, float* d2) {
  const int level = simd_level();
  if (level == 2)
    block_distances_avx512(blocks, dim, b0, b1, q, d2);
  else if (level == 1)
    block_distances_avx2(blocks, dim, b0, b1, q, d2);
  else
    block_distances_scalar(blocks, dim, b0, b1, q, d2);
}

inline uint32_t bits_of(float v) {
  uint32_t u;
  std::memcpy(&u, &v, sizeof u);
  return u;
}
inline float float_of(uint32_t u) {
  float v;
  std::memcpy(&v, &u, sizeof v);
  return v;
}

// A (squared distance, row) pair as one 64-bit key: non-negative floats order like their
// bit patterns, so comparing keys is comparing (distance, row) lexicographically.
inline uint64_t key_of(uint32_t d2_bits, uint32_t row) {
  return (static_cast<uint64_t>(d2_bits) << 32) | row;
}

// The candidates of a scan: every r in [0, n) with d2[r] <= threshold, in ascending row
// order, as (distance bits, row) pairs in key[] and row[]; returns how many. NaN never
// passes. n is a multiple of kBlock, and key[] and row[] have room for n + kBlock entries
// (the vector versions store whole registers).
size_t collect_scalar(const float* d2, int64_t n, float threshold, uint32_t* key, uint32_t* row) {
  size_t c = 0;
  for (int64_t r = 0; r < n; ++r) {  // branch-free: write always, advance when it passes
    key[c] = bits_of(d2[r]);
    row[c] = static_cast<uint32_t>(r);
    c += d2[r] <= threshold;
  }
  return c;
}

__attribute__((target("avx2"))) size_t collect_avx2(const float* d2, int64_t n, float threshold,
                                                    uint32_t* key, uint32_t* row) {
  const __m256 t = _mm256_set1_ps(threshold);
  size_t c = 0;
  for (int64_t r = 0; r < n; r += 8) {
    auto mask =
        static_cast<unsigned>(_mm256_movemask_ps(_mm256_cmp_ps(_mm256_loadu_ps(d2 + r), t, _CMP_LE_OQ)));
    while (mask) {
      const int l = __builtin_ctz(mask);
      key[c] = bits_of(d2[r + l]);
      row[c++] = static_cast<uint32_t>(r + l);
      mask &= mask - 1;
    }
  }
  return c;
}

// AVX-512: the passing lanes of 16 distances and of their row numbers are compressed
// within registers and stored whole (a compress straight to memory is slow on some CPUs).
__attribute__((target("avx512f,popcnt"))) size_t collect_avx512(const float* d2, int64_t n, float threshold,
                                                                uint32_t* key, uint32_t* row) {
  const __m512 t = _mm512_set1_ps(threshold);
  const __m512i step = _mm512_set1_epi32(kBlock);
  __m512i rows = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  size_t c = 0;
  for (int64_t r = 0; r < n; r += kBlock) {
    const __m512 v = _mm512_loadu_ps(d2 + r);
    const __mmask16 m = _mm512_cmp_ps_mask(v, t, _CMP_LE_OQ);
    if (m) {  // most blocks pass nothing
      _mm512_storeu_si512(key + c, _mm512_maskz_compress_epi32(m, _mm512_castps_si512(v)));
      _mm512_storeu_si512(row + c, _mm512_maskz_compress_epi32(m, rows));
      c += static_cast<size_t>(__builtin_popcount(m));
    }
    rows = _mm512_add_epi32(rows, step);
  }
  return c;
}

size_t collect(const float* d2, int64_t n, float threshold, uint32_t* key, uint32_t* row) {
  const int level = simd_level();
  if (level == 2) return collect_avx512(d2, n, threshold, key, row);
  if (level == 1) return collect_avx2(d2, n, threshold, key, row);
  return collect_scalar(d2, n, threshold, key, row);
}

// An upper bound on the j-th smallest (from 0) of the n bit patterns v[] of non-negative
// floats (+inf and NaN order last): an MSD radix select over the top three bytes, each
// level keeping only the values in the byte bucket that holds rank j, and the result the
// top of the final bucket (at most 255 ulps above the j-th value). v is overwritten. The
// counts go to four interleaved histograms: most values share their top byte, and one
// histogram would make every increment wait for the previous one's store.
uint32_t select_upper(uint32_t* v, size_t n, size_t j) {
  uint32_t prefix = 0;
  for (int shift = 24; shift >= 8; shift -= 8) {
    uint32_t h[4][256] = {};
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {
      ++h[0][(v[i] >> shift) & 255u];
      ++h[1][(v[i + 1] >> shift) & 255u];
      ++h[2][(v[i + 2] >> shift) & 255u];
      ++h[3][(v[i + 3] >> shift) & 255u];
    }
    for (; i < n; ++i) ++h[0][(v[i] >> shift) & 255u];
    auto count = [&](uint32_t d) { return size_t{h[0][d]} + h[1][d] + h[2][d] + h[3][d]; };
    uint32_t d = 0;
    size_t below = 0;
    while (below + count(d) <= j) below += count(d++);
    j -= below;
    prefix |= d << shift;
    size_t m = 0;
    for (size_t r = 0; r < n; ++r) {
      const uint32_t x = v[r];
      v[m] = x;
      m += ((x >> shift) & 255u) == d;
    }
    n = m;
  }
  return prefix | 0xffu;
}

// Writes the min(n, k) smallest of the n (distance bits, row) pairs key[i], row[i] to
// sorted[] as 64-bit keys in (distance, row) order; sorted[] needs room for n. One counting
// pass spreads the pairs over about 2n buckets by the top significant bits of key - min (a
// monotone map, so the buckets come in key order and most hold zero or one pair), then an
// insertion sort over the bucketed pairs up to the k-th only has to fix the few pairs that
// share a bucket. When the spread is lopsided (a bucket of more than 32 pairs), the first
// k are selected and sorted instead, so the cost stays O(n + k log k).
size_t bucket_sort_smallest(const uint32_t* key, const uint32_t* row, size_t n, size_t k, uint64_t* sorted) {
  if (n == 0) return 0;
  uint32_t lo = key[0], hi = key[0];
  for (size_t i = 1; i < n; ++i) {
    lo = std::min(lo, key[i]);
    hi = std::max(hi, key[i]);
  }
  const uint32_t range = hi - lo;
  const int bits = std::clamp(64 - __builtin_clzll(n) + 1, 8, 12);                // log2 of the bucket count
  const int shift = range >> bits == 0 ? 0 : (32 - bits) - __builtin_clz(range);  // (range >> shift) < 2^bits
  const uint32_t used = (range >> shift) + 1;
  uint32_t start[(1 << 12) + 1];
  std::fill_n(start, used + 1, 0u);
  for (size_t i = 0; i < n; ++i) ++start[((key[i] - lo) >> shift) + 1];
  uint32_t largest = 0;
  for (uint32_t b = 1; b <= used; ++b) {
    largest = std::max(largest, start[b]);
    start[b] += start[b - 1];
  }
  // start[b] is bucket b's first slot; it becomes the bucket's end as the pairs go in.
  for (size_t i = 0; i < n; ++i) sorted[start[(key[i] - lo) >> shift]++] = key_of(key[i], row[i]);
  const size_t n_out = std::min(n, k);
  // The pairs that can still move into the first n_out: those of the k-th's bucket.
  uint64_t* const end = sorted + start[(static_cast<uint32_t>(sorted[n_out - 1] >> 32) - lo) >> shift];
  if (largest > 32) {
    if (sorted + n_out < end) std::nth_element(sorted, sorted + n_out, end);
    std::sort(sorted, sorted + n_out);
    return n_out;
  }
  for (uint64_t* i = sorted + 1; i < end; ++i) {
    const uint64_t v = *i;
    uint64_t* j = i;
    for (; j > sorted && *(j - 1) > v; --j) *j = *(j - 1);
    *j = v;
  }
  return n_out;
}

struct ScanBuffers {
  std::vector<float> d2;                  // every row's squared distance (+inf: excluded or padding)
  std::vector<uint32_t> sample, sample2;  // bits of a strided sample of d2, for the thresholds
  std::vector<uint32_t> key, row;         // candidates: distance bits and row, in row order
  std::vector<uint64_t> keys;             // candidates as 64-bit (distance, row) keys, bucketed
};
thread_local ScanBuffers tl_scan;

// The brute-force kNN: all squared distances in one SIMD pass, then a threshold T from a
// strided sample of them such that (almost always) at least k rows lie at or below it; only
// those rows become candidates, and the k smallest (distance, row) pairs among them are the
// answer. Exact whatever the sample says: when fewer than k rows pass, T is raised (to a
// higher rank of the sample, then to the largest finite distance, when every row becomes a
// candidate). NaN distances never qualify. Measured at 9,000 x 15, k = 256
// (docs/retrieval.md, 10.9 us CPU): the distance pass 5.6 us, which is the floor of this
// layout; the thresholds with the collection 3.3 us and the sort of the ~500 candidates
// 2.8 us.
//
// The scan also runs over the kd-tree's blocks (kAuto, when the scan is the faster way for
// this k): then block positions are not rows, row_of maps a position to its row and pos_of a
// row to its position (both null for the scan's own row-order blocks). Candidates are mapped
// to rows before they are ordered, so the answer is the same (distance, row) order.
void brute_select(const float* blocks, int64_t rows, int dim, const float* q, int k,
                  const RowRanges* excluded, std::vector<Neighbour>& out, const uint32_t* row_of = nullptr,
                  const uint32_t* pos_of = nullptr) {
  auto& b = tl_scan;
  const int64_t nb = (rows + kBlock - 1) / kBlock;
  const auto padded = static_cast<size_t>(nb * kBlock);
  b.d2.resize(padded);
  block_distances(blocks, dim, 0, nb, q, b.d2.data());
  constexpr float kInf = std::numeric_limits<float>::infinity();
  std::fill(b.d2.begin() + rows, b.d2.end(), kInf);
  if (excluded)
    for (const auto& [first, last] : excluded->ranges) {
      if (first >= rows) break;
      if (pos_of) {
        for (int64_t r = std::max<int64_t>(first, 0); r < std::min(last, rows); ++r) b.d2[pos_of[r]] = kInf;
      } else {
        std::fill(b.d2.begin() + std::max<int64_t>(first, 0), b.d2.begin() + std::min(last, rows), kInf);
      }
    }
  // Thresholds from every stride-th distance: (an upper bound within 255 ulps of) the j-th
  // smallest of the sample, with j about 1.25x the expected share of the k nearest plus a
  // margin, so that about 1.6 k rows pass. The sample's rows are one in `stride`
  // consecutive frames, so when the k nearest are a few runs of frames it can hold far
  // fewer of them than expected (7% of the benchmark's queries at 9,000 frames): then the
  // (4j + 8)-th is the next threshold, and only then every finite distance.
  constexpr float kMax = std::numeric_limits<float>::max();
  const int64_t stride = rows / std::max<int64_t>(2 * k, 512);
  int64_t m = 0, j = 0;
  if (stride >= 2) {
    b.sample.clear();
    for (int64_t r = 0; r < rows; r += stride) b.sample.push_back(bits_of(b.d2[static_cast<size_t>(r)]));
    m = static_cast<int64_t>(b.sample.size());
    j = std::min<int64_t>(m - 1, (5 * k * m) / (4 * rows) + 6);
    b.sample2 = b.sample;  // select_upper overwrites its input
  }
  auto sample_threshold = [&](std::vector<uint32_t>& sample, int64_t rank) {
    const uint32_t t = select_upper(sample.data(), sample.size(), static_cast<size_t>(rank));
    return t < bits_of(kInf) ? float_of(t) : kMax;
  };
  b.key.resize(padded + kBlock);
  b.row.resize(padded + kBlock);
  size_t n = 0;
  for (int pass = 0; pass < 3; ++pass) {
    const float threshold = m == 0 || pass == 2 ? kMax
                            : pass == 0         ? sample_threshold(b.sample, j)
                                                : sample_threshold(b.sample2, std::min(m - 1, 4 * j + 8));
    n = collect(b.d2.data(), nb * kBlock, threshold, b.key.data(), b.row.data());
    if (n >= static_cast<size_t>(k) || threshold == kMax) break;
  }
  if (row_of)
    for (size_t i = 0; i < n; ++i) b.row[i] = row_of[b.row[i]];
  b.keys.resize(n);
  const size_t n_out =
      bucket_sort_smallest(b.key.data(), b.row.data(), n, static_cast<size_t>(k), b.keys.data());
  out.resize(n_out);
  for (size_t i = 0; i < n_out; ++i)
    out[i] = {static_cast<int64_t>(b.keys[i] & 0xffffffffu),
              std::sqrt(float_of(static_cast<uint32_t>(b.keys[i] >> 32)))};
}

thread_local std::vector<Candidate> tl_heap;

}  // namespace

namespace detail {
int set_simd_cap_for_testing(int level) { return g_simd_cap.exchange(std::clamp(level, 0, 2)); }
int simd_level_in_use() { return simd_level(); }
}  // namespace detail

// ---- quadmotion's kd-tree ----------------------------------------------------------------
//
// Built by exact-rank median splits on the widest dimension, moving the rows themselves (a
// split is a selection on (value, position) keys, then an in-place partition of the rows),
// so every level is a few sequential passes over the data and the finished tree's leaves are
// contiguous. Split ranks are multiples of kBlock rows, so every leaf but the very last one
// holds whole 16-row blocks that start on a block boundary; at the end each block is
// transposed in place into the brute-force scan's dimension-major layout, and a leaf is
// answered by the same SIMD kernel (bit-identical distances). The search is the classic
// one (nanoflann's): closer child first, the farther one only when the incremental lower
// bound of its cell can still beat the current k-th distance.
namespace detail {

struct KdNode {
  uint32_t begin = 0, end = 0;    // rows [begin, end) in leaf order; begin % kBlock == 0
  int32_t left = -1, right = -1;  // children; -1 for a leaf
  int32_t dim = 0;
  float low = 0, high = 0;  // max of the left child's coordinate, min of the right child's
};

inline uint32_t orderable(float v) {
  const uint32_t u = bits_of(v);
  return (u & 0x80000000u) ? ~u : (u | 0x80000000u);
}
inline float from_orderable(uint32_t u) { return float_of((u & 0x80000000u) ? (u & 0x7fffffffu) : ~u); }

struct KdTree {
  int dim = 0;
  int64_t rows = 0;
  int leaf_rows = kBlock;
  std::vector<float> blocks;     // leaf order, kBlock-row dimension-major blocks
  std::vector<uint32_t> row_of;  // position -> row
  std::vector<uint32_t> pos_of;  // row -> position
  std::vector<KdNode> nodes;     // nodes[0] is the root
  std::vector<float> lo, hi;     // bounding box of all rows

  // `rows_major`: the n x d rows, which become the tree's own storage (row-major while
  // building, then blocked in place); a caller that has no further use for its rows moves them
  // in, so the build never holds two copies.
  KdTree(std::vector<float> row_major, int64_t n, int d, int leaf) : dim(d), rows(n) {
    leaf_rows = std::max(kBlock, (leaf + kBlock - 1) / kBlock * kBlock);
    const int64_t nb = (n + kBlock - 1) / kBlock;
    blocks = std::move(row_major);
    blocks.resize(static_cast<size_t>(nb * kBlock * d), 0.0f);
    row_of.resize(static_cast<size_t>(n));
    for (int64_t r = 0; r < n; ++r) row_of[static_cast<size_t>(r)] = static_cast<uint32_t>(r);
    lo.assign(static_cast<size_t>(d), 0.0f);
    hi.assign(static_cast<size_t>(d), 0.0f);
    bounds(0, static_cast<uint32_t>(n), lo.data(), hi.data());
    {
      Scratch sc;
      build(0, static_cast<uint32_t>(n), nodes, 0, sc, lo.data(), hi.data());
    }
    // Row-major -> dimension-major, block by block, in place.
    std::vector<float> tmp(static_cast<size_t>(kBlock * d));
    for (int64_t b = 0; b < nb; ++b) {
      float* p = blocks.data() + b * kBlock * d;
      std::copy_n(p, tmp.size(), tmp.data());
      for (int l = 0; l < kBlock; ++l)
        for (int j = 0; j < d; ++j) p[j * kBlock + l] = tmp[static_cast<size_t>(l * d + j)];
    }
    pos_of.resize(static_cast<size_t>(n));
    for (int64_t p = 0; p < n; ++p) pos_of[row_of[static_cast<size_t>(p)]] = static_cast<uint32_t>(p);
  }

  float* row_ptr(uint32_t r) { return blocks.data() + static_cast<size_t>(r) * dim; }

  void bounds(uint32_t begin, uint32_t end, float* mn, float* mx) const {
    for (int j = 0; j < dim; ++j) {
      mn[j] = std::numeric_limits<float>::infinity();
      mx[j] = -std::numeric_limits<float>::infinity();
    }
    for (uint32_t r = begin; r < end; ++r) {
      const float* p = blocks.data() + static_cast<size_t>(r) * dim;
      for (int j = 0; j < dim; ++j) {
        mn[j] = std::min(mn[j], p[j]);
        mx[j] = std::max(mx[j], p[j]);
      }
    }
  }

  // Builds the subtree over rows [begin, end) into `out` (its root at the returned index);
  // mn/mx are the bounds of those rows (the parent computes them while it partitions, so no
  // level needs a pass of its own for them). The two halves of the top levels are built on
  // two threads, each into its own vector.
  // Per building thread, freed when the build is done.
  struct Scratch {
    std::vector<uint32_t> vals, bucket;  // the split dimension's values as orderable bits
    std::vector<uint8_t> left;           // per row: goes to the left child
  };

  int32_t build(uint32_t begin, uint32_t end, std::vector<KdNode>& out, int depth, Scratch& sc,
                const float* mn, const float* mx) {
    const auto id = static_cast<int32_t>(out.size());
    out.push_back({});
    KdNode node;
    node.begin = begin;
    node.end = end;
    const uint32_t n = end - begin;
    if (n > static_cast<uint32_t>(leaf_rows)) {
      int best = 0;
      float spread = -1.0f;
      for (int j = 0; j < dim; ++j)
        if (mx[j] - mn[j] > spread) {
          spread = mx[j] - mn[j];
          best = j;
        }
      // spread == 0: every row is the same point (or NaN); nothing to split.
      if (spread > 0.0f) {
        const uint32_t blocks_in = (n + kBlock - 1) / kBlock;
        const uint32_t mid = begin + (blocks_in / 2) * kBlock;
        std::vector<float> child(static_cast<size_t>(4 * dim));  // left mn, mx, right mn, mx
        float* lmn = child.data();
        float* lmx = lmn + dim;
        float* rmn = lmx + dim;
        float* rmx = rmn + dim;
        split(begin, end, mid, best, node, sc, lmn, lmx, rmn, rmx);
        node.dim = best;
        out[static_cast<size_t>(id)] = node;
        constexpr uint32_t kParallelRows = 1u << 17;
        if (depth < 2 && n >= kParallelRows) {
          std::vector<KdNode> right_nodes;
          std::thread worker([&] {
            Scratch own;
            build(mid, end, right_nodes, depth + 1, own, rmn, rmx);
          });
          std::exception_ptr error;
          int32_t left = -1;
          try {
            left = build(begin, mid, out, depth + 1, sc, lmn, lmx);
          } catch (...) {
            error = std::current_exception();
          }
          worker.join();
          if (error) std::rethrow_exception(error);
          const auto offset = static_cast<int32_t>(out.size());
          for (KdNode& c : right_nodes) {
            if (c.left >= 0) c.left += offset;
            if (c.right >= 0) c.right += offset;
          }
          out.insert(out.end(), right_nodes.begin(), right_nodes.end());
          out[static_cast<size_t>(id)].left = left;
          out[static_cast<size_t>(id)].right = offset;
        } else {
          const int32_t left = build(begin, mid, out, depth + 1, sc, lmn, lmx);
          const int32_t right = build(mid, end, out, depth + 1, sc, rmn, rmx);
          out[static_cast<size_t>(id)].left = left;
          out[static_cast<size_t>(id)].right = right;
        }
        return id;
      }
    }
    out[static_cast<size_t>(id)] = node;
    return id;
  }

  // The rank-th smallest (from 0) of the n values v[] (orderable bits): one counting pass
  // spreads them over at most 4,096 buckets between their minimum and maximum, then only the
  // bucket holding rank is selected exactly (a selection over all n 64-bit keys was most of
  // the build).
  static uint32_t select_value(const uint32_t* v, uint32_t n, uint32_t rank, std::vector<uint32_t>& bucket) {
    if (n <= 1024) {
      bucket.assign(v, v + n);
      std::nth_element(bucket.begin(), bucket.begin() + rank, bucket.end());
      return bucket[rank];
    }
    uint32_t lo = v[0], hi = v[0];
    for (uint32_t i = 1; i < n; ++i) {
      lo = std::min(lo, v[i]);
      hi = std::max(hi, v[i]);
    }
    const uint32_t range = hi - lo;
    const int shift = range >> 12 == 0 ? 0 : 20 - __builtin_clz(range);  // (range >> shift) < 4096
    uint32_t count[4096] = {};
    for (uint32_t i = 0; i < n; ++i) ++count[(v[i] - lo) >> shift];
    uint32_t b = 0, below = 0;
    while (below + count[b] <= rank) below += count[b++];
    bucket.clear();
    for (uint32_t i = 0; i < n; ++i)
      if (((v[i] - lo) >> shift) == b) bucket.push_back(v[i]);
    const uint32_t r = rank - below;
    std::nth_element(bucket.begin(), bucket.begin() + r, bucket.end());
    return bucket[r];
  }

  // Puts (mid - begin) rows smallest in dimension d first (ties: the first ones by position),
  // sets the node's low/high and fills the two children's bounds.
  void split(uint32_t begin, uint32_t end, uint32_t mid, int d, KdNode& node, Scratch& sc, float* lmn,
             float* lmx, float* rmn, float* rmx) {
    const uint32_t n = end - begin, rank = mid - begin;
    sc.vals.resize(n);
    uint32_t* vals = sc.vals.data();
    for (uint32_t i = 0; i < n; ++i) vals[i] = orderable(row_ptr(begin + i)[d]);
    const uint32_t pivot = select_value(vals, n, rank, sc.bucket);  // the smallest value on the right
    uint32_t less = 0;
    for (uint32_t i = 0; i < n; ++i) less += vals[i] < pivot;
    // Rows equal to the pivot: the first (rank - less) by position go left.
    uint32_t equal_left = rank - less;
    sc.left.resize(n);
    uint8_t* left = sc.left.data();
    uint32_t low = 0;
    for (uint32_t i = 0; i < n; ++i) {
      bool l = vals[i] < pivot;
      if (!l && vals[i] == pivot && equal_left > 0) {
        l = true;
        --equal_left;
      }
      left[i] = l;
      if (l) low = std::max(low, vals[i]);
    }
    node.low = from_orderable(low);
    node.high = from_orderable(pivot);
    for (int j = 0; j < dim; ++j) {
      lmn[j] = rmn[j] = std::numeric_limits<float>::infinity();
      lmx[j] = rmx[j] = -std::numeric_limits<float>::infinity();
    }
    auto grow = [&](const float* p, float* bmn, float* bmx) {
      for (int j = 0; j < dim; ++j) {
        bmn[j] = std::min(bmn[j], p[j]);
        bmx[j] = std::max(bmx[j], p[j]);
      }
    };
    // Hoare partition by the flags. Every position is tested once, before anything is
    // swapped into it, so the flags never move; each row's final side is known when it is
    // tested, so the children's bounds come out of the same pass.
    uint32_t i = 0, j = n;
    for (;;) {
      while (i < j && left[i]) grow(row_ptr(begin + i++), lmn, lmx);
      while (i < j && !left[j - 1]) grow(row_ptr(begin + --j), rmn, rmx);
      if (i + 1 >= j) break;
      float* a = row_ptr(begin + i);
      float* b = row_ptr(begin + j - 1);
      std::swap_ranges(a, a + dim, b);
      std::swap(row_of[begin + i], row_of[begin + j - 1]);
      grow(a, lmn, lmx);
      grow(b, rmn, rmx);
      ++i;
      --j;
    }
  }

  size_t memory_bytes() const {
    return blocks.capacity() * sizeof(float) + (row_of.capacity() + pos_of.capacity()) * sizeof(uint32_t) +
           nodes.capacity() * sizeof(KdNode) + (lo.capacity() + hi.capacity()) * sizeof(float);
  }

  void point(int64_t row, float* out) const {
    const uint32_t p = pos_of[static_cast<size_t>(row)];
    const float* b = blocks.data() + static_cast<size_t>(p / kBlock) * kBlock * dim + p % kBlock;
    for (int j = 0; j < dim; ++j) out[j] = b[j * kBlock];
  }
};

}  // namespace detail

namespace {

using detail::KdNode;
using detail::KdTree;

// Widened bound: points tying with the k-th (and cells whose float lower bound rounds a hair
// above it) are still examined; TopK decides exactly.
inline float widened(float w) { return std::isinf(w) ? w : w + w * 1e-5f + FLT_MIN; }

struct KdSearch {
  const KdTree& t;
  const float* q;
  TopK& top;
  const RowRanges* excluded;
  float* d2;     // leaf distances, leaf_rows + kBlock floats
  float* dists;  // per-dimension squared distance of q to the current cell

  void leaf(const KdNode& n) {
    // In chunks of at most leaf_rows rows (a leaf of identical points can be longer).
    const int64_t chunk = t.leaf_rows / kBlock;
    const int64_t last = (static_cast<int64_t>(n.end) + kBlock - 1) / kBlock;
    float w = widened(top.worst());
    for (int64_t b0 = n.begin / kBlock; b0 < last; b0 += chunk) {
      const int64_t b1 = std::min(last, b0 + chunk);
      block_distances(t.blocks.data(), t.dim, b0, b1, q, d2);
      const int64_t first = b0 * kBlock, cnt = std::min<int64_t>(b1 * kBlock, n.end) - first;
      for (int64_t i = 0; i < cnt; ++i) {
        if (!(d2[i] <= w)) continue;
        const int64_t row = t.row_of[static_cast<size_t>(first + i)];
        if (excluded && excluded->contains(row)) continue;
        top.offer(d2[i], row);
        w = widened(top.worst());
      }
    }
  }

  void visit(int32_t id, float mindist) {
    const KdNode& n = t.nodes[static_cast<size_t>(id)];
    if (n.left < 0) {
      leaf(n);
      return;
    }
    const float v = q[n.dim];
    const float diff1 = v - n.low, diff2 = v - n.high;
    int32_t best, other;
    float cut;
    if (diff1 + diff2 < 0) {
      best = n.left;
      other = n.right;
      cut = diff2 * diff2;
    } else {
      best = n.right;
      other = n.left;
      cut = diff1 * diff1;
    }
    visit(best, mindist);
    const float saved = dists[n.dim];
    const float m = mindist + cut - saved;
    if (m <= widened(top.worst())) {
      dists[n.dim] = cut;
      visit(other, m);
      dists[n.dim] = saved;
    }
  }
};

thread_local std::vector<float> tl_kd;

void kd_search(const KdTree& t, const float* q, TopK& top, const RowRanges* excluded) {
  tl_kd.resize(static_cast<size_t>(t.leaf_rows + 2 * kBlock + t.dim));
  float* dists = tl_kd.data() + t.leaf_rows + 2 * kBlock;
  float mindist = 0.0f;
  for (int j = 0; j < t.dim; ++j) {
    const float v = q[j];
    float dd = 0.0f;
    if (v < t.lo[static_cast<size_t>(j)])
      dd = (t.lo[static_cast<size_t>(j)] - v) * (t.lo[static_cast<size_t>(j)] - v);
    if (v > t.hi[static_cast<size_t>(j)])
      dd = (v - t.hi[static_cast<size_t>(j)]) * (v - t.hi[static_cast<size_t>(j)]);
    dists[j] = dd;
    mindist += dd;
  }
  KdSearch s{t, q, top, excluded, tl_kd.data(), dists};
  s.visit(0, mindist);
}

}  // namespace

std::vector<Neighbour> brute_force_knn(const float* data, int64_t rows, int dim, const float* query, int k,
                                       const RowRanges* excluded) {
  if (k < 1) throw InvalidArgument("quadmotion: kNN: k must be >= 1, found " + std::to_string(k));
  std::vector<Candidate> all;
  all.reserve(static_cast<size_t>(rows));
  for (int64_t r = 0; r < rows; ++r) {
    if (excluded && excluded->contains(r)) continue;
    all.push_back({squared_distance(query, data + r * dim, dim), r});
  }
  std::sort(all.begin(), all.end());
  if (all.size() > static_cast<size_t>(k)) all.resize(static_cast<size_t>(k));
  std::vector<Neighbour> out(all.size());
  for (size_t i = 0; i < all.size(); ++i) out[i] = {all[i].row, std::sqrt(all[i].d2)};
  return out;
}

// The kd-tree keeps its own copy of the rows in leaf order (as FLANN does): nanoflann
// builds over the caller's data, then the rows are copied in the order of its index array
// and that array becomes the identity, so a leaf's points are contiguous in memory and a
// search streams through them instead of gathering rows from all over the database.
// row_of maps a copy position back to the caller's row.
struct KnnIndex::Tree {
  DataAdaptor adaptor;
  index::Tree tree;
  std::vector<float> ordered;    // rows * dim, leaf order
  std::vector<uint32_t> row_of;  // position in `ordered` -> row
  Tree(const float* data, int64_t rows, int dim, int leaf)
      : adaptor{data, rows, dim},
        tree(static_cast<size_t>(dim), adaptor,
             nanoflann::KDTreeSingleIndexAdaptorParams(static_cast<size_t>(leaf))) {
    auto& order = tree.vAcc;
    row_of.assign(order.begin(), order.end());
    ordered.resize(static_cast<size_t>(rows) * static_cast<size_t>(dim));
    for (size_t i = 0; i < order.size(); ++i) {
      std::copy_n(data + static_cast<size_t>(order[i]) * dim, dim, ordered.data() + i * dim);
      order[i] = static_cast<uint32_t>(i);
    }
    adaptor.data = ordered.data();
  }
};

// kAuto's choice between the scan and the kd-tree: two cost models in microseconds, fitted
// to bench_index_grid's grid (rows 1,000-131,072 x dim 10, 15, 30 x k 1-256, synthetic
// features; docs/retrieval.md). The scan streams every float once (about 0.073 ns each, with
// a floor of about 4 us for the thresholds and the sort); the tree's cost grows with k (about
// k^0.85) and slowly with the rows (about rows^0.2) and hardly with the dimension in this
// range. Where the two are within 10% of each other either choice is within 10% of the best.
bool scan_is_faster(int64_t rows, int dim, int k) {
  const double scan_us = std::max(4.0, 7.3e-5 * static_cast<double>(rows) * dim);
  const double tree_us = 0.25 * std::pow(static_cast<double>(std::max(k, 1)), 0.85) *
                         std::pow(std::max<double>(static_cast<double>(rows), 1.0) / 1000.0, 0.2);
  return scan_us < tree_us;
}

KnnIndex::KnnIndex() = default;

KnnIndex::KnnIndex(const float* data, int64_t rows, int dim, const IndexOptions& options)
    : data_(data), rows_(rows), dim_(dim), options_(options) {
  init(nullptr);
}

KnnIndex::KnnIndex(std::vector<float>&& data, int dim, const IndexOptions& options)
    : dim_(dim), options_(options) {
  if (dim < 1)
    throw InvalidArgument("quadmotion: index: dimension must be >= 1, found " + std::to_string(dim));
  if (data.size() % static_cast<size_t>(dim) != 0)
    throw InvalidArgument("quadmotion: index: " + std::to_string(data.size()) +
                          " values are not whole rows of dimension " + std::to_string(dim));
  rows_ = static_cast<int64_t>(data.size() / static_cast<size_t>(dim));
  data_ = data.data();
  init(&data);
}

void KnnIndex::init(std::vector<float>* adopt) {
  const float* data = data_;
  const int64_t rows = rows_;
  const int dim = dim_;
  const IndexOptions& options = options_;
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: index: " + error);
  if (dim < 1)
    throw InvalidArgument("quadmotion: index: dimension must be >= 1, found " + std::to_string(dim));
  if (rows < 0)
    throw InvalidArgument("quadmotion: index: row count must be >= 0, found " + std::to_string(rows));
  if (rows > static_cast<int64_t>(std::numeric_limits<uint32_t>::max()))
    throw InvalidArgument("quadmotion: index: at most 4294967295 rows, found " + std::to_string(rows));
  if (rows > 0 && !data)
    throw InvalidArgument("quadmotion: index: no data for " + std::to_string(rows) + " rows");
  method_ = options.method;
  // kAuto builds the kd-tree and decides per query (by k) whether to search it or to scan its
  // blocks, so one copy of the rows serves both.
  auto_ = method_ == IndexMethod::kAuto;
  if (auto_) method_ = IndexMethod::kKdTree;
  if (method_ == IndexMethod::kNanoflann && rows > 0) {
    tree_ = std::make_unique<Tree>(data, rows, dim, options.leaf_size);
    if (adopt) {  // point() reads the caller's rows: keep them
      owned_ = std::move(*adopt);
      data_ = owned_.data();
    }
  }
  if (method_ == IndexMethod::kKdTree && rows > 0)
    kd_ = std::make_unique<KdTree>(adopt ? std::move(*adopt) : std::vector<float>(data, data + rows * dim),
                                   rows, dim, options.leaf_size);
  if (method_ == IndexMethod::kBruteForce) blocks_ = to_blocks(data, rows, dim);
  if (adopt && method_ != IndexMethod::kNanoflann) {
    adopt->clear();
    adopt->shrink_to_fit();
    data_ = nullptr;
  }
}

void KnnIndex::point(int64_t row, float* out) const {
  if (row < 0 || row >= rows_)
    throw InvalidArgument("quadmotion: index: row " + std::to_string(row) + " out of range [0, " +
                          std::to_string(rows_) + ")");
  if (kd_) {
    kd_->point(row, out);
  } else if (tree_) {
    std::copy_n(data_ + row * dim_, dim_, out);
  } else {
    const float* b = blocks_.data() + (row / kBlock) * kBlock * dim_ + row % kBlock;
    for (int j = 0; j < dim_; ++j) out[j] = b[j * kBlock];
  }
}

KnnIndex::KnnIndex(KnnIndex&&) noexcept = default;
KnnIndex& KnnIndex::operator=(KnnIndex&&) noexcept = default;
KnnIndex::~KnnIndex() = default;

size_t KnnIndex::memory_bytes() const {
  size_t bytes = sizeof(KnnIndex);
  if (tree_)
    bytes += sizeof(Tree) + tree_->tree.usedMemory(tree_->tree) + tree_->ordered.size() * sizeof(float) +
             tree_->row_of.size() * sizeof(uint32_t);
  if (kd_) bytes += sizeof(KdTree) + kd_->memory_bytes();
  bytes += (blocks_.size() + owned_.capacity()) * sizeof(float);
  return bytes;
}

IndexMethod KnnIndex::method_for(int k) const {
  if (!auto_) return method_;
  const bool scan = options_.brute_force_max_rows >= 0 ? rows_ <= options_.brute_force_max_rows
                                                       : scan_is_faster(rows_, dim_, k);
  return scan ? IndexMethod::kBruteForce : IndexMethod::kKdTree;
}

void KnnIndex::knn(const float* query, int k, std::vector<Neighbour>& out, const RowRanges* excluded) const {
  if (k < 1) throw InvalidArgument("quadmotion: kNN: k must be >= 1, found " + std::to_string(k));
  TopK top(k, tl_heap);
  if (rows_ > 0) {
    if (kd_ && auto_ && method_for(k) == IndexMethod::kBruteForce) {
      brute_select(kd_->blocks.data(), rows_, dim_, query, k, excluded, out, kd_->row_of.data(),
                   kd_->pos_of.data());
      return;
    }
    if (kd_) {
      kd_search(*kd_, query, top, excluded);
    } else if (tree_) {
      TreeResultSet result(top, excluded, tree_->row_of.data());
      tree_->tree.findNeighbors(result, query, nanoflann::SearchParams());
    } else {
      brute_select(blocks_.data(), rows_, dim_, query, k, excluded, out);
      return;
    }
  }
  top.finish(out);
}

std::vector<Neighbour> KnnIndex::knn(const float* query, int k, const RowRanges* excluded) const {
  std::vector<Neighbour> out;
  knn(query, k, out, excluded);
  return out;
}

// Queries go out in chunks of kBatchChunk to the threads of parallel_for (an atomic cursor,
// so a chunk of slow queries does not hold the others back); each result has its own slot
// and each thread its own scratch (the thread_local buffers), so the answers are those of the
// single-query loop whatever the thread count. Small batches stay on the calling thread:
// starting a thread costs about as much as a few 256-NN searches.
std::vector<std::vector<Neighbour>> KnnIndex::knn_batch(const float* queries, int64_t n, int k,
                                                        const RowRanges* excluded, int threads) const {
  if (k < 1) throw InvalidArgument("quadmotion: kNN: k must be >= 1, found " + std::to_string(k));
  std::vector<std::vector<Neighbour>> out(static_cast<size_t>(std::max<int64_t>(n, 0)));
  if (n <= 0) return out;
  constexpr int64_t kBatchChunk = 8;
  const auto chunks = static_cast<size_t>((n + kBatchChunk - 1) / kBatchChunk);
  const int workers = n < 2 * kBatchChunk ? 1 : worker_count(threads, chunks);
  parallel_for(chunks, workers, [&] {
    return [&](size_t c) {
      const int64_t first = static_cast<int64_t>(c) * kBatchChunk, last = std::min(n, first + kBatchChunk);
      for (int64_t i = first; i < last; ++i)
        knn(queries + i * dim_, k, out[static_cast<size_t>(i)], excluded);
    };
  });
  return out;
}

}  // namespace quadmotion::index
