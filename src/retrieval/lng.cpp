// Stub until the implementation lands (minutes away); see include/quadmotion/lng.hpp.
#include "quadmotion/lng.hpp"

#include "quadmotion/error.hpp"

namespace quadmotion::retrieval {
namespace {
[[noreturn]] void todo() { throw Error("quadmotion: lng: not implemented yet"); }
}  // namespace
std::string exclude_name(Exclude) { todo(); }
Exclude parse_exclude(const std::string&) { todo(); }
index::RowRanges excluded_rows(const features::FeatureDatabase&, Exclude, const QueryIdentity&) { todo(); }
QueryIdentity identity_of(const features::FeatureDatabase&, int) { todo(); }
std::vector<PoseMatch> search_pose(const features::FeatureDatabase&, const index::KnnIndex&, const float*,
                                   int, const index::RowRanges*) {
  todo();
}
bool LngGraphOptions::IsValid(std::string*) const { todo(); }
LngGraph::LngGraph(const features::FeatureDatabase& db, const LngGraphOptions& options)
    : db_(&db), options_(options) {}
void LngGraph::push(std::span<const index::Neighbour>) { todo(); }
void LngGraph::reset() { todo(); }
std::span<const LngPath> LngGraph::paths() const { todo(); }
int64_t LngGraph::count_paths(int) const { todo(); }
void LngGraph::extend(Layer&, const Layer*) const { todo(); }
bool LngOptions::IsValid(std::string*) const { todo(); }
MotionSearchResult search_motion(const features::FeatureDatabase&, const index::KnnIndex&,
                                 const features::FeatureMatrix&, const LngOptions&, const QueryIdentity&) {
  todo();
}
MotionSearchResult search_motion(const features::FeatureDatabase&,
                                 std::span<const std::vector<index::Neighbour>>, const LngOptions&) {
  todo();
}
}  // namespace quadmotion::retrieval
