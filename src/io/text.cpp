// PLACEHOLDER: replaced by the real implementation; every function throws until then.
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
namespace quadmotion::io {
Motion read_trc(const std::filesystem::path&, Warnings*) { throw quadmotion::Error("not implemented yet"); }
Motion read_marker_csv(const std::filesystem::path&, const ReadOptions&, Warnings*) { throw quadmotion::Error("not implemented yet"); }
Motion read_dog_joints(const std::filesystem::path&, const ReadOptions&, Warnings*) { throw quadmotion::Error("not implemented yet"); }
void write_trc(const Motion&, const std::filesystem::path&) { throw quadmotion::Error("not implemented yet"); }
void write_marker_csv(const Motion&, const std::filesystem::path&) { throw quadmotion::Error("not implemented yet"); }
}
