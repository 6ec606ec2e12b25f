// QuantisedKnnIndex: a kd-tree over 16-bit codes of the rows with an exact re-rank from the
// rows' source (index.hpp). Why: the multi-view 2D index of a 1M-frame database holds 360 M
// entries, 14.4 GB as float32 coordinates alone; as codes they are 7.2 GB, and the floats
// are recomputed (projected from the 3D poses) only for the few hundred candidates per query
// whose approximate distance can still beat the k-th exact one (docs/multiview.md).
//
// The bound that keeps the answers exact: a row x is stored as codes c = round(x / step), so
// |x - step c| <= 0.5 step per value and, by the triangle inequality, the distance of a query
// q to x differs from step x the distance of q / step to c by at most 0.5 sqrt(dim) step.
// The search works in code units; a cell or a row is passed over only when its lower bound
// minus that margin (plus the float rounding of q / step and of the sums, a relative 1e-4)
// is beyond the current k-th exact distance. Compiled with -ffp-contract=off like the other
// index files (the exact distances are squared_distance()'s).
#include <algorithm>
#include <atomic>
#include <cfloat>
#include <cmath>
#include <exception>
#include <limits>
#include <thread>

#include "kdtree.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/parallel.hpp"

namespace quadmotion::index {

namespace {

using detail::Candidate;
using detail::kBlock;
using detail::TopK;

constexpr int kMaxCode = 32767;

struct QNode {
  uint32_t begin = 0, end = 0;    // rows [begin, end) in leaf order; begin % kBlock == 0
  int32_t left = -1, right = -1;  // children; -1 for a leaf
  int32_t dim = 0;
  float low = 0, high = 0;  // max code of the left child in `dim`, min code of the right child
};

// Approximate squared distances, in code units, of the 16 rows of each block [b0, b1) to qf.
// Not bit-identical to anything and need not be: the margin covers its rounding.
__attribute__((always_inline)) inline void code_distances_body(const int16_t* blocks, int dim, int64_t b0,
                                                               int64_t b1, const float* qf, float* d2) {
  for (int64_t b = b0; b < b1; ++b) {
    const int16_t* p = blocks + b * dim * kBlock;
    float acc[kBlock] = {};
    for (int j = 0; j < dim; ++j) {
      const float v = qf[j];
      const int16_t* c = p + j * kBlock;
      for (int l = 0; l < kBlock; ++l) {
        const float diff = v - static_cast<float>(c[l]);
        acc[l] += diff * diff;
      }
    }
    std::copy_n(acc, kBlock, d2 + (b - b0) * kBlock);
  }
}
void code_distances_scalar(const int16_t* blocks, int dim, int64_t b0, int64_t b1, const float* qf,
                           float* d2) {
  code_distances_body(blocks, dim, b0, b1, qf, d2);
}
__attribute__((target("avx2"))) void code_distances_avx2(const int16_t* blocks, int dim, int64_t b0,
                                                         int64_t b1, const float* qf, float* d2) {
  code_distances_body(blocks, dim, b0, b1, qf, d2);
}
__attribute__((target("avx512f"))) void code_distances_avx512(const int16_t* blocks, int dim, int64_t b0,
                                                              int64_t b1, const float* qf, float* d2) {
  code_distances_body(blocks, dim, b0, b1, qf, d2);
}
void code_distances(const int16_t* blocks, int dim, int64_t b0, int64_t b1, const float* qf, float* d2) {
  const int level = detail::simd_level();
  if (level == 2)
    code_distances_avx512(blocks, dim, b0, b1, qf, d2);
  else if (level == 1)
    code_distances_avx2(blocks, dim, b0, b1, qf, d2);
  else
    code_distances_scalar(blocks, dim, b0, b1, qf, d2);
}

int16_t to_code(float x, double step) {
  if (std::isnan(x)) return 0;  // never returned: its exact distance is NaN
  const double c = std::nearbyint(static_cast<double>(x) / step);
  return static_cast<int16_t>(std::clamp(c, static_cast<double>(-kMaxCode), static_cast<double>(kMaxCode)));
}

}  // namespace

struct QuantisedKnnIndex::Impl {
  const RowSource* source = nullptr;
  int dim = 0;
  int64_t rows = 0;
  int leaf_rows = kBlock;
  float step = 1.0f;
  std::vector<int16_t> codes;    // row-major while building, then kBlock-row dimension-major blocks
  std::vector<uint32_t> row_of;  // position -> row
  std::vector<QNode> nodes;      // nodes[0] is the root
  std::vector<float> lo, hi;     // bounding box of all codes
  mutable std::atomic<int64_t> exact_reads{0};

