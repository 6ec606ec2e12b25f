// Internals of the exact kNN shared by its three source files: scan.cpp (the SIMD
// brute-force scan), kdtree.cpp (quadmotion's kd-tree) and knn_index.cpp (the KnnIndex
// facade and nanoflann). Not installed: include/quadmotion/index.hpp is the interface.
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "quadmotion/index.hpp"
#include "quadmotion/parallel.hpp"

namespace quadmotion::index::detail {

constexpr int kBlock = 16;  // rows per brute-force block (one AVX-512 or two AVX2 registers)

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

// Block storage starts on a 64-byte boundary: a vector's buffer is only 16-byte aligned
// (glibc puts large ones 16 bytes past a page), and an unaligned 64-byte AVX-512 load
// then spans two cache lines, which made two copies of the same blocks differ in speed by
// up to 24% depending on where malloc put them. Vectors of blocks keep kAlignPad spare
// values at the end, and the blocks begin at aligned_start() of the buffer.
constexpr size_t kAlignPad = 64;  // bytes
template <class T>
T* aligned_start(T* p) {
  return reinterpret_cast<T*>((reinterpret_cast<uintptr_t>(p) + kAlignPad - 1) & ~uintptr_t{kAlignPad - 1});
}

// Asks the kernel to back the whole 2 MB pages inside [p, p + bytes) by huge pages, now
// (MADV_HUGEPAGE, then MADV_COLLAPSE, Linux 6.1+; a failure is ignored: the memory stays in
// 4 KB pages). A kd-tree query jumps between leaves all over its blocks, and with 4 KB pages
// every leaf is a TLB miss: a 1-NN query at 524,288 x 10 rows costs about 2 us, mostly such
// misses, and two identical trees differed by 1.25x. Regions under 2 MB are left alone.
void advise_huge_pages(const void* p, size_t bytes);

// knn_batch of KnnIndex and QuantisedKnnIndex: out resized to n, then query(i, out[i]) for
// every i, in chunks of 8 queries handed to `threads` threads by parallel_for (an atomic
// cursor, so a chunk of slow queries does not hold the others back); each result has its own
// slot and each thread its own scratch (the thread_local buffers), so the answers are those
// of the single-query loop whatever the thread count. Batches under 16 queries stay on the
// calling thread: starting a thread costs about as much as a few 256-NN searches.
template <class Query>
void batch_in_chunks(int64_t n, int threads, std::vector<std::vector<Neighbour>>& out, Query&& query) {
  out.resize(static_cast<size_t>(std::max<int64_t>(n, 0)));
  if (n <= 0) return;
  constexpr int64_t kBatchChunk = 8;
  const auto chunks = static_cast<size_t>((n + kBatchChunk - 1) / kBatchChunk);
  const int workers = n < 2 * kBatchChunk ? 1 : worker_count(threads, chunks);
  parallel_for(chunks, workers, [&] {
    return [&](size_t c) {
      const int64_t first = static_cast<int64_t>(c) * kBatchChunk, last = std::min(n, first + kBatchChunk);
      for (int64_t i = first; i < last; ++i) query(i, out[static_cast<size_t>(i)]);
    };
  });
}

// ---- the scan (scan.cpp) ----

// Copies rows into blocks of kBlock rows stored dimension-major (block b, dimension d,
// lane l at ((b * dim) + d) * kBlock + l), so that one vector holds one dimension of 16 (8)
// rows; the last block is padded with zeros (its extra lanes are never offered). The blocks
// begin at aligned_start(result.data()).
std::vector<float> to_blocks(const float* data, int64_t rows, int dim);

// Squared distances of the rows of blocks [b0, b1) into d2, bit-identical to
// squared_distance() (scan.cpp says how each kernel keeps that).
void block_distances_scalar(const float* blocks, int dim, int64_t b0, int64_t b1, const float* q, float* d2);
__attribute__((target("avx2"))) void block_distances_avx2(const float* blocks, int dim, int64_t b0,
                                                          int64_t b1, const float* q, float* d2);
__attribute__((target("avx512f"))) void block_distances_avx512(const float* blocks, int dim, int64_t b0,
                                                               int64_t b1, const float* q, float* d2);

// Which kernels run: the CPU's best (0 scalar, 1 AVX2, 2 AVX-512), capped by
// set_simd_cap_for_testing() so that tests can check every path on one machine.
extern const int kCpuSimd;
extern std::atomic<int> g_simd_cap;
inline int simd_level() { return std::min(kCpuSimd, g_simd_cap.load(std::memory_order_relaxed)); }

// Inline: the kd-tree's leaves call it once per chunk of blocks.
inline void block_distances(const float* blocks, int dim, int64_t b0, int64_t b1, const float* q, float* d2) {
  const int level = simd_level();
  if (level == 2)
    block_distances_avx512(blocks, dim, b0, b1, q, d2);
  else if (level == 1)
    block_distances_avx2(blocks, dim, b0, b1, q, d2);
  else
    block_distances_scalar(blocks, dim, b0, b1, q, d2);
}

// The brute-force kNN over `blocks` (to_blocks' layout, or the kd-tree's blocks with row_of /
// pos_of mapping positions and rows): the k smallest (distance, row) pairs (scan.cpp).
void brute_select(const float* blocks, int64_t rows, int dim, const float* q, int k,
                  const RowRanges* excluded, std::vector<Neighbour>& out, const uint32_t* row_of = nullptr,
                  const uint32_t* pos_of = nullptr);

}  // namespace quadmotion::index::detail
