// quadmotion's kd-tree (kdtree.cpp), internal to the exact kNN.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

#include "scan.hpp"

namespace quadmotion::index::detail {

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
struct KdNode {
  uint32_t begin = 0, end = 0;    // rows [begin, end) in leaf order; begin % kBlock == 0
  int32_t left = -1, right = -1;  // children; -1 for a leaf
  int32_t dim = 0;
  float low = 0, high = 0;  // max of the left child's coordinate, min of the right child's
};

struct KdTree {
  int dim = 0;
  int64_t rows = 0;
  int leaf_rows = kBlock;
  std::vector<float> blocks;     // leaf order, kBlock-row dimension-major blocks from base()
  std::vector<uint32_t> row_of;  // position -> row
  std::vector<uint32_t> pos_of;  // row -> position
  std::vector<KdNode> nodes;     // nodes[0] is the root
  std::vector<float> lo, hi;     // bounding box of all rows
  // kAuto: queries for at least this many neighbours scan the blocks instead of searching the
  // tree (KnnIndex sets it once at build from its rule, which is monotone in k, so a query
  // pays a comparison instead of the rule's two pow() calls: 0.01-0.02 us of a 0.1 us 1-NN).
  int64_t scan_from_k = std::numeric_limits<int64_t>::max();

  // `rows_major`: the n x d rows, which become the tree's own storage (row-major while
  // building, then blocked in place); a caller that has no further use for its rows moves them
  // in, so the build never holds two copies.
  KdTree(std::vector<float> row_major, int64_t n, int d, int leaf);

  void bounds(uint32_t begin, uint32_t end, float* mn, float* mx) const;

  // Per building thread, freed when the build is done.
  struct Scratch {
    std::vector<uint32_t> vals, bucket;  // the split dimension's values as orderable bits
    std::vector<uint8_t> left;           // per row: goes to the left child
  };

  // Builds the subtree over rows [begin, end) into `out` (its root at the returned index);
  // mn/mx are the bounds of those rows (the parent computes them while it partitions, so no
  // level needs a pass of its own for them). The two halves of the top levels are built on
  // two threads, each into its own vector.
  int32_t build(uint32_t begin, uint32_t end, std::vector<KdNode>& out, int depth, Scratch& sc,
                const float* mn, const float* mx);

  // The rank-th smallest (from 0) of the n values v[] (orderable bits): one counting pass
  // spreads them over at most 4,096 buckets between their minimum and maximum, then only the
  // bucket holding rank is selected exactly (a selection over all n 64-bit keys was most of
  // the build).
  static uint32_t select_value(const uint32_t* v, uint32_t n, uint32_t rank, std::vector<uint32_t>& bucket);

  // Puts (mid - begin) rows smallest in dimension d first (ties: the first ones by position),
  // sets the node's low/high and fills the two children's bounds.
  void split(uint32_t begin, uint32_t end, uint32_t mid, int d, KdNode& node, Scratch& sc, float* lmn,
             float* lmx, float* rmn, float* rmx);

  size_t memory_bytes() const;

  void point(int64_t row, float* out) const;

  // The first block (the buffer's first 64-byte boundary; scan.hpp, aligned_start).
  const float* base() const { return aligned_start(blocks.data()); }
  float* base() { return aligned_start(blocks.data()); }
  float* row_ptr(uint32_t r) { return base() + static_cast<size_t>(r) * dim; }
};

// The k nearest rows of q (into top), skipping `excluded`.
void kd_search(const KdTree& t, const float* q, TopK& top, const RowRanges* excluded);

// The two steps both kd-trees share (this one and QuantisedKnnIndex's over 16-bit codes,
// quantised.cpp); Node has begin, end, left, right, dim, low, high like KdNode.
//
// A leaf's rows in chunks of at most leaf_rows rows (a leaf of identical points can be
// longer): distances(b0, b1, d2) fills the squared distances of blocks [b0, b1), then
// row(position, d2) sees each row of the leaf.
template <class Node, class Distances, class Row>
void for_leaf_rows(const Node& n, int leaf_rows, float* d2, Distances&& distances, Row&& row) {
  const int64_t chunk = leaf_rows / kBlock;
  const int64_t last = (static_cast<int64_t>(n.end) + kBlock - 1) / kBlock;
  for (int64_t b0 = n.begin / kBlock; b0 < last; b0 += chunk) {
    const int64_t b1 = std::min(last, b0 + chunk);
    distances(b0, b1, d2);
    const int64_t first = b0 * kBlock, cnt = std::min<int64_t>(b1 * kBlock, n.end) - first;
    for (int64_t i = 0; i < cnt; ++i) row(first + i, d2[i]);
  }
}

// The classic descent (nanoflann's): the closer child first, the farther one only when the
// incremental lower bound of its cell (the parent's with this dimension's term replaced by
// the squared distance to the split) is within s.limit(). `point` is the query in the nodes'
// coordinates, `dists` its per-dimension squared distances to the current cell; s.leaf(node)
// searches a leaf.
template <class Node, class Search>
void kd_descend(Search& s, const std::vector<Node>& nodes, const float* point, float* dists, int32_t id,
                float mindist) {
  const Node& n = nodes[static_cast<size_t>(id)];
  if (n.left < 0) {
    s.leaf(n);
    return;
  }
  const float v = point[n.dim];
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
  kd_descend(s, nodes, point, dists, best, mindist);
  const float saved = dists[n.dim];
  const float m = mindist + cut - saved;
  if (m <= s.limit()) {
    dists[n.dim] = cut;
    kd_descend(s, nodes, point, dists, other, m);
    dists[n.dim] = saved;
  }
}

}  // namespace quadmotion::index::detail
