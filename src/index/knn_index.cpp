// Exact kNN: a nanoflann kd-tree for large databases, a blocked brute-force scan for small
// ones. Both rank candidates with the same squared_distance() and the same (distance, row)
// order, so they return identical answers (tests/index/knn_index_test.cpp checks this).
#include <algorithm>
#include <cfloat>
#include <cmath>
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
  TreeResultSet(TopK& top, const RowRanges* excluded) : top_(top), excluded_(excluded) {}
  size_t size() const { return top_.size(); }
  bool full() const { return top_.full(); }
  bool addPoint(float d2, uint32_t row) {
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

constexpr int kBlock = 8;  // rows per brute-force block (one AVX register of lanes)

// Copies rows into blocks of kBlock rows stored dimension-major (block b, dimension d,
// lane l at ((b * dim) + d) * kBlock + l), so that one vector holds one dimension of eight
// rows; the last block is padded with zeros (its extra lanes are never offered).
std::vector<float> to_blocks(const float* data, int64_t rows, int dim) {
  const int64_t nb = (rows + kBlock - 1) / kBlock;
  std::vector<float> blocks(static_cast<size_t>(nb * dim * kBlock), 0.0f);
  for (int64_t r = 0; r < rows; ++r)
    for (int d = 0; d < dim; ++d)
      blocks[static_cast<size_t>(((r / kBlock) * dim + d) * kBlock + r % kBlock)] = data[r * dim + d];
  return blocks;
}

// Squared distances of the rows of blocks [b0, b1) into d2. Lanes are rows and each lane
// accumulates in dimension order exactly like squared_distance(), so the sums are
// bit-identical; compiled for AVX2 and for baseline SSE2 (no FMA: it would round differently).
__attribute__((target_clones("avx2", "default"))) void block_distances(const float* blocks, int dim,
                                                                       int64_t b0, int64_t b1, const float* q,
                                                                       float* d2) {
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

// The scan proper over rows [first, last): distances a chunk of blocks at a time (stays in
// L1), then the top-k filter against the current k-th distance.
void scan(const float* blocks, int64_t first, int64_t last, int dim, const float* q, TopK& top) {
  constexpr int64_t kChunkBlocks = 128;
  float d2[kChunkBlocks * kBlock];
  float worst = top.worst();
  for (int64_t b = first / kBlock; b * kBlock < last; b += kChunkBlocks) {
    const int64_t be = std::min((last + kBlock - 1) / kBlock, b + kChunkBlocks);
    block_distances(blocks, dim, b, be, q, d2);
    const int64_t r0 = std::max(first, b * kBlock), r1 = std::min(last, be * kBlock);
    for (int64_t r = r0; r < r1; ++r) {
      const float v = d2[r - b * kBlock];
      if (v <= worst) {
        top.offer(v, r);
        worst = top.worst();
      }
    }
  }
}

void scan_all(const float* blocks, int64_t rows, int dim, const float* q, TopK& top,
              const RowRanges* excluded) {
  if (!excluded || excluded->empty()) {
    scan(blocks, 0, rows, dim, q, top);
    return;
  }
  int64_t at = 0;
  for (const auto& [a, b] : excluded->ranges) {
    if (a > at) scan(blocks, at, std::min(a, rows), dim, q, top);
    at = std::max(at, b);
    if (at >= rows) return;
  }
  if (at < rows) scan(blocks, at, rows, dim, q, top);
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

struct KnnIndex::Tree {
  DataAdaptor adaptor;
  index::Tree tree;
  Tree(const float* data, int64_t rows, int dim, int leaf)
      : adaptor{data, rows, dim},
        tree(static_cast<size_t>(dim), adaptor,
             nanoflann::KDTreeSingleIndexAdaptorParams(static_cast<size_t>(leaf))) {}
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
  if (tree_) bytes += sizeof(Tree) + tree_->tree.usedMemory(tree_->tree);
  bytes += blocks_.size() * sizeof(float);
  return bytes;
}

void KnnIndex::knn(const float* query, int k, std::vector<Neighbour>& out, const RowRanges* excluded) const {
  if (k < 1) throw InvalidArgument("quadmotion: kNN: k must be >= 1, found " + std::to_string(k));
  TopK top(k, tl_heap);
  if (rows_ > 0) {
    if (tree_) {
      TreeResultSet result(top, excluded);
      tree_->tree.findNeighbors(result, query, nanoflann::SearchParams());
    } else {
      scan_all(blocks_.data(), rows_, dim_, query, top, excluded);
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
