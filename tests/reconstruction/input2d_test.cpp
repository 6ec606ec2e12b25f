// 2D input: synthetic projections (noise, dropped points, truth), keypoint maps (JSON and
// built-ins), DeepLabCut tracks mapped to the five points, and the centred F_2D10 rows.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace quadmotion::reconstruction {
namespace {

Motion walk() {
  synth::SynthOptions o;
  o.horses = 1;
  o.trials = 1;
  o.seconds = 4.0;
  o.markerset = "horse-vhdc";
  return synth::generate_trial(o, 0, synth::Gait::kWalk, 1).motion;
}

TEST(SyntheticInput, ProjectsTheNormalisedPointsWithTruth) {
  const Motion m = walk();
  const MarkerSet& set = builtin_markerset("horse-vhdc");
  SyntheticInputOptions o;
  o.view = {90, 10};
  const Input2D in = synthetic_input(m, set, o);
  EXPECT_EQ(in.frames, 120);  // 4 s at 120 Hz resampled to 30 Hz: floor(479 / 4) + 1
  EXPECT_DOUBLE_EQ(in.fps, 30.0);
  EXPECT_EQ(in.units, "mm");
  ASSERT_TRUE(in.true_view.has_value());
  EXPECT_EQ(in.true_view->azimuth, 90);
  EXPECT_EQ(in.truth_markers.size(), 7u);
  EXPECT_EQ(in.truth.size(), 120u * 7 * 3);
  EXPECT_NE(in.source.find("az 90 el 10"), std::string::npos) << in.source;
  // Not centred: frame 10's points are the plain projections of the truth's head and hooves.
  const int head = 0;  // horse-vhdc: Head, Withers, Sacrum, HFL, HFR, HHL, HHR
  const float* t = in.truth.data() + 10 * 21;
  const auto p = project_point({t[head * 3], t[head * 3 + 1], t[head * 3 + 2]}, o.view);
  EXPECT_NEAR(in.frame(10)[0], p[0], 1e-2);
  EXPECT_NEAR(in.frame(10)[1], p[1], 1e-2);
  const auto lf = project_point({t[9], t[10], t[11]}, o.view);
  EXPECT_NEAR(in.frame(10)[2], lf[0], 1e-2);
  // Side view from the left: the head is to the image's left of the hind hooves.
  EXPECT_LT(in.frame(10)[0], in.frame(10)[6]);
  EXPECT_TRUE(in.warnings.empty());
  // Trunk points: the root (Withers) at the origin of the normalised frame, the heading
  // (Sacrum) projected like any marker.
  ASSERT_EQ(in.trunk.size(), 120u * kDimTrunk);
  EXPECT_NEAR(in.trunk_frame(10)[0], 0.0, 1e-3);
  EXPECT_NEAR(in.trunk_frame(10)[1], 0.0, 1e-3);
  const auto sacrum = project_point({t[6], t[7], t[8]}, o.view);
  EXPECT_NEAR(in.trunk_frame(10)[2], sacrum[0], 1e-2);
  EXPECT_NEAR(in.trunk_frame(10)[3], sacrum[1], 1e-2);
  // The five points do not depend on whether the trunk is projected (its own random stream).
  o.trunk = false;
  o.noise_mm = 3;
  const Input2D five = synthetic_input(m, set, o);
  EXPECT_TRUE(five.trunk.empty());
  EXPECT_EQ(five.trunk_frame(0), nullptr);
  o.trunk = true;
  const Input2D seven = synthetic_input(m, set, o);
  EXPECT_EQ(five.points, seven.points);
}

TEST(SyntheticInput, NoiseAndDropRate) {
  const Motion m = walk();
  const MarkerSet& set = builtin_markerset("horse-vhdc");
  SyntheticInputOptions o;
  o.view = {60, 0};
  const Input2D clean = synthetic_input(m, set, o);
  o.noise_mm = 5.0;
  o.seed = 7;
  const Input2D noisy = synthetic_input(m, set, o);
  double s2 = 0;
  for (size_t i = 0; i < clean.points.size(); ++i) s2 += std::pow(noisy.points[i] - clean.points[i], 2);
  const double sd = std::sqrt(s2 / static_cast<double>(clean.points.size()));
  EXPECT_NEAR(sd, 5.0, 0.5);  // 1200 samples: the standard error of sd is about 0.1 mm
  o.noise_mm = 0;
  o.drop_rate = 0.3;
  const Input2D dropped = synthetic_input(m, set, o);
  int64_t missing = 0;
  for (size_t i = 0; i < dropped.points.size(); i += 2) missing += std::isnan(dropped.points[i]) ? 1 : 0;
  EXPECT_NEAR(static_cast<double>(missing) / 600.0, 0.3, 0.06);
  // The same seed gives the same input.
  const Input2D again = synthetic_input(m, set, o);
  for (size_t i = 0; i < dropped.points.size(); ++i)
    EXPECT_TRUE(dropped.points[i] == again.points[i] ||
                (std::isnan(dropped.points[i]) && std::isnan(again.points[i])));
  o.drop_rate = 1.0;
  EXPECT_THROW(synthetic_input(m, set, o), InvalidArgument);
  o.drop_rate = 0;
  o.view.elevation = 95;
  EXPECT_THROW(synthetic_input(m, set, o), InvalidArgument);
}

TEST(Features2D, CentredAndInvalidWhenAPointIsMissing) {
  Input2D in;
  in.frames = 2;
  in.points = {100, 50, 300, -200, 320,           -210,          -400, -190, -380, -205,  //
               100, 50, 300, -200, std::nanf(""), std::nanf(""), -400, -190, -380, -205};
  const auto fm = features_2d(in, 2.0);
  ASSERT_EQ(fm.frames, 2);
  EXPECT_EQ(fm.dim(), 10);
  EXPECT_EQ(fm.valid[0], 1);
  EXPECT_EQ(fm.valid[1], 0);
  EXPECT_EQ(fm.num_valid(), 1);
  // Centroid (-12, -151); times the scale 2.
  EXPECT_NEAR(fm.row(0)[0], (100 + 12) * 2.0, 1e-3);
  EXPECT_NEAR(fm.row(0)[1], (50 + 151) * 2.0, 1e-3);
  double sx = 0;
  for (int p = 0; p < 5; ++p) sx += fm.row(0)[p * 2];
  EXPECT_NEAR(sx, 0, 1e-3);
  EXPECT_TRUE(std::isnan(fm.row(1)[0]));
  EXPECT_THROW(features_2d(in, 0.0), InvalidArgument);
  in.frames = 3;
  EXPECT_THROW(features_2d(in), InvalidArgument);
}

TEST(KeypointMap, JsonKeepsPriorityOrder) {
  const auto m = KeypointMap::from_json(
      R"({"name": "mine", "roles": {"poll": "head", "nose": "head", "tail": "", "w": "root", "lf": "hoof_lf"}})");
  EXPECT_EQ(m.name, "mine");
  ASSERT_EQ(m.keypoints.size(), 4u);  // "tail" has no role
  EXPECT_EQ(m.keypoints[0].first, "poll");
  EXPECT_EQ(m.keypoints[1].first, "nose");
  EXPECT_EQ(m.keypoints[2].second, Role::kRoot);
  EXPECT_EQ(m.keypoints[3].second, Role::kHoofLF);
  auto where = [](const std::string& text) {
    try {
      KeypointMap::from_json(text, "map.json");
    } catch (const FormatError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(where("{").find("invalid JSON"), std::string::npos);
  EXPECT_NE(where("[]").find("expected an object"), std::string::npos);
  EXPECT_NE(where(R"({"name": "x"})").find("/roles"), std::string::npos);
  EXPECT_NE(where(R"({"roles": {"nose": "snout"}})").find("\"snout\""), std::string::npos);
  EXPECT_NE(where(R"({"roles": {"nose": 3}})").find("/roles/nose"), std::string::npos);
  EXPECT_NE(where(R"({"roles": {"tail": ""}})").find("no keypoint has a role"), std::string::npos);
}

TEST(KeypointMap, BuiltIns) {
  const auto dlc = resolve_keypoint_map("horse-dlc");
  EXPECT_EQ(dlc.name, "horse-dlc");
  ASSERT_GE(dlc.keypoints.size(), 8u);
  EXPECT_EQ(dlc.keypoints[0].first, "nose");  // nose first, poll as the fallback head
  EXPECT_EQ(dlc.keypoints[1].first, "poll");
  const auto roles = resolve_keypoint_map("roles");
  ASSERT_EQ(roles.keypoints.size(), 7u);
  EXPECT_EQ(roles.keypoints[0].first, "head");
  EXPECT_EQ(roles.keypoints[6].first, "hoof_rh");
  EXPECT_EQ(roles.keypoints[6].second, Role::kHoofRH);
  try {
    resolve_keypoint_map("no-such-map");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("neither a built-in"), std::string::npos);
  }
}

Track2D tiny_track() {
  Track2D t(3, {"head", "hoof_lf", "hoof_rf", "hoof_lh", "hoof_rh", "root"}, 25.0);
  for (int64_t f = 0; f < 3; ++f)
    for (int p = 0; p < 6; ++p) {
      t.at(f, p)[0] = 100.0f * p + f;
      t.at(f, p)[1] = 10.0f * p;
    }
  // Frame 1 loses three hooves: 2 of 5 points.
  for (int p = 2; p <= 4; ++p) t.at(1, p)[0] = t.at(1, p)[1] = std::nanf("");
  return t;
}

TEST(InputFromTrack, OrthographicPixelsAndTooFewPoints) {
  CameraModel cam;
  cam.pixels_per_mm = 2.0;
  const Input2D in = input_from_track(tiny_track(), resolve_keypoint_map("roles"), cam);
  ASSERT_EQ(in.frames, 3);
  EXPECT_DOUBLE_EQ(in.fps, 25.0);
  // Pixels / 2, y flipped to point up.
  EXPECT_FLOAT_EQ(in.frame(0)[2], 50.0f);
  EXPECT_FLOAT_EQ(in.frame(0)[3], -5.0f);
  EXPECT_FLOAT_EQ(in.frame(2)[8], (400.0f + 2) / 2);
  for (int d = 0; d < 10; ++d) EXPECT_TRUE(std::isnan(in.frame(1)[d]));
  ASSERT_EQ(in.warnings.size(), 1u);
  EXPECT_EQ(in.warnings[0], "frame 1: 2 of 5 points, not reconstructed");
}

TEST(InputFromTrack, PinholeNormalises) {
  CameraModel cam;
  cam.kind = CameraModel::Kind::kPinhole;
  cam.intrinsics.fx = 1000;
  cam.intrinsics.fy = 500;
  cam.intrinsics.cx = 100;
  cam.intrinsics.cy = 20;
  const Input2D in = input_from_track(tiny_track(), resolve_keypoint_map("roles"), cam);
  EXPECT_EQ(in.units, "normalised");
  // hoof_lf at (100, 10) px: x = 0, y = -(10 - 20) / 500.
  EXPECT_NEAR(in.frame(0)[2], 0.0, 1e-7);
  EXPECT_NEAR(in.frame(0)[3], 0.02, 1e-7);
  cam.intrinsics.fx = 0;
  EXPECT_THROW(input_from_track(tiny_track(), resolve_keypoint_map("roles"), cam), InvalidArgument);
}

TEST(InputFromTrack, NamesMatchingNothing) {
  try {
    input_from_track(tiny_track(), resolve_keypoint_map("horse-dlc"), CameraModel{});
    FAIL();
  } catch (const InvalidArgument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("no keypoint name matches the map 'horse-dlc'"), std::string::npos) << m;
    EXPECT_NE(m.find("hoof_lf"), std::string::npos) << m;      // the file's names
    EXPECT_NE(m.find("LF_hoof_tip"), std::string::npos) << m;  // the map's names
  }
}

TEST(InputFromTrack, HorseDlcLabels) {
  QM_SHARED_OR_SKIP(file, "horse-dlc/CollectedData_lyphardcross.csv");
  const Track2D track = io::read_track2d(file);
  ASSERT_EQ(track.num_frames, 301);
  const Input2D in = input_from_track(track, resolve_keypoint_map("horse-dlc"), CameraModel{});
  ASSERT_EQ(in.frames, 301);
  int64_t points = 0, complete = 0, valid = 0;
  for (int64_t f = 0; f < in.frames; ++f) {
    int n = 0;
    for (int k = 0; k < 5; ++k) n += std::isnan(in.frame(f)[k * 2]) ? 0 : 1;
    points += n;
    complete += n == 5 ? 1 : 0;
    valid += n >= 3 ? 1 : 0;
  }
  // Counted from the CSV: nose in all 301 images, hoof tips LF 197, RF 186, LH 180, RH 199;
  // 153 images have all five points, 54 three or four, 94 fewer than three (left out).
  EXPECT_EQ(complete, 153);
  EXPECT_EQ(valid, 207);
  // 1063 points in all, less those of the 76 one-point and 18 two-point images.
  EXPECT_EQ(points, 1063 - 76 - 2 * 18);
  EXPECT_EQ(features_2d(in).num_valid(), 153);
  // 20 per-frame warnings and one summary line for the 94 frames, plus "no frame rate".
  ASSERT_EQ(in.warnings.size(), 22u);
  EXPECT_NE(in.warnings.back().find("94 in all"), std::string::npos) << in.warnings.back();
  // First image: nose at (2748.2, 730.5) px, y flipped.
  EXPECT_NEAR(in.frame(0)[0], 2748.227, 1e-2);
  EXPECT_NEAR(in.frame(0)[1], -730.515, 1e-2);
  // Trunk points: withers (root) and croup (heading) are labelled in all 301 images; they are
  // kept in the 207 frames that are reconstructed. First image: withers (1958.30, 509.34) px,
  // croup (1403.91, 503.59) px.
  ASSERT_EQ(in.trunk.size(), 301u * kDimTrunk);
  int64_t trunk = 0;
  for (int64_t f = 0; f < in.frames; ++f) {
    const bool five = !std::isnan(in.frame(f)[0]);
    const bool both = !std::isnan(in.trunk_frame(f)[0]) && !std::isnan(in.trunk_frame(f)[2]);
    EXPECT_EQ(five, both) << "frame " << f;
    trunk += both ? 1 : 0;
  }
  EXPECT_EQ(trunk, 207);
  EXPECT_NEAR(in.trunk_frame(0)[0], 1958.2998, 1e-2);
  EXPECT_NEAR(in.trunk_frame(0)[1], -509.3351, 1e-2);
  EXPECT_NEAR(in.trunk_frame(0)[2], 1403.9146, 1e-2);
  EXPECT_NEAR(in.trunk_frame(0)[3], -503.5901, 1e-2);
}

}  // namespace
}  // namespace quadmotion::reconstruction
