// PLACEHOLDER: replaced by the real implementation; every function throws until then.
#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"
namespace quadmotion::prepare {
std::string QualityReport::to_json() const { throw quadmotion::Error("not implemented yet"); }
QualityReport check_quality(const Motion&, const MarkerSet&, const QualityOptions&) { throw quadmotion::Error("not implemented yet"); }
void fix_swaps(Motion&, const std::vector<SwapEvent>&) { throw quadmotion::Error("not implemented yet"); }
}