  // The codes begin on the buffer's first 64-byte boundary (scan.hpp, aligned_start).
  const int16_t* base() const { return detail::aligned_start(codes.data()); }
  int16_t* base() { return detail::aligned_start(codes.data()); }
  int16_t* row_ptr(uint32_t p) { return base() + static_cast<size_t>(p) * dim; }
  void quantise(int threads);
  void bounds(uint32_t begin, uint32_t end, int* mn, int* mx) const;
  int32_t build(uint32_t begin, uint32_t end, std::vector<QNode>& out, int depth);
  void swap_rows(uint32_t a, uint32_t b);
  void to_blocks();
  void search(const float* q, TopK& top, const RowRanges* excluded) const;
  struct Search;
};

// Two passes over the source in chunks on the cores: the largest |value| (which fixes the
// step), then the codes.
void QuantisedKnnIndex::Impl::quantise(int threads) {
  constexpr int64_t kChunk = 1 << 14;
  const auto chunks = static_cast<size_t>((rows + kChunk - 1) / kChunk);
  std::vector<float> chunk_max(chunks, 0.0f);
  auto for_chunks = [&](auto&& body) {
    parallel_for(chunks, threads, [&] {
      return [&, buf = std::vector<float>(static_cast<size_t>(kChunk * dim))](size_t c) mutable {
        const int64_t first = static_cast<int64_t>(c) * kChunk, n = std::min(kChunk, rows - first);
        source->read(first, n, buf.data());
        body(c, first, n, buf.data());
      };
    });
  };
  for_chunks([&](size_t c, int64_t, int64_t n, const float* v) {
    float m = 0.0f;
    for (int64_t i = 0; i < n * dim; ++i)
      if (std::isfinite(v[i])) m = std::max(m, std::abs(v[i]));
    chunk_max[c] = m;
  });
  const double max_abs = chunks ? *std::max_element(chunk_max.begin(), chunk_max.end()) : 0.0;
  // The smallest float step with max_abs / step <= kMaxCode, so no finite value is clamped.
  float s = max_abs > 0.0 ? static_cast<float>(max_abs / kMaxCode) : 1.0f;
  if (!(s > 0.0f)) s = FLT_MIN;
  while (max_abs / static_cast<double>(s) > kMaxCode)
    s = std::nextafter(s, std::numeric_limits<float>::max());
  step = s;
  const int64_t nb = (rows + kBlock - 1) / kBlock;
  codes.assign(static_cast<size_t>(nb * kBlock * dim) + detail::kAlignPad / sizeof(int16_t), 0);
  for_chunks([&](size_t, int64_t first, int64_t n, const float* v) {
    int16_t* out = base() + first * dim;
    for (int64_t i = 0; i < n * dim; ++i) out[i] = to_code(v[i], static_cast<double>(step));
  });
}

void QuantisedKnnIndex::Impl::bounds(uint32_t begin, uint32_t end, int* mn, int* mx) const {
  std::fill_n(mn, dim, kMaxCode + 1);
  std::fill_n(mx, dim, -kMaxCode - 1);
  for (uint32_t r = begin; r < end; ++r) {
    const int16_t* p = base() + static_cast<size_t>(r) * dim;
    for (int j = 0; j < dim; ++j) {
      mn[j] = std::min<int>(mn[j], p[j]);
      mx[j] = std::max<int>(mx[j], p[j]);
    }
  }
}

void QuantisedKnnIndex::Impl::swap_rows(uint32_t a, uint32_t b) {
  if (a == b) return;
  std::swap_ranges(row_ptr(a), row_ptr(a) + dim, row_ptr(b));
  std::swap(row_of[a], row_of[b]);
}

// Median split on the widest dimension, at a multiple of kBlock rows: a histogram of that
// dimension's codes gives the median code exactly (codes are small integers), then one
// three-way partition (< median, == median, > median) puts the split inside the run of
// medians. The two halves of the top two levels are built on their own threads.
int32_t QuantisedKnnIndex::Impl::build(uint32_t begin, uint32_t end, std::vector<QNode>& out, int depth) {
  const auto id = static_cast<int32_t>(out.size());
  out.push_back({});
  QNode node;
  node.begin = begin;
  node.end = end;
  const uint32_t n = end - begin;
  std::vector<int> mn(static_cast<size_t>(dim)), mx(static_cast<size_t>(dim));
  if (n > static_cast<uint32_t>(leaf_rows)) bounds(begin, end, mn.data(), mx.data());
  int best = 0;
  for (int j = 1; j < dim && n > static_cast<uint32_t>(leaf_rows); ++j)
    if (mx[j] - mn[j] > mx[best] - mn[best]) best = j;
  // A leaf: few rows, or all rows share one code (nothing to split).
  if (n <= static_cast<uint32_t>(leaf_rows) || mx[best] == mn[best]) {
    out[static_cast<size_t>(id)] = node;
    return id;
  }
  const uint32_t mid = begin + ((n + kBlock - 1) / kBlock / 2) * kBlock, rank = mid - begin;
  const int base = mn[best];
  std::vector<uint32_t> count(static_cast<size_t>(mx[best] - base + 1), 0);
  for (uint32_t r = begin; r < end; ++r) ++count[static_cast<size_t>(row_ptr(r)[best] - base)];
  uint32_t below = 0;
  int pivot = 0;
  while (below + count[static_cast<size_t>(pivot)] <= rank) below += count[static_cast<size_t>(pivot++)];
  int left_max = pivot;  // the largest code on the left: the pivot, unless no pivot row goes left
  if (below == rank) {
    left_max = pivot - 1;
    while (count[static_cast<size_t>(left_max)] == 0) --left_max;
  }
  const int pivot_code = pivot + base;
  uint32_t lt = begin, i = begin, gt = end;
  while (i < gt) {
    const int c = row_ptr(i)[best];
    if (c < pivot_code)
      swap_rows(lt++, i++);
    else if (c > pivot_code)
      swap_rows(i, --gt);
    else
      ++i;
  }
  node.dim = best;
  node.low = static_cast<float>(left_max + base);
  node.high = static_cast<float>(pivot_code);
  out[static_cast<size_t>(id)] = node;
  constexpr uint32_t kParallelRows = 1u << 17;
  int32_t left = -1, right = -1;
  if (depth < 2 && n >= kParallelRows) {
    std::vector<QNode> right_nodes;
    std::exception_ptr right_error;
    std::thread worker([&] {
      try {
        build(mid, end, right_nodes, depth + 1);
      } catch (...) {
        right_error = std::current_exception();
      }
    });
    std::exception_ptr error;
    try {
      left = build(begin, mid, out, depth + 1);
    } catch (...) {
      error = std::current_exception();
    }
    worker.join();
    if (error) std::rethrow_exception(error);
    if (right_error) std::rethrow_exception(right_error);
    right = static_cast<int32_t>(out.size());
    for (QNode& c : right_nodes) {
      if (c.left >= 0) c.left += right;
      if (c.right >= 0) c.right += right;
    }
    out.insert(out.end(), right_nodes.begin(), right_nodes.end());
  } else {
    left = build(begin, mid, out, depth + 1);
    right = build(mid, end, out, depth + 1);
  }
  out[static_cast<size_t>(id)].left = left;
  out[static_cast<size_t>(id)].right = right;
  return id;
}

// Row-major -> dimension-major, block by block, in place.
void QuantisedKnnIndex::Impl::to_blocks() {
  const int64_t nb = (rows + kBlock - 1) / kBlock;
  std::vector<int16_t> tmp(static_cast<size_t>(kBlock * dim));
  for (int64_t b = 0; b < nb; ++b) {
    int16_t* p = base() + b * kBlock * dim;
    std::copy_n(p, tmp.size(), tmp.data());
    for (int l = 0; l < kBlock; ++l)
      for (int j = 0; j < dim; ++j) p[j * kBlock + l] = tmp[static_cast<size_t>(l * dim + j)];
  }
}

namespace {

thread_local std::vector<Candidate> tl_qheap;
thread_local std::vector<float> tl_qscratch;

}  // namespace

struct QuantisedKnnIndex::Impl::Search {
  const Impl& t;
  const float* q;   // the query, in the rows' units
  const float* qf;  // q / step
  float margin;     // code units: the quantisation bound plus the rounding of qf
  TopK& top;
  const RowRanges* excluded;
  float* d2;     // leaf distances, leaf_rows + kBlock floats
  float* dists;  // per-dimension squared distance of qf to the current cell
  float* row;    // one row read back from the source
  float limit_ = std::numeric_limits<float>::infinity();  // code units squared
  int64_t reads = 0;

