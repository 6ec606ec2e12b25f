// The blocked SIMD brute-force scan of the exact kNN: rows in 16-row dimension-major blocks,
// squared distances by scalar, AVX2 or AVX-512 kernels that round exactly like
// squared_distance() (this file is compiled with -ffp-contract=off, src/index/sources.cmake),
// then a sampled threshold and a radix selection of the k smallest (distance, row) pairs.
#include "scan.hpp"

#include <immintrin.h>
#include <sys/mman.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace quadmotion::index::detail {

// Copies rows into blocks of kBlock rows stored dimension-major (block b, dimension d,
// lane l at ((b * dim) + d) * kBlock + l), so that one vector holds one dimension of 16 (8)
// rows; the last block is padded with zeros (its extra lanes are never offered).
void advise_huge_pages(const void* p, size_t bytes) {
  constexpr uintptr_t kHuge = uintptr_t{2} << 20;
  const uintptr_t first = (reinterpret_cast<uintptr_t>(p) + kHuge - 1) & ~(kHuge - 1);
  const uintptr_t last = (reinterpret_cast<uintptr_t>(p) + bytes) & ~(kHuge - 1);
  if (last <= first) return;
#ifndef MADV_COLLAPSE
#define MADV_COLLAPSE 25
#endif
  void* start = reinterpret_cast<void*>(first);
  if (madvise(start, last - first, MADV_HUGEPAGE) == 0) (void)madvise(start, last - first, MADV_COLLAPSE);
}

std::vector<float> to_blocks(const float* data, int64_t rows, int dim) {
  const int64_t nb = (rows + kBlock - 1) / kBlock;
  std::vector<float> blocks(static_cast<size_t>(nb * dim * kBlock) + kAlignPad / sizeof(float), 0.0f);
  float* out = aligned_start(blocks.data());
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

const int kCpuSimd = [] {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") ? 2 : __builtin_cpu_supports("avx2") ? 1 : 0;
}();
std::atomic<int> g_simd_cap{2};

int set_simd_cap_for_testing(int level) { return g_simd_cap.exchange(std::clamp(level, 0, 2)); }
int simd_level_in_use() { return simd_level(); }

namespace {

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

}  // namespace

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
                  const RowRanges* excluded, std::vector<Neighbour>& out, const uint32_t* row_of,
                  const uint32_t* pos_of) {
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
}  // namespace quadmotion::index::detail
