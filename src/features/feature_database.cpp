// Stub until the implementation lands (minutes away); see include/quadmotion/features.hpp.
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/features.hpp"

namespace quadmotion::features {
namespace {
[[noreturn]] void todo() { throw Error("quadmotion: features: not implemented yet"); }
}  // namespace
int64_t FeatureTrial::source_frame(int64_t) const { todo(); }
int64_t FeatureTrial::feature_frame(int64_t) const { todo(); }
int FeatureDatabase::trial_index(int64_t) const { todo(); }
int FeatureDatabase::find_trial(const std::string&) const { todo(); }
int64_t FeatureDatabase::row_of(int, int64_t) const { todo(); }
int64_t FeatureDatabase::total_skipped() const { todo(); }
void FeatureDatabase::add(const FeatureMatrix&, FeatureTrial, int64_t, double) { todo(); }
void FeatureDatabase::update_spread() { todo(); }
FeatureDatabase build_feature_database(const Database&, const FeatureOptions&) { todo(); }
FeatureDatabase build_feature_database(std::span<const Motion>, const MarkerSet&, const FeatureOptions&) {
  todo();
}
}  // namespace quadmotion::features