  // The code-space squared distance beyond which nothing can beat the current k-th.
  void update_limit() {
    const float w = top.worst();
    if (std::isinf(w)) {
      limit_ = w;
      return;
    }
    const float r = std::sqrt(w) / t.step + margin;
    limit_ = r * r * (1.0f + 1e-4f) + FLT_MIN;
  }

  float limit() const { return limit_; }

  void leaf(const QNode& n) {
    detail::for_leaf_rows(
        n, t.leaf_rows, d2,
        [&](int64_t b0, int64_t b1, float* out) { code_distances(t.base(), t.dim, b0, b1, qf, out); },
        [&](int64_t position, float d) {
          if (!(d <= limit_)) return;
          const int64_t r = t.row_of[static_cast<size_t>(position)];
          if (excluded && excluded->contains(r)) return;
          t.source->read(r, 1, row);
          ++reads;
          const float e = squared_distance(q, row, t.dim);
          if (std::isnan(e)) return;
          top.offer(e, r);
          update_limit();
        });
  }
};

void QuantisedKnnIndex::Impl::search(const float* q, TopK& top, const RowRanges* excluded) const {
  tl_qscratch.resize(static_cast<size_t>(leaf_rows + 2 * kBlock + 3 * dim));
  float* d2 = tl_qscratch.data();
  float* qf = d2 + leaf_rows + 2 * kBlock;
  float* dists = qf + dim;
  float* row = dists + dim;
  float q_l1 = 0.0f, mindist = 0.0f;
  for (int j = 0; j < dim; ++j) {
    qf[j] = q[j] / step;
    q_l1 += std::abs(qf[j]);
    const float v = qf[j], l = lo[static_cast<size_t>(j)], h = hi[static_cast<size_t>(j)];
    const float dd = v < l ? (l - v) * (l - v) : v > h ? (v - h) * (v - h) : 0.0f;
    dists[j] = dd;
    mindist += dd;
  }
  // 0.5 code per value; q / step is off by at most 2^-24 of itself per value (their L2 norm is
  // below their L1 norm, doubled for the sum's rounding).
  const float margin = 0.5f * std::sqrt(static_cast<float>(dim)) * (1.0f + 1e-6f) + q_l1 * 0x1p-22f;
  Search s{*this, q, qf, margin, top, excluded, d2, dists, row};
  if (std::isnan(q_l1)) return;  // no distance to a NaN query is <= anything
  detail::kd_descend(s, nodes, qf, dists, 0, mindist);
  exact_reads.fetch_add(s.reads, std::memory_order_relaxed);
}

bool QuantisedIndexOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (leaf_size < 1) return fail("leaf size must be >= 1, found " + std::to_string(leaf_size));
  if (threads < 0) return fail("threads must be >= 0 (0: one per core), found " + std::to_string(threads));
  return true;
}

