// PLACEHOLDER: replaced by the real implementation; every function throws until then.
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
namespace quadmotion::io {
Track2D read_track2d(const std::filesystem::path&, const Read2DOptions&, Warnings*) { throw quadmotion::Error("not implemented yet"); }
void write_dlc_csv(const Track2D&, const std::filesystem::path&) { throw quadmotion::Error("not implemented yet"); }
}
