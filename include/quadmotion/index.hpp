// Exact Euclidean k-nearest-neighbour search over row-major float32 data (the paper's
// pose kNN, section 4.2). Three methods give identical answers: quadmotion's kd-tree, a
// SIMD brute-force scan, which is faster for small databases and large k (k = 256 of 9,000
// rows in 15-D visits most of the tree anyway), and nanoflann's kd-tree as the library
// reference; IndexMethod::kAuto builds the kd-tree and chooses per query between searching it
// and scanning its blocks, by rows, k and dimension (up to 4,096 rows it also keeps the rows
// in row order for the scan). The kd-tree and
// the scan keep their own copy of the rows in a 16-row SIMD block layout (read a row back
// with point()); nanoflann keeps a pointer to the caller's data, which must then outlive the
// index and must not change. Passing data that outlives the index is always safe.
//
// Results are sorted by (distance, row): equal distances come out in row order, and when
// several rows tie for the k-th place the smaller rows are kept, so an answer never depends
// on the method or the tree layout. Distances are Euclidean (not squared), in the feature
// units. Searches are const and thread-safe; building is not.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace quadmotion::index {

namespace detail {
struct KdTree;  // src/index/kdtree.hpp
// For tests: caps the SIMD kernels of the scan and the kd-tree leaves (0 scalar, 1 AVX2,
// 2 AVX-512, the default; the CPU's best is used when it is lower), so that every path can
// be checked on one machine; returns the previous cap. Do not call while searches run.
int set_simd_cap_for_testing(int level);
// The kernels in use: min(the CPU's best, the cap).
int simd_level_in_use();
}  // namespace detail

// kAuto's measured rule: true when scanning all `rows` rows of dimension `dim` for k
// neighbours is faster than the kd-tree (bench/bench_index_grid, docs/retrieval.md).
bool scan_is_faster(int64_t rows, int dim, int k);

struct Neighbour {
  int64_t row = 0;
  float distance = 0.0f;  // Euclidean, not squared
};

// kKdTree: quadmotion's kd-tree (median splits, leaves in the scan's SIMD block layout);
// kNanoflann: nanoflann's KDTreeSingleIndexAdaptor over a leaf-ordered copy, kept as the
// library reference (bench/bench_index compares them).
enum class IndexMethod { kAuto, kKdTree, kBruteForce, kNanoflann };

struct IndexOptions {
  IndexMethod method = IndexMethod::kAuto;
  // kd-tree: maximum points per leaf (rounded up to a multiple of 16 for kKdTree, whose
  // leaves are 16-row SIMD blocks; nanoflann's leaf_max_size for kNanoflann). 64 measured
  // fastest for kKdTree at 1M rows of 15-D and 3.24M of 10-D (bench_index,
  // bench_reconstruction); nanoflann is best near 10-16.
  int leaf_size = 64;
  // kAuto builds the kd-tree and, per query, either searches it or scans its blocks: -1 (the
  // default) by rows, k and dimension (scan_is_faster(), fitted to bench/bench_index_grid:
  // e.g. 9,000 x 15 rows scan for k >= 64 and search the tree for k <= 16, 36,000 x 15
  // scan for k = 256 only); a value >= 0 scans up to that many rows for every k.
  int64_t brute_force_max_rows = -1;
  bool IsValid(std::string* error) const;
};

// Rows a search must skip: sorted, disjoint half-open ranges [first, last). Used to keep a
// query's own trial (session, subject) out of its answers without spending k on it.
struct RowRanges {
  std::vector<std::pair<int64_t, int64_t>> ranges;
  bool empty() const { return ranges.empty(); }
  bool contains(int64_t row) const;
  // Adds [first, last) and keeps the ranges sorted and merged.
  void add(int64_t first, int64_t last);
};

// Squared Euclidean distance accumulated in dimension order in float; the kd-tree and the
// brute-force scan both use exactly this function, so they agree bit for bit.
float squared_distance(const float* a, const float* b, int dim);

// The obvious reference: every row's distance, sorted by (distance, row), first min(k, rows).
std::vector<Neighbour> brute_force_knn(const float* data, int64_t rows, int dim, const float* query, int k,
                                       const RowRanges* excluded = nullptr);

class KnnIndex {
 public:
  KnnIndex();
  // Builds over `rows` rows of `dim` floats at `data` (kept by pointer). rows may be 0.
  // Throws InvalidArgument for dim < 1, rows < 0 or invalid options.
  KnnIndex(const float* data, int64_t rows, int dim, const IndexOptions& options = {});
  // Builds over rows it takes over (data.size() / dim rows): the kd-tree (kKdTree, kAuto)
  // builds in that storage itself, so the build holds one copy of the rows instead of two
  // (the multi-view 2D index's hundreds of millions of entries). data is left empty. Throws
  // InvalidArgument when data.size() is not a multiple of dim.
  KnnIndex(std::vector<float>&& data, int dim, const IndexOptions& options = {});
  KnnIndex(KnnIndex&&) noexcept;
  KnnIndex& operator=(KnnIndex&&) noexcept;
  ~KnnIndex();

  int64_t rows() const { return rows_; }
  int dim() const { return dim_; }
  // The structure built: kAuto builds the kd-tree (and reports kKdTree), whose blocks the scan
  // can also run over.
  IndexMethod method() const { return method_; }
  // The method a query for k neighbours uses: method(), or for kAuto the scan or the tree,
  // whichever IndexOptions::brute_force_max_rows (or the measured rule) says.
  IndexMethod method_for(int k) const;
  // Bytes held by the index beyond the data it points to.
  size_t memory_bytes() const;
  // Copies row `row`'s dim values into out. kKdTree and kBruteForce read their own copy, so
  // a caller may free its data after construction and read the rows back from here;
  // kNanoflann reads the caller's data. Throws InvalidArgument for a row out of range.
  void point(int64_t row, float* out) const;

