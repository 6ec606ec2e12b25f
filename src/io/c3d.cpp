// PLACEHOLDER: replaced by the real implementation; every function throws until then.
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
namespace quadmotion::io {
Motion read_c3d(const std::filesystem::path&, Warnings*) { throw quadmotion::Error("not implemented yet"); }
void write_c3d(const Motion&, const std::filesystem::path&) { throw quadmotion::Error("not implemented yet"); }
}
