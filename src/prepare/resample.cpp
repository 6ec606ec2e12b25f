// PLACEHOLDER: replaced by the real implementation; every function throws until then.
#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"
namespace quadmotion::prepare {
bool ResampleOptions::IsValid(std::string*) const { throw quadmotion::Error("not implemented yet"); }
Motion resample(const Motion&, const ResampleOptions&) { throw quadmotion::Error("not implemented yet"); }
}