  // The min(k, rows - excluded) nearest rows to query[0..dim), sorted by (distance, row).
  // k must be >= 1 (InvalidArgument otherwise).
  std::vector<Neighbour> knn(const float* query, int k, const RowRanges* excluded = nullptr) const;
  // Same, into `out` (reused storage: no allocation once it has grown).
  void knn(const float* query, int k, std::vector<Neighbour>& out, const RowRanges* excluded = nullptr) const;
  // `n` queries of dim floats each (row-major); result i belongs to query i and equals
  // knn(query i). Runs on `threads` threads (0: one per core; batches under 16 queries on the
  // calling thread); the same CPU time as the loop of knn() (bench_index_grid batch/,
  // docs/retrieval.md).
  std::vector<std::vector<Neighbour>> knn_batch(const float* queries, int64_t n, int k,
                                                const RowRanges* excluded = nullptr, int threads = 0) const;
  // Same, into `out` (resized to n; each result's storage is reused, as knn() into a vector
  // does): a caller that runs batch after batch allocates nothing once `out` has grown.
  void knn_batch(const float* queries, int64_t n, int k, std::vector<std::vector<Neighbour>>& out,
                 const RowRanges* excluded = nullptr, int threads = 0) const;

 private:
  struct Tree;
  const float* data_ = nullptr;
  int64_t rows_ = 0;
  int dim_ = 0;
  IndexMethod method_ = IndexMethod::kBruteForce;
  bool auto_ = false;  // kAuto: method_ is kKdTree, method_for(k) chooses per query
  IndexOptions options_;
  std::unique_ptr<Tree> tree_;          // kNanoflann
  std::unique_ptr<detail::KdTree> kd_;  // kKdTree
  std::vector<float> blocks_;           // brute force: the rows copied in 16-row dimension-major blocks
  std::vector<float> owned_;            // kNanoflann built from a moved-in vector: the rows
  void init(std::vector<float>* adopt);
};

}  // namespace quadmotion::index

namespace quadmotion::index {

// Rows produced on demand (for example the multi-view index's entries, projected from the
// database poses when asked): what a QuantisedKnnIndex quantises when it is built and reads
// again to rank its candidates exactly. read() must be const, thread-safe and deterministic:
// the same row must always give the same floats, bit for bit.
class RowSource {
 public:
  virtual ~RowSource() = default;
  virtual int64_t rows() const = 0;
  virtual int dim() const = 0;
  // Rows [first, first + n) into out (n x dim floats, row-major).
  virtual void read(int64_t first, int64_t n, float* out) const = 0;
};

struct QuantisedIndexOptions {
  // Rows per kd-tree leaf (rounded up to a multiple of 16, the SIMD block); 64 as KnnIndex.
  int leaf_size = 64;
  // Threads for quantising the rows (0: one per core); the tree's top levels use two.
  int threads = 0;
  bool IsValid(std::string* error) const;
};

// Exact kNN over rows kept as 16-bit codes: a kd-tree like KnnIndex's over the rows quantised
// to one global step (step = max |value| / 32767, so 2 B per value instead of 4), whose leaves
// give an approximate distance d_q with |d - d_q| <= 0.5 sqrt(dim) step (the quantisation
// error bound) plus float rounding. Every row whose d_q minus that bound can still beat the
// current k-th exact distance is read again from the RowSource and ranked by
// squared_distance() on its floats, so the answers are those of KnnIndex (and
// brute_force_knn) over the source's rows, bit for bit, ties included (tests/index
// quantised_index_test). Memory per row: 2 x dim B of codes, 4 B of position -> row map and
// about 1 B of nodes (leaf 64); no row -> position map, point() reads the source. The source
// must outlive the index. Searches are const and thread-safe.
class QuantisedKnnIndex {
 public:
  QuantisedKnnIndex();
  // Throws InvalidArgument for invalid options, dim < 1 or more than 2^32 - 1 rows.
  explicit QuantisedKnnIndex(const RowSource& source, const QuantisedIndexOptions& options = {});
  QuantisedKnnIndex(QuantisedKnnIndex&&) noexcept;
  QuantisedKnnIndex& operator=(QuantisedKnnIndex&&) noexcept;
  ~QuantisedKnnIndex();

  int64_t rows() const;
  int dim() const;
  // The quantisation step, in the rows' units.
  float step() const;
  // Bytes held by the index (codes, row map, nodes), not the source's.
  size_t memory_bytes() const;
  // As KnnIndex::knn: the min(k, rows - excluded) nearest rows, sorted by (distance, row);
  // k >= 1 (InvalidArgument otherwise).
  void knn(const float* query, int k, std::vector<Neighbour>& out, const RowRanges* excluded = nullptr) const;
  std::vector<Neighbour> knn(const float* query, int k, const RowRanges* excluded = nullptr) const;
  // As KnnIndex::knn_batch: result i equals knn(query i), on `threads` threads (0: one per core).
  void knn_batch(const float* queries, int64_t n, int k, std::vector<std::vector<Neighbour>>& out,
                 const RowRanges* excluded = nullptr, int threads = 0) const;
  // Rows read back from the source to rank candidates exactly, summed over all searches so far
  // (a measure of the quantisation's cost; relaxed atomic).
  int64_t exact_reads() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace quadmotion::index
