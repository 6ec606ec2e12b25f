// Import pipeline: name templates, metadata overrides, marker-set checks, gap filling on
// import and the one-transaction batch contract (library level; the CLI test covers the
// same on the command line).
#include "quadmotion/import.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "quadmotion/error.hpp"
#include "test_support.hpp"

namespace qm = quadmotion;
using qm::db::NameFields;

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const qm::Error& e) {
    return e.what();
  }
  return "";
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A 7-marker VHDC-like motion (names of the horse-vhdc set), 1 m/s along +X, 100 Hz.
qm::Motion vhdc_like(int64_t frames) {
  qm::Motion m(frames, {"Head", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"}, 100);
  const float base[7][3] = {{500, 0, 1500},  {-600, 0, 1300}, {-1400, 0, 1300}, {-500, 100, 0},
                            {-500, -100, 0}, {-1500, 100, 0}, {-1500, -100, 0}};
  for (int64_t f = 0; f < frames; ++f)
    for (int k = 0; k < 7; ++k)
      for (int a = 0; a < 3; ++a) m.at(f, k)[a] = base[k][a] + (a == 0 ? 10.0f * f : 0.0f);
  m.meta.name = "Horse9_M3_trot2_kinematics";
  return m;
}

}  // namespace

TEST(NameTemplate, VhdcAndDogNames) {
  NameFields f;
  ASSERT_TRUE(qm::db::match_name_template("{subject}_{session}_{label}{take}_kinematics",
                                          "Horse1_M1_walk1_kinematics", &f));
  EXPECT_EQ(f.subject, "Horse1");
  EXPECT_EQ(f.session, "M1");
  EXPECT_EQ(f.label, "walk");
  EXPECT_EQ(f.take, "1");
  ASSERT_TRUE(qm::db::match_name_template("dog_{label}{take}_joint_pos", "dog_walk00_joint_pos", &f));
  EXPECT_EQ(f.subject, "");
  EXPECT_EQ(f.label, "walk");
  EXPECT_EQ(f.take, "00");
  ASSERT_TRUE(qm::db::match_name_template("{subject}_{session}_{label}{take}_kinematics",
                                          "Horse12_M2_trot13_kinematics", &f));
  EXPECT_EQ(f.subject, "Horse12");
  EXPECT_EQ(f.take, "13");
  EXPECT_FALSE(qm::db::match_name_template("{subject}_{session}_{label}{take}_kinematics",
                                           "Horse1_M1_walk_kinematics", &f));
  EXPECT_FALSE(qm::db::match_name_template("dog_{label}{take}_joint_pos", "dog_walk00_joint_pos_x", &f));
  EXPECT_FALSE(qm::db::match_name_template("dog_{label}{take}_joint_pos", "cat_walk00_joint_pos", &f));
  EXPECT_TRUE(qm::db::match_name_template("plain", "plain", &f));
  EXPECT_THROW(qm::db::match_name_template("{subject", "x", &f), qm::InvalidArgument);
  EXPECT_NE(error_of([&] {
              qm::db::match_name_template("{horse}_x", "a_x", &f);
            }).find("unknown placeholder {horse}"),
            std::string::npos);
}

TEST(ImportOptions, Validation) {
  qm::db::ImportOptions o;
  std::string e;
  EXPECT_TRUE(o.IsValid(&e));
  o.max_gap_seconds = -1;
  EXPECT_FALSE(o.IsValid(&e));
  EXPECT_NE(e.find("max gap"), std::string::npos);
  o = {};
  o.resample_hz = -30;
  EXPECT_FALSE(o.IsValid(&e));
  o = {};
  o.meta_from_name = "{oops}";
  EXPECT_FALSE(o.IsValid(&e));
  EXPECT_NE(e.find("{oops}"), std::string::npos);
}

TEST(PrepareMotion, TemplateOverridesAndGapFill) {
  qm::Motion m = vhdc_like(100);
  // A 5-frame gap (0.05 s) in the Head marker: filled with the default 0.1 s limit.
  for (int64_t f = 40; f < 45; ++f)
    for (int a = 0; a < 3; ++a) m.at(f, 0)[a] = qm::kMissing;
  // A 30-frame gap (0.3 s) in HFL: left missing.
  for (int64_t f = 50; f < 80; ++f)
    for (int a = 0; a < 3; ++a) m.at(f, 3)[a] = qm::kMissing;
  qm::db::ImportOptions o;
  o.meta_from_name = "{subject}_{session}_{label}{take}_kinematics";
  o.take = "7";
  auto p = qm::db::prepare_motion(m, o, "mem.csv");
  EXPECT_EQ(p.motion.meta.subject, "Horse9");
  EXPECT_EQ(p.motion.meta.session, "M3");
  EXPECT_EQ(p.motion.meta.label, "trot");
  EXPECT_EQ(p.motion.meta.take, "7");  // override wins
  EXPECT_EQ(p.markerset.name, "horse-vhdc");
  EXPECT_EQ(p.summary.gaps_filled, 1);
  EXPECT_EQ(p.summary.gaps_left, 1);
  EXPECT_EQ(p.summary.samples_filled, 5);
  EXPECT_TRUE(p.motion.present(42, 0));
  EXPECT_NEAR(p.motion.at(42, 0)[0], 500 + 420, 1e-2);  // linear motion interpolates exactly
  EXPECT_FALSE(p.motion.present(60, 3));
  ASSERT_EQ(p.summary.warnings.size(), 1u);
  EXPECT_NE(p.summary.warnings[0].find("HFL"), std::string::npos);

  o.meta_from_name = "dog_{label}{take}_joint_pos";
  std::string e = error_of([&] { qm::db::prepare_motion(m, o, "mem.csv"); });
  EXPECT_NE(e.find("mem.csv"), std::string::npos) << e;
  EXPECT_NE(e.find("dog_{label}{take}_joint_pos"), std::string::npos) << e;
}

TEST(PrepareMotion, ResampleChangesRateAndFrames) {
  qm::db::ImportOptions o;
  o.resample_hz = 25;
  auto p = qm::db::prepare_motion(vhdc_like(400), o, "mem.csv");
  EXPECT_DOUBLE_EQ(p.motion.fps, 25);
  EXPECT_EQ(p.summary.source_fps, 100);
  EXPECT_EQ(p.motion.num_frames, 100);  // floor(399 * 25 / 100) + 1
  EXPECT_EQ(p.summary.frames, 100);
  EXPECT_NEAR(p.motion.at(50, 1)[0], -600 + 10 * 200, 1.0);  // frame 50 at 2 s = input frame 200
}

TEST(PrepareMotion, MissingRolesAreNamed) {
  qm::Motion m = vhdc_like(10);
  m.markers[3] = "LeftFront";  // no HFL any more
  qm::db::ImportOptions o;
  o.markerset = "horse-vhdc";
  std::string e = error_of([&] { qm::db::prepare_motion(m, o, "mem.csv"); });
  EXPECT_NE(e.find("mem.csv"), std::string::npos) << e;
  EXPECT_NE(e.find("hoof_lf"), std::string::npos) << e;
}

TEST(ImportFiles, BatchIsOneTransaction) {
  QM_SHARED_OR_SKIP(vhdc, "horse-vhdc");
  auto dir = qm::testing::temp_dir("import");
  auto file = dir / "i.qmdb";
  qm::Database db = qm::Database::create(file);
  qm::db::ImportOptions o;
  o.meta_from_name = "{subject}_{session}_{label}{take}_kinematics";
  auto sums = qm::db::import_files(
      db, {vhdc / "Horse1_M1_walk1_kinematics.csv", vhdc / "Horse1_M2_trot3_kinematics.csv"}, o);
  ASSERT_EQ(sums.size(), 2u);
  EXPECT_EQ(sums[0].trial, 1);
  EXPECT_EQ(sums[1].trial, 2);
  EXPECT_EQ(sums[1].frames, 1200);
  EXPECT_NEAR(sums[1].fps, 120, 1e-6);
  EXPECT_EQ(sums[1].meta.label, "trot");
  EXPECT_EQ(sums[1].meta.take, "3");
  EXPECT_EQ(sums[0].gaps_filled, 0);  // VHDC has no gaps

  // A truncated copy in the middle of the batch: the error names it, nothing lands.
  std::string text = slurp(vhdc / "Horse1_M1_walk2_kinematics.csv");
  const auto bad = dir / "Horse1_M1_walk2_kinematics.csv";
  std::ofstream(bad, std::ios::binary) << text.substr(0, text.size() / 2) << "1,2,x,y\n"
                                       << text.substr(text.size() / 2);
  const std::string before = slurp(file);
  size_t calls = 0;
  std::string e = error_of([&] {
    qm::db::import_files(
        db, {vhdc / "Horse1_M1_walk3_kinematics.csv", bad, vhdc / "Horse1_M2_walk3_kinematics.csv"}, o,
        [&](size_t, size_t, const qm::db::ImportSummary&) { ++calls; });
  });
  EXPECT_NE(e.find(bad.string()), std::string::npos) << e;
  EXPECT_EQ(calls, 1u);
  EXPECT_EQ(db.trials().size(), 2u);
  EXPECT_FALSE(db.find_trial("Horse1_M1_walk3_kinematics").has_value());
  EXPECT_EQ(slurp(file), before);
  std::filesystem::remove_all(dir);
}
