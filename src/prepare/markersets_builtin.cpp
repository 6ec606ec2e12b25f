// The built-in marker sets: one function per template and the table every user consults
// (builtin_markerset, detect_markerset, resolve_markerset, the synthetic generator's marker
// names and stick figures). docs/extending.md says how to add one.
#include <vector>

#include "prepare_internal.hpp"
#include "quadmotion/markerset.hpp"

namespace quadmotion::prepare::detail {

namespace {

MarkerSet make_horse_vhdc() {
  MarkerSet s;
  s.name = "horse-vhdc";
  s.up = 'z';
  s.markers = {{"Head", Role::kHead},  {"Withers", Role::kRoot}, {"Sacrum", Role::kHeading},
               {"HFL", Role::kHoofLF}, {"HFR", Role::kHoofRF},   {"HHL", Role::kHoofLH},
               {"HHR", Role::kHoofRH}};
  s.edges = {{"Head", "Withers"}, {"Withers", "Sacrum"}, {"Withers", "HFL"},
             {"Withers", "HFR"},  {"Sacrum", "HHL"},     {"Sacrum", "HHR"}};
  return s;
}

MarkerSet make_horse14() {
  MarkerSet s;
  s.name = "horse14";
  s.up = 'z';
  s.markers = {{"HeadL", Role::kHead},     {"HeadR", Role::kHead},  {"Neck1", Role::kOther},
               {"Neck2", Role::kOther},    {"Neck3", Role::kOther}, {"Neck4", Role::kOther},
               {"Neck5", Role::kOther},    {"Neck6", Role::kOther}, {"Withers", Role::kRoot},
               {"Sacrum", Role::kHeading}, {"HFL", Role::kHoofLF},  {"HFR", Role::kHoofRF},
               {"HHL", Role::kHoofLH},     {"HHR", Role::kHoofRH}};
  // Neck1 is nearest the head, Neck6 nearest the withers.
  s.edges = {{"HeadL", "HeadR"},   {"HeadL", "Neck1"},    {"HeadR", "Neck1"}, {"Neck1", "Neck2"},
             {"Neck2", "Neck3"},   {"Neck3", "Neck4"},    {"Neck4", "Neck5"}, {"Neck5", "Neck6"},
             {"Neck6", "Withers"}, {"Withers", "Sacrum"}, {"Withers", "HFL"}, {"Withers", "HFR"},
             {"Sacrum", "HHL"},    {"Sacrum", "HHR"}};
  return s;
}

MarkerSet make_dog_mann() {
  MarkerSet s;
  s.name = "dog-mann";
  s.up = 'z';  // the readers turn the file's Y up into Z up
  // Joint order of the MANN joint-position files (BVH traversal order with end sites).
  // Root is Neck: its position is the front end of the Spine1 bone, beside the shoulder
  // attachments, i.e. the withers; it moves with the thorax, not with the head (see
  // docs/markersets.md).
  s.markers = {{"Hips", Role::kHeading},        {"Spine", Role::kOther},
               {"Spine1", Role::kOther},        {"Neck", Role::kRoot},
               {"Head", Role::kHead},           {"HeadSite", Role::kOther},
               {"LeftShoulder", Role::kOther},  {"LeftArm", Role::kOther},
               {"LeftForeArm", Role::kOther},   {"LeftHand", Role::kOther},
               {"LeftHandSite", Role::kHoofLF}, {"RightShoulder", Role::kOther},
               {"RightArm", Role::kOther},      {"RightForeArm", Role::kOther},
               {"RightHand", Role::kOther},     {"RightHandSite", Role::kHoofRF},
               {"LeftUpLeg", Role::kOther},     {"LeftLeg", Role::kOther},
               {"LeftFoot", Role::kOther},      {"LeftFootSite", Role::kHoofLH},
               {"RightUpLeg", Role::kOther},    {"RightLeg", Role::kOther},
               {"RightFoot", Role::kOther},     {"RightFootSite", Role::kHoofRH},
               {"Tail", Role::kOther},          {"Tail1", Role::kOther},
               {"Tail1Site", Role::kOther}};
  // Parent -> child along the BVH hierarchy (the shoulders hang from Spine1).
  s.edges = {{"Hips", "Spine"},
             {"Spine", "Spine1"},
             {"Spine1", "Neck"},
             {"Neck", "Head"},
             {"Head", "HeadSite"},
             {"Spine1", "LeftShoulder"},
             {"LeftShoulder", "LeftArm"},
             {"LeftArm", "LeftForeArm"},
             {"LeftForeArm", "LeftHand"},
             {"LeftHand", "LeftHandSite"},
             {"Spine1", "RightShoulder"},
             {"RightShoulder", "RightArm"},
             {"RightArm", "RightForeArm"},
             {"RightForeArm", "RightHand"},
             {"RightHand", "RightHandSite"},
             {"Hips", "LeftUpLeg"},
             {"LeftUpLeg", "LeftLeg"},
             {"LeftLeg", "LeftFoot"},
             {"LeftFoot", "LeftFootSite"},
             {"Hips", "RightUpLeg"},
             {"RightUpLeg", "RightLeg"},
             {"RightLeg", "RightFoot"},
             {"RightFoot", "RightFootSite"},
             {"Hips", "Tail"},
             {"Tail", "Tail1"},
             {"Tail1", "Tail1Site"}};
  return s;
}

}  // namespace

const std::vector<MarkerSet>& builtin_markersets() {
  // The order is the detection's tie order and the order names are listed in.
  static const std::vector<MarkerSet> sets = {make_horse_vhdc(), make_horse14(), make_dog_mann()};
  return sets;
}

}  // namespace quadmotion::prepare::detail
