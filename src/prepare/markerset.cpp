// Marker sets: role names, the JSON format, template detection and resolving roles to marker
// indices of one Motion. The built-in templates are the table in markersets_builtin.cpp.
#include "quadmotion/markerset.hpp"

#include <algorithm>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "prepare_internal.hpp"
#include "quadmotion/error.hpp"
#include "util/json_parse.hpp"

namespace quadmotion {

namespace {

using Json = nlohmann::ordered_json;

constexpr std::array<std::pair<Role, const char*>, 8> kRoleNames = {{{Role::kOther, ""},
                                                                     {Role::kRoot, "root"},
                                                                     {Role::kHeading, "heading"},
                                                                     {Role::kHead, "head"},
                                                                     {Role::kHoofLF, "hoof_lf"},
                                                                     {Role::kHoofRF, "hoof_rf"},
                                                                     {Role::kHoofLH, "hoof_lh"},
                                                                     {Role::kHoofRH, "hoof_rh"}}};

// The roles a marker set must fill for the feature sets: every one of them needs at least one
// marker (head may have several, the others exactly one).
constexpr std::array<Role, 7> kRequiredRoles = {Role::kRoot,   Role::kHeading, Role::kHead,  Role::kHoofLF,
                                                Role::kHoofRF, Role::kHoofLH,  Role::kHoofRH};

std::string join(const std::vector<std::string>& items, const std::string& sep) {
  std::string s;
  for (size_t i = 0; i < items.size(); ++i) s += (i ? sep : "") + items[i];
  return s;
}

std::string quoted_list(const std::vector<std::string>& items) {
  std::vector<std::string> q;
  for (const auto& i : items) q.push_back("\"" + i + "\"");
  return join(q, ", ");
}

bool name_present(const std::set<std::string>& names, const std::set<std::string>& suffixes,
                  const std::string& name) {
  return names.count(name) > 0 || suffixes.count(name) > 0;
}

}  // namespace

namespace prepare::detail {
int find_marker(const Motion& motion, const std::string& name) {
  int exact = motion.marker_index(name);
  if (exact >= 0) return exact;
  for (int i = 0; i < motion.num_markers(); ++i) {
    const std::string& m = motion.markers[static_cast<size_t>(i)];
    auto colon = m.rfind(':');
    if (colon != std::string::npos && m.compare(colon + 1, std::string::npos, name) == 0) return i;
  }
  return -1;
}
}  // namespace prepare::detail

using prepare::detail::find_marker;

std::string role_name(Role r) {
  for (const auto& [role, name] : kRoleNames)
    if (role == r) return name;
  return "";
}

Role parse_role(const std::string& text) {
  if (text.empty() || text == "other") return Role::kOther;
  for (const auto& [role, name] : kRoleNames)
    if (text == name) return role;
  throw InvalidArgument(
      "unknown marker role \"" + text +
      "\" (expected root, heading, head, hoof_lf, hoof_rf, hoof_lh, hoof_rh, other or \"\")");
}

std::vector<std::string> MarkerSet::with_role(Role r) const {
  std::vector<std::string> out;
  for (const auto& [marker, role] : markers)
    if (role == r) out.push_back(marker);
  return out;
}

std::string MarkerSet::to_json() const {
  Json j;
  j["name"] = name;
  j["up"] = std::string(1, up);
  Json m = Json::object();
  for (const auto& [marker, role] : markers) m[marker] = role_name(role);
  j["markers"] = m;
  Json e = Json::array();
  for (const auto& [a, b] : edges) e.push_back({a, b});
  j["edges"] = e;
  return j.dump(2);
}

MarkerSet MarkerSet::from_json(const std::string& text, const std::string& source) {
  Json j = util::parse_json<Json>(text, source, "invalid JSON");
  if (!j.is_object())
    throw FormatError(source, "/", std::string("expected an object, found ") + j.type_name());
  MarkerSet s;
  if (j.contains("name")) {
    if (!j["name"].is_string())
      throw FormatError(source, "/name", std::string("expected a string, found ") + j["name"].type_name());
    s.name = j["name"].get<std::string>();
  } else {
    s.name = std::filesystem::path(source).stem().string();
  }
  if (j.contains("up")) {
    const auto& u = j["up"];
    std::string v = u.is_string() ? u.get<std::string>() : "";
    if (v.size() == 1) v[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(v[0])));
    if (v != "x" && v != "y" && v != "z")
      throw FormatError(source, "/up", "expected \"x\", \"y\" or \"z\", found " + u.dump());
    s.up = v[0];
  }
  if (!j.contains("markers"))
    throw FormatError(source, "/markers", "missing (expected an object name -> role)");
  const auto& m = j["markers"];
  if (!m.is_object() || m.empty())
    throw FormatError(source, "/markers",
                      "expected a non-empty object marker name -> role, found " + m.dump());
  std::map<Role, std::string> single;  // roles that allow one marker only
  for (const auto& [marker, role_json] : m.items()) {
    const std::string place = "/markers/" + marker;
    if (marker.empty()) throw FormatError(source, place, "empty marker name");
    if (!role_json.is_string())
      throw FormatError(source, place, std::string("expected a role name, found ") + role_json.type_name());
    Role role;
    try {
      role = parse_role(role_json.get<std::string>());
    } catch (const InvalidArgument&) {
      throw FormatError(source, place,
                        "expected one of root, heading, head, hoof_lf, hoof_rf, hoof_lh, hoof_rh, other, "
                        "\"\", found " +
                            role_json.dump());
    }
    if (role != Role::kOther && role != Role::kHead) {
      auto [it, fresh] = single.emplace(role, marker);
      if (!fresh)
        throw FormatError(source, place,
                          "role " + role_name(role) + " is already given to marker " + it->second);
    }
    s.markers.emplace_back(marker, role);
  }
  if (j.contains("edges")) {
    const auto& e = j["edges"];
    if (!e.is_array())
      throw FormatError(source, "/edges", std::string("expected an array, found ") + e.type_name());
    for (size_t i = 0; i < e.size(); ++i) {
      const std::string place = "/edges/" + std::to_string(i);
      const auto& pair = e[i];
      if (!pair.is_array() || pair.size() != 2 || !pair[0].is_string() || !pair[1].is_string())
        throw FormatError(source, place, "expected [\"markerA\", \"markerB\"], found " + pair.dump());
      for (int k = 0; k < 2; ++k) {
        const auto name = pair[static_cast<size_t>(k)].get<std::string>();
        if (!m.contains(name))
          throw FormatError(source, place + "/" + std::to_string(k),
                            "expected a marker listed in /markers, found \"" + name + "\"");
      }
      s.edges.emplace_back(pair[0].get<std::string>(), pair[1].get<std::string>());
    }
  }
  return s;
}

