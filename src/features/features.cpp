// Stub until the implementation lands (minutes away); see include/quadmotion/features.hpp.
#include "quadmotion/features.hpp"

#include "quadmotion/error.hpp"

namespace quadmotion::features {
namespace {
[[noreturn]] void todo() { throw Error("quadmotion: features: not implemented yet"); }
}  // namespace
std::string feature_set_name(FeatureSet) { todo(); }
FeatureSet parse_feature_set(const std::string&) { todo(); }
std::vector<FeatureSet> parse_feature_sets(const std::string&) { todo(); }
FeatureLayout feature_layout(FeatureSet) { todo(); }
std::vector<float> normalised_points(const Motion&, const RoleIndices&) { todo(); }
int64_t FeatureMatrix::num_valid() const { todo(); }
FeatureMatrix compute_features(const Motion&, const RoleIndices&, FeatureSet) { todo(); }
FeatureMatrix compute_features(const Motion&, const MarkerSet&, FeatureSet) { todo(); }
bool FeatureOptions::IsValid(std::string*) const { todo(); }
FeatureMatrix query_features(const Motion&, const MarkerSet&, const FeatureOptions&) { todo(); }
}  // namespace quadmotion::features
