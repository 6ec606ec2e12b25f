// Stub until the implementation lands (minutes away); see include/quadmotion/index.hpp.
#include "quadmotion/error.hpp"
#include "quadmotion/index.hpp"

namespace quadmotion::index {
namespace {
[[noreturn]] void todo() { throw Error("quadmotion: index: not implemented yet"); }
}  // namespace
struct KnnIndex::Tree {};
bool IndexOptions::IsValid(std::string*) const { todo(); }
bool RowRanges::contains(int64_t) const { todo(); }
void RowRanges::add(int64_t, int64_t) { todo(); }
float squared_distance(const float*, const float*, int) { todo(); }
std::vector<Neighbour> brute_force_knn(const float*, int64_t, int, const float*, int, const RowRanges*) {
  todo();
}
KnnIndex::KnnIndex() = default;
KnnIndex::KnnIndex(const float*, int64_t, int, const IndexOptions&) { todo(); }
KnnIndex::KnnIndex(KnnIndex&&) noexcept = default;
KnnIndex& KnnIndex::operator=(KnnIndex&&) noexcept = default;
KnnIndex::~KnnIndex() = default;
size_t KnnIndex::memory_bytes() const { todo(); }
std::vector<Neighbour> KnnIndex::knn(const float*, int, const RowRanges*) const { todo(); }
void KnnIndex::knn(const float*, int, std::vector<Neighbour>&, const RowRanges*) const { todo(); }
std::vector<std::vector<Neighbour>> KnnIndex::knn_batch(const float*, int64_t, int, const RowRanges*) const {
  todo();
}
}  // namespace quadmotion::index