MarkerSet MarkerSet::load(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FormatError(path.string(), "", "cannot open the marker set file");
  std::stringstream ss;
  ss << in.rdbuf();
  return from_json(ss.str(), path.string());
}

const MarkerSet& builtin_markerset(const std::string& name) {
  for (const auto& s : prepare::detail::builtin_markersets())
    if (s.name == name) return s;
  throw InvalidArgument("unknown built-in marker set \"" + name +
                        "\" (built-in: " + join(builtin_markerset_names(), ", ") + ")");
}

std::vector<std::string> builtin_markerset_names() {
  std::vector<std::string> names;
  for (const auto& s : prepare::detail::builtin_markersets()) names.push_back(s.name);
  return names;
}

MarkerSet resolve_markerset(const std::string& name_or_path) {
  for (const auto& s : prepare::detail::builtin_markersets())
    if (s.name == name_or_path) return s;
  std::error_code ec;
  if (std::filesystem::is_regular_file(name_or_path, ec)) return MarkerSet::load(name_or_path);
  throw InvalidArgument("marker set \"" + name_or_path + "\" is neither a built-in (" +
                        join(builtin_markerset_names(), ", ") + ") nor a JSON file");
}

MarkerSet trial_markerset(const std::string& trial, const std::string& stored,
                          const std::vector<std::string>& markers) {
  // "other": markers without roles (db::other_markerset), stored by an import that found no set.
  if (stored == "other" && !detect_markerset(markers))
    throw InvalidArgument("quadmotion: trial '" + trial +
                          "' was stored with marker set 'other' (markers without roles): the quadruped "
                          "features need root, heading, head and hoof roles; give --markerset NAME|FILE "
                          "or remove the trial (db rm)");
  std::optional<MarkerSet> found;
  try {
    found = resolve_markerset(stored);
  } catch (const Error&) {
    found = detect_markerset(markers);
  }
  if (!found)
    throw InvalidArgument("quadmotion: trial '" + trial + "': marker set '" + stored +
                          "' is unknown and no built-in marker set fits its markers");
  return *found;
}

