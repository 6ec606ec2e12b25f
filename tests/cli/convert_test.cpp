// The CLI of conversion and formats: `convert`, `info` on analog channels, events, force
// platforms and analog-only C3D, `db import` and `check` of a human C3D (marker set "other"),
// `cycles --c3d` events read back, messages that name existing options, output folders.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "quadmotion/io.hpp"
#include "test_support.hpp"

namespace quadmotion {
namespace {

namespace fs = std::filesystem;
using quadmotion::testing::run_cli;
using quadmotion::testing::temp_dir;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

TEST(ConvertCli, OpenSimC3dToTrcSaysWhatTrcCannotHold) {
  QM_SHARED_OR_SKIP(file, "c3d/opensim/walking2.c3d");
  const auto dir = temp_dir("cli-convert");
  auto r = run_cli("convert " + q(file) + " " + q(dir / "w.trc") + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["output_format"], "trc");
  EXPECT_GT(j["frames"].get<int>(), 0);
  ASSERT_GE(j["dropped"].size(), 2u);
  // The TRC header names the final file, not a temporary one.
  std::ifstream f(dir / "w.trc");
  std::string first;
  std::getline(f, first);
  EXPECT_EQ(first, "PathFileType\t4\t(X/Y/Z)\tw.trc");
  // Human C3D files convert too.
  QM_SHARED_OR_SKIP(human,
                    "c3d/c3d-org/sample_00/Vicon Motion Systems/pyCGM2 lower limb CGM24 Walking01.c3d");
  r = run_cli("convert " + q(human) + " " + q(dir / "h.c3d"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("-> "), std::string::npos);
}

TEST(ConvertCli, InfoDescribesAnalogChannelsPlatformsAndAnAnalogOnlyFile) {
  QM_SHARED_OR_SKIP(file, "c3d/opensim/walking2.c3d");
  auto r = run_cli("info " + q(file) + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_GT(j["analog"]["channels"].size(), 0u);
  EXPECT_EQ(j["force_platforms"].size(), 2u);
  r = run_cli("info " + q(file));
  EXPECT_NE(r.out.find("force platforms (2):"), std::string::npos) << r.out;
  QM_SHARED_OR_SKIP(emg, "c3d/btk-edge-cases/1123x01EMG.c3d");
  r = run_cli("info " + q(emg) + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["markers"].empty());
  EXPECT_GT(j["analog"]["channels"].size(), 0u);
  EXPECT_GT(j["analog"]["samples"].get<int64_t>(), 0);
}

TEST(ConvertCli, HumanC3dImportsWithMarkerSetOtherAndChecks) {
  QM_SHARED_OR_SKIP(file, "c3d/opensim/walking2.c3d");
  const auto dir = temp_dir("cli-other");
  const auto db = dir / "h.qmdb";
  ASSERT_EQ(run_cli("db create " + q(db)).exit_code, 0);
  auto r = run_cli("db import " + q(db) + " " + q(file));
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  r = run_cli("db list " + q(db) + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_cli("check " + q(file) + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("gaps and spikes only"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 1u);
  r = run_cli("check " + q(db));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Cycles need roles and say so.
  r = run_cli("cycles " + q(db) + " --no-store");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("roles"), std::string::npos) << r.err;
}

TEST(ConvertCli, CyclesWritesHoofEventsThatReadBack) {
  QM_SHARED_OR_SKIP(file, "horse-vhdc/Horse1_M1_walk1_kinematics.csv");
  const auto dir = temp_dir("cli-events");
  const auto db = dir / "v.qmdb";
  ASSERT_EQ(run_cli("db create " + q(db)).exit_code, 0);
  ASSERT_EQ(run_cli("db import " + q(db) + " " + q(file)).exit_code, 0);
  auto r = run_cli("cycles " + q(db) + " --no-store --json --c3d " + q(dir / "ev"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const Motion m = io::read_c3d(dir / "ev" / "Horse1_M1_walk1_kinematics.c3d");
  // One Foot Strike per detected strike of each hoof, contexts by side.
  size_t strikes = 0, offs = 0, left_strikes = 0;
  for (const auto& e : m.events) {
    strikes += e.label == "Foot Strike";
    offs += e.label == "Foot Off";
    left_strikes += e.label == "Foot Strike" && e.context == "Left";
    EXPECT_TRUE(e.context == "Left" || e.context == "Right") << e.context;
  }
  size_t expected = 0, expected_left = 0;
  for (const auto& h : j["trials"][0]["hooves"]) {
    expected += h["strikes"].size();
    if (h["hoof"] == "lf" || h["hoof"] == "lh") expected_left += h["strikes"].size();
  }
  EXPECT_GT(expected, 8u);  // 10 s of walk: several strides per hoof
  EXPECT_EQ(strikes, expected);
  EXPECT_EQ(left_strikes, expected_left);
  EXPECT_GT(offs, 0u);
  // The first lf strike's time is its frame (first frame 1) over the rate.
  const int64_t lf0 = j["trials"][0]["hooves"][0]["strikes"][0].get<int64_t>();
  bool found = false;
  for (const auto& e : m.events)
    found |= e.description == "hoof lf" && e.label == "Foot Strike" && m.frame_of(e.time_s) == lf0;
  EXPECT_TRUE(found);
  r = run_cli("info " + q(dir / "ev" / "Horse1_M1_walk1_kinematics.c3d"));
  EXPECT_NE(r.out.find("Foot Strike"), std::string::npos);
}

TEST(ConvertCli, MessagesNameOptionsThatExist) {
  auto r = run_cli("foo");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown command 'foo'"), std::string::npos) << r.err;
  QM_SHARED_OR_SKIP(bvh, "human-cmu-bvh/131_01.bvh");
  r = run_cli("info " + q(bvh));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("pass --unit mm|cm|m"), std::string::npos) << r.out;
  r = run_cli("info " + q(bvh) + " --unit cm --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json info = nlohmann::json::parse(r.out);  // a range-for over a temporary's member dangles
  for (const auto& w : info["warnings"])
    EXPECT_EQ(w.get<std::string>().find("unit not given"), std::string::npos);
  QM_SHARED_OR_SKIP(dlc, "horse-dlc/CollectedData_lyphardcross.csv");
  const auto dir = temp_dir("cli-msg");
  ASSERT_EQ(run_cli("db create " + q(dir / "d.qmdb")).exit_code, 0);
  QM_SHARED_OR_SKIP(vhdc, "horse-vhdc/Horse1_M1_walk1_kinematics.csv");
  ASSERT_EQ(run_cli("db import " + q(dir / "d.qmdb") + " " + q(vhdc) + " --label walk").exit_code, 0);
  r = run_cli("recognize " + q(dir / "d.qmdb") + " --input " + q(dlc));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("--input2d"), std::string::npos) << r.err;
}

TEST(ConvertCli, OutputFoldersAreMadeHereOrNamed) {
  QM_SHARED_OR_SKIP(file, "horse-vhdc/Horse1_M1_walk1_kinematics.csv");
  const auto dir = temp_dir("cli-out");
  // A folder under the current directory is created.
  auto r = run_cli("convert " + q(file) + " " + q(fs::relative(dir / "new" / "w.trc")));
  if (fs::relative(dir).string().rfind("..", 0) == 0) {
    // the temp folder is not under the current directory: the folder is named instead
    EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
  } else {
    EXPECT_EQ(r.exit_code, 0) << r.err;
  }
  r = run_cli("convert " + q(file) + " /nonexistent-quadmotion/w.trc");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("the folder /nonexistent-quadmotion does not exist"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("tmp"), std::string::npos) << r.err;
  // db export reports the folder, not a temporary file name.
  ASSERT_EQ(run_cli("db create " + q(dir / "v.qmdb")).exit_code, 0);
  ASSERT_EQ(run_cli("db import " + q(dir / "v.qmdb") + " " + q(file)).exit_code, 0);
  r = run_cli("db export " + q(dir / "v.qmdb") +
              " Horse1_M1_walk1_kinematics -o /nonexistent-quadmotion/w.csv");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("/nonexistent-quadmotion does not exist"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("tmp"), std::string::npos) << r.err;
  r = run_cli("db export " + q(dir / "v.qmdb") + " Horse1_M1_walk1_kinematics -o " + q(dir / "x.trc"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream f(dir / "x.trc");
  std::string first;
  std::getline(f, first);
  EXPECT_EQ(first, "PathFileType\t4\t(X/Y/Z)\tx.trc");
}

}  // namespace
}  // namespace quadmotion
