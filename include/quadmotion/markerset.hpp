// Marker sets: which marker plays which role. The feature sets of the paper need a root
// (Withers), a heading marker (Sacrum), the head (one or more markers, averaged) and the
// four hooves. A marker set also names the up axis of its source data and, optionally,
// edges for drawing a stick figure. Built-in templates: horse-vhdc (7 markers), horse14
// (the paper's 14) and dog-mann (27 joints). Marker sets are stored as JSON:
//   {"name": "...", "up": "z", "markers": {"Withers": "root", "Head": "head", "Neck1": "", ...},
//    "edges": [["Withers", "Sacrum"], ...]}
// where the role "" (or "other") marks a marker without a feature role.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "quadmotion/motion.hpp"

namespace quadmotion {

enum class Role { kOther, kRoot, kHeading, kHead, kHoofLF, kHoofRF, kHoofLH, kHoofRH };

std::string role_name(Role r);        // "root", "heading", "head", "hoof_lf", ...; "" for kOther
Role parse_role(const std::string&);  // throws InvalidArgument on an unknown role

// The four hooves in the fixed order used by features and gait code.
inline constexpr std::array<Role, 4> kHoofRoles = {Role::kHoofLF, Role::kHoofRF, Role::kHoofLH,
                                                   Role::kHoofRH};

struct MarkerSet {
  std::string name;
  char up = 'z';                                      // up axis of the source data: 'x', 'y' or 'z'
  std::vector<std::pair<std::string, Role>> markers;  // in a canonical order
  std::vector<std::pair<std::string, std::string>> edges;

  // Names of the markers with role r.
  std::vector<std::string> with_role(Role r) const;
  std::string to_json() const;
  static MarkerSet from_json(const std::string& text, const std::string& source = "<json>");
  static MarkerSet load(const std::filesystem::path& path);
};

// Indices of the role markers inside one Motion.
struct RoleIndices {
  int root = -1;
  int heading = -1;
  std::vector<int> head;        // averaged
  std::array<int, 4> hooves{};  // LF, RF, LH, RH
  std::vector<int> all;         // every marker of the set present in the motion
};

// Built-in templates by name: "horse-vhdc", "horse14", "dog-mann".
const MarkerSet& builtin_markerset(const std::string& name);
std::vector<std::string> builtin_markerset_names();
// A built-in name or a JSON file path.
MarkerSet resolve_markerset(const std::string& name_or_path);
// The built-in template whose role markers all appear in `markers` (markers without a role
// may be absent), preferring the one that covers most of `markers`; nullopt if none fits.
// A Vicon "Subject:" prefix on the names is ignored.
std::optional<MarkerSet> detect_markerset(const std::vector<std::string>& markers);
// The marker set of a stored trial: `stored` (its marker-set column) when it names a built-in
// or a JSON file, else the built-in that detect_markerset() finds for `markers`. Throws
// InvalidArgument naming `trial` when neither works.
MarkerSet trial_markerset(const std::string& trial, const std::string& stored,
                          const std::vector<std::string>& markers);
// Role indices of `set` in `motion` (the motion's own marker order; names match exactly or
// after a "Subject:" prefix). Every marker of every role must be present; otherwise throws
// InvalidArgument naming every missing role and its markers.
RoleIndices resolve_roles(const MarkerSet& set, const Motion& motion);

}  // namespace quadmotion
