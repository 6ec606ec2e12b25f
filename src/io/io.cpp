// PLACEHOLDER: replaced by the real implementation; every function throws until then.
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
namespace quadmotion::io {
std::string format_name(Format) { throw quadmotion::Error("not implemented yet"); }
Format parse_format(const std::string&) { throw quadmotion::Error("not implemented yet"); }
Format detect_format(const std::filesystem::path&) { throw quadmotion::Error("not implemented yet"); }
Motion read_motion(const std::filesystem::path&, const ReadOptions&, Warnings*) { throw quadmotion::Error("not implemented yet"); }
void write_motion(const Motion&, const std::filesystem::path&) { throw quadmotion::Error("not implemented yet"); }
}
