// Exact kNN: a nanoflann kd-tree for large databases, a blocked brute-force scan for small
// ones. Both rank candidates with the same squared_distance() and the same (distance, row)
// order, so they return identical answers (tests/index/knn_index_test.cpp checks this).
#include <immintrin.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>
#include <nanoflann.hpp>

#include "quadmotion/error.hpp"
#include "quadmotion/index.hpp"

namespace quadmotion::index {

bool IndexOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (leaf_size < 1) return fail("leaf size must be >= 1, found " + std::to_string(leaf_size));
  if (brute_force_max_rows < 0)
    return fail("brute_force_max_rows must be >= 0, found " + std::to_string(brute_force_max_rows));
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

// Appends key_of(d2[r], r) for every r in [0, rows) with d2[r] <= threshold (d2 holds a
// multiple of kBlock values; NaN never passes).
template <class Push>
void collect_scalar(const float* d2, int64_t rows, float threshold, Push push) {
  for (int64_t r = 0; r < rows; ++r)
    if (d2[r] <= threshold) push(d2[r], r);
}

__attribute__((target("avx2"))) void collect_avx2(const float* d2, int64_t rows, float threshold,
                                                  std::vector<uint64_t>& keys);

const bool kHaveAvx2 = __builtin_cpu_supports("avx2");
const bool kHaveAvx512 = __builtin_cpu_supports("avx512f");

void block_distances(const float* blocks, int dim, int64_t b0, int64_t b1, const float* q, float* d2) {
  if (kHaveAvx512)
    block_distances_avx512(blocks, dim, b0, b1, q, d2);
  else if (kHaveAvx2)
    block_distances_avx2(blocks, dim, b0, b1, q, d2);
  else
    block_distances_scalar(blocks, dim, b0, b1, q, d2);
}

// A (squared distance, row) pair as one 64-bit key: non-negative floats order like their
// bit patterns, so comparing keys is comparing (distance, row) lexicographically.
inline uint64_t key_of(float d2, int64_t row) {
  uint32_t bits;
  std::memcpy(&bits, &d2, sizeof bits);
  return (static_cast<uint64_t>(bits) << 32) | static_cast<uint64_t>(row);
}
inline Neighbour neighbour_of(uint64_t key) {
  const auto bits = static_cast<uint32_t>(key >> 32);
  float d2;
  std::memcpy(&d2, &bits, sizeof d2);
  return {static_cast<int64_t>(key & 0xffffffffu), std::sqrt(d2)};
}

__attribute__((target("avx2"))) void collect_avx2(const float* d2, int64_t rows, float threshold,
                                                  std::vector<uint64_t>& keys) {
  const __m256 t = _mm256_set1_ps(threshold);
  int64_t r = 0;
  for (; r + 8 <= rows; r += 8) {
    auto mask =
        static_cast<unsigned>(_mm256_movemask_ps(_mm256_cmp_ps(_mm256_loadu_ps(d2 + r), t, _CMP_LE_OQ)));
    while (mask) {
      const int l = __builtin_ctz(mask);
      keys.push_back(key_of(d2[r + l], r + l));
      mask &= mask - 1;
    }
  }
  for (; r < rows; ++r)
    if (d2[r] <= threshold) keys.push_back(key_of(d2[r], r));
}

struct ScanBuffers {
  std::vector<float> d2;       // every row's squared distance (+inf: excluded or padding)
  std::vector<float> sample;   // a strided sample of d2, for the threshold
  std::vector<uint64_t> keys;  // candidates
};
thread_local ScanBuffers tl_scan;

// The brute-force kNN: all squared distances in one SIMD pass, then a threshold T from a
// strided sample of them such that (almost always) at least k rows lie at or below it; only
// those rows become candidates, and the k smallest (distance, row) keys among them are the
// answer. Exact whatever the sample says: when fewer than k rows pass, T is raised to the
// largest finite distance (every row becomes a candidate). NaN distances never qualify.
void brute_select(const float* blocks, int64_t rows, int dim, const float* q, int k,
                  const RowRanges* excluded, std::vector<Neighbour>& out) {
  auto& b = tl_scan;
  const int64_t nb = (rows + kBlock - 1) / kBlock;
  b.d2.resize(static_cast<size_t>(nb * kBlock));
  block_distances(blocks, dim, 0, nb, q, b.d2.data());
  constexpr float kInf = std::numeric_limits<float>::infinity();
  std::fill(b.d2.begin() + rows, b.d2.end(), kInf);
  if (excluded)
    for (const auto& [first, last] : excluded->ranges) {
      if (first >= rows) break;
      std::fill(b.d2.begin() + std::max<int64_t>(first, 0), b.d2.begin() + std::min(last, rows), kInf);
    }
  // Threshold from every stride-th distance: the j-th smallest of the sample, with j about
  // 1.25x the expected share of the k nearest plus a margin, so about 1.6 k rows pass and
  // the fallback (every row a candidate) is rare.
  float threshold = std::numeric_limits<float>::max();
  const int64_t stride = rows / std::max<int64_t>(2 * k, 512);
  if (stride >= 2) {
    b.sample.clear();
    for (int64_t r = 0; r < rows; r += stride) b.sample.push_back(b.d2[static_cast<size_t>(r)]);
    const auto m = static_cast<int64_t>(b.sample.size());
    const int64_t j = std::min<int64_t>(m - 1, (5 * k * m) / (4 * rows) + 6);
    std::nth_element(b.sample.begin(), b.sample.begin() + j, b.sample.end());
    if (std::isfinite(b.sample[static_cast<size_t>(j)])) threshold = b.sample[static_cast<size_t>(j)];
  }
  for (int pass = 0; pass < 2; ++pass) {
    b.keys.clear();
    if (kHaveAvx2)
      collect_avx2(b.d2.data(), rows, threshold, b.keys);
    else
      collect_scalar(b.d2.data(), rows, threshold,
                     [&](float v, int64_t r) { b.keys.push_back(key_of(v, r)); });
    if (b.keys.size() >= static_cast<size_t>(k) || threshold == std::numeric_limits<float>::max()) break;
    threshold = std::numeric_limits<float>::max();  // the sample was unlucky: take every row
  }
  const size_t n = std::min(b.keys.size(), static_cast<size_t>(k));
  if (b.keys.size() > n)
    std::nth_element(b.keys.begin(), b.keys.begin() + static_cast<long>(n), b.keys.end());
  std::sort(b.keys.begin(), b.keys.begin() + static_cast<long>(n));
  out.resize(n);
  for (size_t i = 0; i < n; ++i) out[i] = neighbour_of(b.keys[i]);
}

thread_local std::vector<Candidate> tl_heap;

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

KnnIndex::KnnIndex() = default;

KnnIndex::KnnIndex(const float* data, int64_t rows, int dim, const IndexOptions& options)
    : data_(data), rows_(rows), dim_(dim), options_(options) {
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
  if (method_ == IndexMethod::kAuto)
    method_ = rows <= options.brute_force_max_rows ? IndexMethod::kBruteForce : IndexMethod::kKdTree;
  if (method_ == IndexMethod::kKdTree && rows > 0)
    tree_ = std::make_unique<Tree>(data, rows, dim, options.leaf_size);
  if (method_ == IndexMethod::kBruteForce) blocks_ = to_blocks(data, rows, dim);
}

KnnIndex::KnnIndex(KnnIndex&&) noexcept = default;
KnnIndex& KnnIndex::operator=(KnnIndex&&) noexcept = default;
KnnIndex::~KnnIndex() = default;

size_t KnnIndex::memory_bytes() const {
  size_t bytes = sizeof(KnnIndex);
  if (tree_)
    bytes += sizeof(Tree) + tree_->tree.usedMemory(tree_->tree) + tree_->ordered.size() * sizeof(float) +
             tree_->row_of.size() * sizeof(uint32_t);
  bytes += blocks_.size() * sizeof(float);
  return bytes;
}

void KnnIndex::knn(const float* query, int k, std::vector<Neighbour>& out, const RowRanges* excluded) const {
  if (k < 1) throw InvalidArgument("quadmotion: kNN: k must be >= 1, found " + std::to_string(k));
  TopK top(k, tl_heap);
  if (rows_ > 0) {
    if (tree_) {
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

std::vector<std::vector<Neighbour>> KnnIndex::knn_batch(const float* queries, int64_t n, int k,
                                                        const RowRanges* excluded) const {
  if (k < 1) throw InvalidArgument("quadmotion: kNN: k must be >= 1, found " + std::to_string(k));
  std::vector<std::vector<Neighbour>> out(static_cast<size_t>(std::max<int64_t>(n, 0)));
  for (int64_t i = 0; i < n; ++i) knn(queries + i * dim_, k, out[static_cast<size_t>(i)], excluded);
  return out;
}

}  // namespace quadmotion::index
