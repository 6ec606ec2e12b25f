#include "quadmotion/markerset.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <set>

#include "prepare_test_support.hpp"
#include "quadmotion/error.hpp"

namespace quadmotion {
namespace {

std::string error_of(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

std::vector<std::string> names_of(const MarkerSet& s) {
  std::vector<std::string> v;
  for (const auto& [n, r] : s.markers) v.push_back(n);
  return v;
}

TEST(Roles, NamesRoundTrip) {
  for (Role r : {Role::kRoot, Role::kHeading, Role::kHead, Role::kHoofLF, Role::kHoofRF, Role::kHoofLH,
                 Role::kHoofRH, Role::kOther})
    EXPECT_EQ(parse_role(role_name(r)), r) << role_name(r);
  EXPECT_EQ(role_name(Role::kHoofLH), "hoof_lh");
  EXPECT_EQ(role_name(Role::kOther), "");
  EXPECT_EQ(parse_role("other"), Role::kOther);
  EXPECT_THROW(parse_role("tail"), InvalidArgument);
}

TEST(Builtins, HorseVhdc) {
  const MarkerSet& s = builtin_markerset("horse-vhdc");
  EXPECT_EQ(names_of(s), (std::vector<std::string>{"Head", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"}));
  EXPECT_EQ(s.with_role(Role::kRoot), std::vector<std::string>{"Withers"});
  EXPECT_EQ(s.with_role(Role::kHeading), std::vector<std::string>{"Sacrum"});
  EXPECT_EQ(s.with_role(Role::kHead), std::vector<std::string>{"Head"});
  EXPECT_EQ(s.with_role(Role::kHoofLF), std::vector<std::string>{"HFL"});
  EXPECT_EQ(s.with_role(Role::kHoofRF), std::vector<std::string>{"HFR"});
  EXPECT_EQ(s.with_role(Role::kHoofLH), std::vector<std::string>{"HHL"});
  EXPECT_EQ(s.with_role(Role::kHoofRH), std::vector<std::string>{"HHR"});
  EXPECT_EQ(s.up, 'z');
  EXPECT_EQ(s.edges.size(), 6u);
}

TEST(Builtins, Horse14) {
  const MarkerSet& s = builtin_markerset("horse14");
  EXPECT_EQ(names_of(s),
            (std::vector<std::string>{"HeadL", "HeadR", "Neck1", "Neck2", "Neck3", "Neck4", "Neck5", "Neck6",
                                      "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"}));
  EXPECT_EQ(s.with_role(Role::kHead), (std::vector<std::string>{"HeadL", "HeadR"}));
  EXPECT_EQ(s.with_role(Role::kOther).size(), 6u);
  EXPECT_EQ(s.with_role(Role::kRoot), std::vector<std::string>{"Withers"});
  // The chain head - Neck1 - ... - Neck6 - Withers is in the edges.
  auto has = [&](const std::string& a, const std::string& b) {
    return std::find(s.edges.begin(), s.edges.end(), std::make_pair(a, b)) != s.edges.end();
  };
  EXPECT_TRUE(has("HeadL", "Neck1"));
  EXPECT_TRUE(has("Neck6", "Withers"));
  EXPECT_TRUE(has("Withers", "Sacrum"));
  EXPECT_TRUE(has("Sacrum", "HHR"));
}

TEST(Builtins, DogMann) {
  const MarkerSet& s = builtin_markerset("dog-mann");
  const std::vector<std::string> expected = {
      "Hips",         "Spine",        "Spine1",      "Neck",          "Head",         "HeadSite",
      "LeftShoulder", "LeftArm",      "LeftForeArm", "LeftHand",      "LeftHandSite", "RightShoulder",
      "RightArm",     "RightForeArm", "RightHand",   "RightHandSite", "LeftUpLeg",    "LeftLeg",
      "LeftFoot",     "LeftFootSite", "RightUpLeg",  "RightLeg",      "RightFoot",    "RightFootSite",
      "Tail",         "Tail1",        "Tail1Site"};
  EXPECT_EQ(names_of(s), expected);
  EXPECT_EQ(s.with_role(Role::kRoot), std::vector<std::string>{"Neck"});
  EXPECT_EQ(s.with_role(Role::kHeading), std::vector<std::string>{"Hips"});
  EXPECT_EQ(s.with_role(Role::kHead), std::vector<std::string>{"Head"});
  EXPECT_EQ(s.with_role(Role::kHoofLF), std::vector<std::string>{"LeftHandSite"});
  EXPECT_EQ(s.with_role(Role::kHoofRH), std::vector<std::string>{"RightFootSite"});
  // The hierarchy is a tree over the 27 joints: 26 parent-child edges, every joint reached.
  EXPECT_EQ(s.edges.size(), 26u);
  std::set<std::string> children;
  for (const auto& [a, b] : s.edges) children.insert(b);
  EXPECT_EQ(children.size(), 26u);
  EXPECT_EQ(children.count("Hips"), 0u);
}

TEST(Builtins, NamesAndUnknown) {
  EXPECT_EQ(builtin_markerset_names(), (std::vector<std::string>{"horse-vhdc", "horse14", "dog-mann"}));
  const std::string msg = error_of([] { builtin_markerset("cat"); });
  EXPECT_NE(msg.find("\"cat\""), std::string::npos) << msg;
  EXPECT_NE(msg.find("horse-vhdc, horse14, dog-mann"), std::string::npos) << msg;
  // Every edge of every template joins two of its markers.
  for (const auto& name : builtin_markerset_names()) {
    const auto& s = builtin_markerset(name);
    auto names = names_of(s);
    for (const auto& [a, b] : s.edges) {
      EXPECT_NE(std::find(names.begin(), names.end(), a), names.end()) << name << " " << a;
      EXPECT_NE(std::find(names.begin(), names.end(), b), names.end()) << name << " " << b;
    }
  }
}

TEST(Json, RoundTripOfEveryTemplate) {
  for (const auto& name : builtin_markerset_names()) {
    const auto& s = builtin_markerset(name);
    MarkerSet back = MarkerSet::from_json(s.to_json(), name);
    EXPECT_EQ(back.name, s.name);
    EXPECT_EQ(back.up, s.up);
    EXPECT_EQ(back.markers, s.markers) << name;  // order kept
    EXPECT_EQ(back.edges, s.edges);
  }
}

TEST(Json, ParsesTheDocumentedFormat) {
  auto s = MarkerSet::from_json(R"({"name": "mine", "up": "Y",
      "markers": {"W": "root", "S": "heading", "H1": "head", "H2": "head", "N": "", "T": "other",
                  "a": "hoof_lf", "b": "hoof_rf", "c": "hoof_lh", "d": "hoof_rh"},
      "edges": [["W", "S"], ["H1", "W"]]})");
  EXPECT_EQ(s.name, "mine");
  EXPECT_EQ(s.up, 'y');
  ASSERT_EQ(s.markers.size(), 10u);
  EXPECT_EQ(s.markers[0], std::make_pair(std::string("W"), Role::kRoot));
  EXPECT_EQ(s.markers[4].second, Role::kOther);
  EXPECT_EQ(s.markers[5].second, Role::kOther);
  EXPECT_EQ(s.with_role(Role::kHead), (std::vector<std::string>{"H1", "H2"}));
  EXPECT_EQ(s.edges.size(), 2u);
}

TEST(Json, ErrorsNameSourceAndPath) {
  auto err = [](const std::string& text) { return error_of([&] { MarkerSet::from_json(text, "my.json"); }); };
  EXPECT_EQ(
      err(R"({"markers": {"HFL": "hoof"}})"),
      "quadmotion: my.json: /markers/HFL: expected one of root, heading, head, hoof_lf, hoof_rf, hoof_lh, "
      "hoof_rh, other, \"\", found \"hoof\"");
  EXPECT_EQ(err(R"({"markers": {"A": "root"}, "edges": [["A", "A"], ["B", "A"]]})"),
            "quadmotion: my.json: /edges/1/0: expected a marker listed in /markers, found \"B\"");
  EXPECT_EQ(err(R"({"markers": {"A": "root"}, "up": "w"})"),
            "quadmotion: my.json: /up: expected \"x\", \"y\" or \"z\", found \"w\"");
  EXPECT_EQ(err(R"({"markers": {"A": "root", "B": "root"}})"),
            "quadmotion: my.json: /markers/B: role root is already given to marker A");
  EXPECT_EQ(err(R"({"markers": {"A": 3}})"),
            "quadmotion: my.json: /markers/A: expected a role name, found number");
  EXPECT_EQ(err(R"({"name": "x"})"),
            "quadmotion: my.json: /markers: missing (expected an object name -> role)");
  EXPECT_EQ(err("[1, 2]"), "quadmotion: my.json: /: expected an object, found array");
  EXPECT_EQ(err("{\"markers\": {\"A\": \"root\"},"), "quadmotion: my.json: byte 27: invalid JSON");
  // A number beyond double is nlohmann's out_of_range, not parse_error (found by fuzz_markerset_json).
  EXPECT_EQ(err(R"({"name": 3E333333333, "markers": {"A": "root"}})"),
            "quadmotion: my.json: invalid JSON: a number out of range");
  EXPECT_EQ(err(R"({"markers": {"A": "root"}, "edges": [["A"]]})"),
            "quadmotion: my.json: /edges/0: expected [\"markerA\", \"markerB\"], found [\"A\"]");
}

TEST(Json, LoadAndResolve) {
  auto dir = testing::temp_dir("markerset");
  auto path = dir / "set.json";
  {
    std::ofstream out(path);
    out << builtin_markerset("horse14").to_json();
  }
  EXPECT_EQ(MarkerSet::load(path).markers, builtin_markerset("horse14").markers);
  EXPECT_EQ(resolve_markerset(path.string()).name, "horse14");
  EXPECT_EQ(resolve_markerset("dog-mann").markers.size(), 27u);
  const std::string msg = error_of([] { resolve_markerset("no-such-set"); });
  EXPECT_NE(msg.find("no-such-set"), std::string::npos);
  EXPECT_NE(msg.find("neither a built-in"), std::string::npos) << msg;
  const std::string bad = error_of([&] { MarkerSet::load(dir / "missing.json"); });
  EXPECT_NE(bad.find("missing.json"), std::string::npos) << bad;
  std::filesystem::remove_all(dir);
}

TEST(Detect, PicksTheTemplateFromNames) {
  auto name_of = [](const std::vector<std::string>& names) {
    auto s = detect_markerset(names);
    return s ? s->name : std::string("none");
  };
  EXPECT_EQ(name_of({"Head", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"}), "horse-vhdc");
  EXPECT_EQ(name_of({"HHR", "Sacrum", "HFL", "Extra", "HFR", "HHL", "Head", "Withers"}), "horse-vhdc");
  EXPECT_EQ(name_of(names_of(builtin_markerset("horse14"))), "horse14");
  // A neck marker (no role) may be missing; a role marker may not.
  EXPECT_EQ(name_of({"HeadL", "HeadR", "Neck1", "Neck2", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"}),
            "horse14");
  EXPECT_EQ(name_of({"HeadL", "Neck1", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"}), "none");
  EXPECT_EQ(name_of(names_of(builtin_markerset("dog-mann"))), "dog-mann");
  EXPECT_EQ(name_of({"Head", "Withers", "Sacrum", "HFR", "HHL", "HHR"}), "none");
  // Vicon prefixes the subject name.
  EXPECT_EQ(name_of({"Horse1:Head", "Horse1:Withers", "Horse1:Sacrum", "Horse1:HFL", "Horse1:HFR",
                     "Horse1:HHL", "Horse1:HHR"}),
            "horse-vhdc");
  // Both horse templates fit: the one covering more markers wins.
  EXPECT_EQ(name_of({"Head", "HeadL", "HeadR", "Neck1", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"}),
            "horse14");
  EXPECT_EQ(name_of({}), "none");
}

TEST(Resolve, IndicesInTheMotionsOwnOrder) {
  Motion m(2, {"HHR", "Sacrum", "HFL", "Extra", "HFR", "HHL", "Head", "Withers"}, 60.0);
  auto r = resolve_roles(builtin_markerset("horse-vhdc"), m);
  EXPECT_EQ(r.root, 7);
  EXPECT_EQ(r.heading, 1);
  EXPECT_EQ(r.head, std::vector<int>{6});
  EXPECT_EQ(r.hooves, (std::array<int, 4>{2, 4, 5, 0}));
  EXPECT_EQ(r.all, (std::vector<int>{6, 7, 1, 2, 4, 5, 0}));

  Motion h(1, names_of(builtin_markerset("horse14")), 120.0);
  auto rh = resolve_roles(builtin_markerset("horse14"), h);
  EXPECT_EQ(rh.head, (std::vector<int>{0, 1}));
  EXPECT_EQ(rh.root, 8);
  EXPECT_EQ(rh.all.size(), 14u);
}

TEST(Resolve, ErrorNamesEveryMissingRoleAndMarker) {
  Motion m(2, {"Head", "Withers", "HFR", "HHL", "HHR"}, 60.0);
  EXPECT_EQ(error_of([&] { resolve_roles(builtin_markerset("horse-vhdc"), m); }),
            "quadmotion: marker set horse-vhdc: missing markers for roles heading (Sacrum), hoof_lf (HFL) "
            "(motion has \"Head\", \"Withers\", \"HFR\", \"HHL\", \"HHR\")");
  Motion h(1, {"HeadL", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"}, 120.0);
  h.meta.name = "t1";
  const std::string msg = error_of([&] { resolve_roles(builtin_markerset("horse14"), h); });
  EXPECT_EQ(
      msg.rfind("quadmotion: marker set horse14, motion t1: missing markers for roles head (HeadR) (", 0), 0u)
      << msg;
  MarkerSet partial =
      MarkerSet::from_json(R"({"name": "p", "markers": {"Head": "head", "Withers": "root"}})");
  const std::string p = error_of([&] { resolve_roles(partial, m); });
  EXPECT_NE(p.find("heading (no marker of the set has this role)"), std::string::npos) << p;
  EXPECT_NE(p.find("hoof_rh (no marker of the set has this role)"), std::string::npos) << p;
}

TEST(RealData, VhdcHeaderDetectsHorseVhdc) {
  QM_SHARED_OR_SKIP(path, testing::vhdc_rel("Horse1_M2_walk1"));
  Motion m = testing::read_vhdc(path);
  auto s = detect_markerset(m.markers);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->name, "horse-vhdc");
  auto r = resolve_roles(*s, m);
  EXPECT_EQ(m.markers[static_cast<size_t>(r.root)], "Withers");
  EXPECT_EQ(m.markers[static_cast<size_t>(r.hooves[3])], "HHR");
}

}  // namespace
}  // namespace quadmotion