std::optional<MarkerSet> detect_markerset(const std::vector<std::string>& markers) {
  std::set<std::string> names(markers.begin(), markers.end()), suffixes;
  for (const auto& m : markers) {
    auto colon = m.rfind(':');
    if (colon != std::string::npos) suffixes.insert(m.substr(colon + 1));
  }
  const MarkerSet* best = nullptr;
  size_t best_covered = 0;
  double best_fraction = 0.0;
  for (const auto& s : prepare::detail::builtin_markersets()) {
    bool roles_ok = true;
    size_t covered = 0;
    for (const auto& [name, role] : s.markers) {
      bool present = name_present(names, suffixes, name);
      if (present) ++covered;
      if (!present && role != Role::kOther) roles_ok = false;
    }
    if (!roles_ok) continue;
    // Most covered markers first; on a tie the template with fewer markers it lacks.
    double fraction = static_cast<double>(covered) / static_cast<double>(s.markers.size());
    if (!best || covered > best_covered || (covered == best_covered && fraction > best_fraction)) {
      best = &s;
      best_covered = covered;
      best_fraction = fraction;
    }
  }
  if (!best) return std::nullopt;
  return *best;
}

RoleIndices resolve_roles(const MarkerSet& set, const Motion& motion) {
  RoleIndices r;
  std::vector<std::string> problems;
  for (Role role : kRequiredRoles) {
    auto names = set.with_role(role);
    if (names.empty()) {
      problems.push_back(role_name(role) + " (no marker of the set has this role)");
      continue;
    }
    std::vector<std::string> missing;
    for (const auto& n : names) {
      int idx = find_marker(motion, n);
      if (idx < 0) {
        missing.push_back(n);
        continue;
      }
      switch (role) {
        case Role::kRoot:
          r.root = idx;
          break;
        case Role::kHeading:
          r.heading = idx;
          break;
        case Role::kHead:
          r.head.push_back(idx);
          break;
        case Role::kHoofLF:
          r.hooves[0] = idx;
          break;
        case Role::kHoofRF:
          r.hooves[1] = idx;
          break;
        case Role::kHoofLH:
          r.hooves[2] = idx;
          break;
        case Role::kHoofRH:
          r.hooves[3] = idx;
          break;
        case Role::kOther:
          break;
      }
    }
    if (!missing.empty()) problems.push_back(role_name(role) + " (" + join(missing, ", ") + ")");
  }
  if (!problems.empty()) {
    std::string what = "marker set " + set.name;
    if (!motion.meta.name.empty()) what += ", motion " + motion.meta.name;
    throw InvalidArgument(what + ": missing markers for roles " + join(problems, ", ") + " (motion has " +
                          quoted_list(motion.markers) + ")");
  }
  for (const auto& [name, role] : set.markers) {
    int idx = find_marker(motion, name);
    if (idx >= 0) r.all.push_back(idx);
  }
  return r;
}

}  // namespace quadmotion
