// PLACEHOLDER: replaced by the real implementation; every function throws until then.
#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"
namespace quadmotion::prepare {
bool GapFillOptions::IsValid(std::string*) const { throw quadmotion::Error("not implemented yet"); }
GapFillSummary fill_gaps(Motion&, const GapFillOptions&) { throw quadmotion::Error("not implemented yet"); }
}
