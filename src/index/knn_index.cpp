// Exact kNN: our kd-tree for large databases, a blocked brute-force scan for small ones, and
// nanoflann's kd-tree for comparison (IndexMethod::kNanoflann). All rank candidates with the same
// squared_distance() and the same (distance, row) order, so they return identical answers
// (tests/index/knn_index_test.cpp checks this).
// This file is the facade (options, KnnIndex, the nanoflann adaptor); the scan is scan.cpp and
// the kd-tree kdtree.cpp.
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>

#include "kdtree.hpp"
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

using detail::brute_select;
using detail::Candidate;
using detail::kBlock;
using detail::kd_search;
using detail::KdTree;
using detail::to_blocks;
using detail::TopK;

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
  // kAuto over a small database also keeps the rows in row order: there the scan ranks every
  // row, and mapping 1,000 tree positions to rows first made kAuto's scan 1.10-1.15x the plain
  // scan (bench_index_grid, 1,000 x 10 at k = 64); at most 4,096 x dim floats.
  constexpr int64_t kRowOrderCopyRows = 4096;
  if (auto_ && rows > 0 && rows <= kRowOrderCopyRows) blocks_ = to_blocks(data, rows, dim);
  if (method_ == IndexMethod::kKdTree && rows > 0)
    kd_ = std::make_unique<KdTree>(adopt ? std::move(*adopt) : std::vector<float>(data, data + rows * dim),
                                   rows, dim, options.leaf_size);
  if (kd_ && auto_) {
    // The smallest k the rule scans for (it is monotone in k: the scan's cost does not depend on
    // k, the tree's grows with it), found once by bisection.
    if (options.brute_force_max_rows >= 0) {
      kd_->scan_from_k = rows <= options.brute_force_max_rows ? 1 : std::numeric_limits<int64_t>::max();
    } else if (scan_is_faster(rows, dim, std::numeric_limits<int>::max())) {
      int lo = 1, hi = std::numeric_limits<int>::max();  // scan_is_faster(hi) holds
      while (lo < hi) {
        const int mid = lo + (hi - lo) / 2;
        if (scan_is_faster(rows, dim, mid))
          hi = mid;
        else
          lo = mid + 1;
      }
      kd_->scan_from_k = lo;
    }
  }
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
    const float* b = detail::aligned_start(blocks_.data()) + (row / kBlock) * kBlock * dim_ + row % kBlock;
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
  if (kd_) return k >= kd_->scan_from_k ? IndexMethod::kBruteForce : IndexMethod::kKdTree;
  const bool scan = options_.brute_force_max_rows >= 0 ? rows_ <= options_.brute_force_max_rows
                                                       : scan_is_faster(rows_, dim_, k);
  return scan ? IndexMethod::kBruteForce : IndexMethod::kKdTree;
}

void KnnIndex::knn(const float* query, int k, std::vector<Neighbour>& out, const RowRanges* excluded) const {
  if (k < 1) throw InvalidArgument("quadmotion: kNN: k must be >= 1, found " + std::to_string(k));
  TopK top(k, tl_heap);
  if (rows_ > 0) {
    if (kd_ && auto_ && method_for(k) == IndexMethod::kBruteForce && !blocks_.empty()) {
      brute_select(detail::aligned_start(blocks_.data()), rows_, dim_, query, k, excluded, out);
      return;
    }
    if (kd_ && auto_ && method_for(k) == IndexMethod::kBruteForce) {
      brute_select(kd_->base(), rows_, dim_, query, k, excluded, out, kd_->row_of.data(), kd_->pos_of.data());
      return;
    }
    if (kd_) {
      kd_search(*kd_, query, top, excluded);
    } else if (tree_) {
      TreeResultSet result(top, excluded, tree_->row_of.data());
      tree_->tree.findNeighbors(result, query, nanoflann::SearchParams());
    } else {
      brute_select(detail::aligned_start(blocks_.data()), rows_, dim_, query, k, excluded, out);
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

// Queries go out in chunks to the threads (detail::batch_in_chunks, scan.hpp), so the answers
// are those of the single-query loop whatever the thread count.
std::vector<std::vector<Neighbour>> KnnIndex::knn_batch(const float* queries, int64_t n, int k,
                                                        const RowRanges* excluded, int threads) const {
  std::vector<std::vector<Neighbour>> out;
  knn_batch(queries, n, k, out, excluded, threads);
  return out;
}

void KnnIndex::knn_batch(const float* queries, int64_t n, int k, std::vector<std::vector<Neighbour>>& out,
                         const RowRanges* excluded, int threads) const {
  if (k < 1) throw InvalidArgument("quadmotion: kNN: k must be >= 1, found " + std::to_string(k));
  detail::batch_in_chunks(n, threads, out, [&](int64_t i, std::vector<Neighbour>& result) {
    knn(queries + i * dim_, k, result, excluded);
  });
}

}  // namespace quadmotion::index