QuantisedKnnIndex::QuantisedKnnIndex() = default;
QuantisedKnnIndex::QuantisedKnnIndex(QuantisedKnnIndex&&) noexcept = default;
QuantisedKnnIndex& QuantisedKnnIndex::operator=(QuantisedKnnIndex&&) noexcept = default;
QuantisedKnnIndex::~QuantisedKnnIndex() = default;

QuantisedKnnIndex::QuantisedKnnIndex(const RowSource& source, const QuantisedIndexOptions& options)
    : impl_(std::make_unique<Impl>()) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: quantised index: " + error);
  Impl& t = *impl_;
  t.source = &source;
  t.dim = source.dim();
  t.rows = source.rows();
  if (t.dim < 1)
    throw InvalidArgument("quadmotion: quantised index: dimension must be >= 1, found " +
                          std::to_string(t.dim));
  if (t.rows < 0 || t.rows > static_cast<int64_t>(std::numeric_limits<uint32_t>::max()))
    throw InvalidArgument("quadmotion: quantised index: 0 to 4294967295 rows, found " +
                          std::to_string(t.rows));
  t.leaf_rows = std::max(kBlock, (options.leaf_size + kBlock - 1) / kBlock * kBlock);
  if (t.rows == 0) return;
  t.quantise(options.threads);
  t.row_of.resize(static_cast<size_t>(t.rows));
  for (int64_t r = 0; r < t.rows; ++r) t.row_of[static_cast<size_t>(r)] = static_cast<uint32_t>(r);
  std::vector<int> mn(static_cast<size_t>(t.dim)), mx(static_cast<size_t>(t.dim));
  t.bounds(0, static_cast<uint32_t>(t.rows), mn.data(), mx.data());
  t.lo.assign(mn.begin(), mn.end());
  t.hi.assign(mx.begin(), mx.end());
  t.build(0, static_cast<uint32_t>(t.rows), t.nodes, 0);
  t.nodes.shrink_to_fit();
  t.to_blocks();
  detail::advise_huge_pages(t.codes.data(), t.codes.size() * sizeof(int16_t));
  detail::advise_huge_pages(t.row_of.data(), t.row_of.size() * sizeof(uint32_t));
  detail::advise_huge_pages(t.nodes.data(), t.nodes.size() * sizeof(QNode));
}

