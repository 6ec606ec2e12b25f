// quadmotion's kd-tree: the build (exact-rank median splits, rows moved in place, leaves in
// the scan's block layout) and the search. Compiled with -ffp-contract=off like the scan (its
// leaves use the scan's kernels; src/index/sources.cmake).
#include "kdtree.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <exception>
#include <limits>
#include <thread>

namespace quadmotion::index::detail {

namespace {

inline uint32_t orderable(float v) {
  const uint32_t u = bits_of(v);
  return (u & 0x80000000u) ? ~u : (u | 0x80000000u);
}
inline float from_orderable(uint32_t u) { return float_of((u & 0x80000000u) ? (u & 0x7fffffffu) : ~u); }

}  // namespace

// `rows_major`: the n x d rows, which become the tree's own storage (row-major while
// building, then blocked in place); a caller that has no further use for its rows moves them
// in, so the build never holds two copies.
KdTree::KdTree(std::vector<float> row_major, int64_t n, int d, int leaf) : dim(d), rows(n) {
  leaf_rows = std::max(kBlock, (leaf + kBlock - 1) / kBlock * kBlock);
  const int64_t nb = (n + kBlock - 1) / kBlock;
  blocks = std::move(row_major);
  // Room for the padding to whole blocks and the alignment (a caller that moves its rows in
  // reserves it, so this does not reallocate), then the rows moved up to the aligned start.
  const size_t values = static_cast<size_t>(n) * static_cast<size_t>(d);
  blocks.resize(static_cast<size_t>(nb * kBlock * d) + kAlignPad / sizeof(float), 0.0f);
  const float* unaligned = blocks.data();
  if (base() != unaligned) {
    std::memmove(base(), unaligned, values * sizeof(float));
    std::fill(blocks.data(), base(), 0.0f);
    std::fill(base() + values, blocks.data() + blocks.size(), 0.0f);
  }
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
    float* p = base() + b * kBlock * d;
    std::copy_n(p, tmp.size(), tmp.data());
    for (int l = 0; l < kBlock; ++l)
      for (int j = 0; j < d; ++j) p[j * kBlock + l] = tmp[static_cast<size_t>(l * d + j)];
  }
  pos_of.resize(static_cast<size_t>(n));
  for (int64_t p = 0; p < n; ++p) pos_of[row_of[static_cast<size_t>(p)]] = static_cast<uint32_t>(p);
  advise_huge_pages(blocks.data(), blocks.size() * sizeof(float));
  advise_huge_pages(row_of.data(), row_of.size() * sizeof(uint32_t));
  advise_huge_pages(nodes.data(), nodes.size() * sizeof(KdNode));
}

void KdTree::bounds(uint32_t begin, uint32_t end, float* mn, float* mx) const {
  for (int j = 0; j < dim; ++j) {
    mn[j] = std::numeric_limits<float>::infinity();
    mx[j] = -std::numeric_limits<float>::infinity();
  }
  for (uint32_t r = begin; r < end; ++r) {
    const float* p = base() + static_cast<size_t>(r) * dim;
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
int32_t KdTree::build(uint32_t begin, uint32_t end, std::vector<KdNode>& out, int depth, Scratch& sc,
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
uint32_t KdTree::select_value(const uint32_t* v, uint32_t n, uint32_t rank, std::vector<uint32_t>& bucket) {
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
void KdTree::split(uint32_t begin, uint32_t end, uint32_t mid, int d, KdNode& node, Scratch& sc, float* lmn,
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

size_t KdTree::memory_bytes() const {
  return blocks.capacity() * sizeof(float) + (row_of.capacity() + pos_of.capacity()) * sizeof(uint32_t) +
         nodes.capacity() * sizeof(KdNode) + (lo.capacity() + hi.capacity()) * sizeof(float);
}

void KdTree::point(int64_t row, float* out) const {
  const uint32_t p = pos_of[static_cast<size_t>(row)];
  const float* b = base() + static_cast<size_t>(p / kBlock) * kBlock * dim + p % kBlock;
  for (int j = 0; j < dim; ++j) out[j] = b[j * kBlock];
}

namespace {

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

  float limit() const { return widened(top.worst()); }

  void leaf(const KdNode& n) {
    float w = limit();
    for_leaf_rows(
        n, t.leaf_rows, d2,
        [&](int64_t b0, int64_t b1, float* out) { block_distances(t.base(), t.dim, b0, b1, q, out); },
        [&](int64_t position, float d) {
          if (!(d <= w)) return;
          const int64_t row = t.row_of[static_cast<size_t>(position)];
          if (excluded && excluded->contains(row)) return;
          top.offer(d, row);
          w = limit();
        });
  }
};

thread_local std::vector<float> tl_kd;

}  // namespace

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
  kd_descend(s, t.nodes, q, dists, 0, mindist);
}

}  // namespace quadmotion::index::detail
