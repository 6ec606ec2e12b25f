// PLACEHOLDER: replaced by the real implementation; every function throws until then.
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
namespace quadmotion::io {
Motion read_bvh(const std::filesystem::path&, const ReadOptions&, Warnings*) { throw quadmotion::Error("not implemented yet"); }
}