int64_t QuantisedKnnIndex::rows() const { return impl_ ? impl_->rows : 0; }
int QuantisedKnnIndex::dim() const { return impl_ ? impl_->dim : 0; }
float QuantisedKnnIndex::step() const { return impl_ ? impl_->step : 1.0f; }
int64_t QuantisedKnnIndex::exact_reads() const {
  return impl_ ? impl_->exact_reads.load(std::memory_order_relaxed) : 0;
}

size_t QuantisedKnnIndex::memory_bytes() const {
  if (!impl_) return sizeof(*this);
  const Impl& t = *impl_;
  return sizeof(*this) + sizeof(Impl) + t.codes.capacity() * sizeof(int16_t) +
         t.row_of.capacity() * sizeof(uint32_t) + t.nodes.capacity() * sizeof(QNode) +
         (t.lo.capacity() + t.hi.capacity()) * sizeof(float);
}

void QuantisedKnnIndex::knn(const float* query, int k, std::vector<Neighbour>& out,
                            const RowRanges* excluded) const {
  if (k < 1) throw InvalidArgument("quadmotion: kNN: k must be >= 1, found " + std::to_string(k));
  TopK top(k, tl_qheap);
  if (impl_ && impl_->rows > 0) impl_->search(query, top, excluded);
  top.finish(out);
}

std::vector<Neighbour> QuantisedKnnIndex::knn(const float* query, int k, const RowRanges* excluded) const {
  std::vector<Neighbour> out;
  knn(query, k, out, excluded);
  return out;
}

// As KnnIndex::knn_batch (detail::batch_in_chunks).
void QuantisedKnnIndex::knn_batch(const float* queries, int64_t n, int k,
                                  std::vector<std::vector<Neighbour>>& out, const RowRanges* excluded,
                                  int threads) const {
  if (k < 1) throw InvalidArgument("quadmotion: kNN: k must be >= 1, found " + std::to_string(k));
  const int d = dim();
  detail::batch_in_chunks(n, threads, out, [&](int64_t i, std::vector<Neighbour>& result) {
    knn(queries + i * d, k, result, excluded);
  });
}

}  // namespace quadmotion::index
