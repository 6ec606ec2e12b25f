// PLACEHOLDER: replaced by the real implementation; every function throws until then.
#include "quadmotion/error.hpp"
#include "quadmotion/markerset.hpp"
namespace quadmotion {
std::string role_name(Role) { throw quadmotion::Error("not implemented yet"); }
Role parse_role(const std::string&) { throw quadmotion::Error("not implemented yet"); }
std::vector<std::string> MarkerSet::with_role(Role) const { throw quadmotion::Error("not implemented yet"); }
std::string MarkerSet::to_json() const { throw quadmotion::Error("not implemented yet"); }
MarkerSet MarkerSet::from_json(const std::string&, const std::string&) { throw quadmotion::Error("not implemented yet"); }
MarkerSet MarkerSet::load(const std::filesystem::path&) { throw quadmotion::Error("not implemented yet"); }
const MarkerSet& builtin_markerset(const std::string&) { throw quadmotion::Error("not implemented yet"); }
std::vector<std::string> builtin_markerset_names() { throw quadmotion::Error("not implemented yet"); }
MarkerSet resolve_markerset(const std::string&) { throw quadmotion::Error("not implemented yet"); }
std::optional<MarkerSet> detect_markerset(const std::vector<std::string>&) { throw quadmotion::Error("not implemented yet"); }
RoleIndices resolve_roles(const MarkerSet&, const Motion&) { throw quadmotion::Error("not implemented yet"); }
}
