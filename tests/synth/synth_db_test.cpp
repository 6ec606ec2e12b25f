// Streaming synthetic databases into SQLite and the `quadmotion synth` command.
#include <gtest/gtest.h>

#include <filesystem>

#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace qs = quadmotion::synth;
using quadmotion::testing::run_cli;

TEST(SynthDatabase, StreamsTrialsWithAnnotations) {
  auto dir = quadmotion::testing::temp_dir("synth-db");
  qs::SynthOptions o;
  o.horses = 2;
  o.trials = 2;
  o.seconds = 2;
  o.gaits = {qs::Gait::kWalk, qs::Gait::kCanter};
  auto sum = qs::create_database(o, dir / "a.qmdb", false, false);
  EXPECT_EQ(sum.trials, 8);
  EXPECT_EQ(sum.frames, 8 * 240);
  auto db = quadmotion::Database::open(dir / "a.qmdb", true);
  auto trials = db.trials();
  ASSERT_EQ(trials.size(), 8u);
  EXPECT_EQ(db.total_frames(), 8 * 240);
  EXPECT_EQ(trials[0].name, "H1_walk_1");
  EXPECT_EQ(trials[0].subject, "H1");
  EXPECT_EQ(trials[0].label, "walk");
  EXPECT_EQ(trials[0].markerset, "horse14");
  // The stored motion is the generated one, byte for byte.
  auto direct = qs::generate_trial(o, 1, qs::Gait::kCanter, 2);
  auto found = db.find_trial("H2_canter_2");
  ASSERT_TRUE(found.has_value());
  auto loaded = db.load(found->id);
  ASSERT_EQ(loaded.xyz.size(), direct.motion.xyz.size());
  EXPECT_EQ(loaded.xyz, direct.motion.xyz);
  auto ann = db.annotations(found->id);
  EXPECT_EQ(ann.size(), direct.annotations.size());
  EXPECT_EQ(db.annotations(found->id, "class").at(0).label, "canter");
  EXPECT_EQ(db.meta("synth.seed").value_or(""), "1");
  // Never overwrite without permission.
  EXPECT_THROW(qs::create_database(o, dir / "a.qmdb", false, false), quadmotion::DatabaseError);
  EXPECT_NO_THROW(qs::create_database(o, dir / "a.qmdb", true, false));
  std::filesystem::remove_all(dir);
}

TEST(SynthCli, CreatesDatabaseAndRefusesBadOptions) {
  auto dir = quadmotion::testing::temp_dir("synth-cli");
  const std::string db = (dir / "x.qmdb").string();
  auto r =
      run_cli("synth -o " + db + " --horses 2 --gaits walk,tölt --trials 1 --seconds 1 --fps 60 --seed 3");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("frames/s"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(db));
  auto again = run_cli("synth -o " + db + " --horses 1 --seconds 1");
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.err.find("--force"), std::string::npos) << again.err;
  for (const char* bad : {"--gaits amble", "--seconds -1", "--fps 0", "--horses 0", "--markerset dog",
                          "--gaps 2", "--noise-mm -1"}) {
    auto b = run_cli("synth -o " + (dir / "bad.qmdb").string() + " " + bad);
    EXPECT_NE(b.exit_code, 0) << bad;
    EXPECT_FALSE(b.err.empty()) << bad;
    EXPECT_EQ(b.err.find('\n'), b.err.size() - 1) << "one line: " << b.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "bad.qmdb")) << bad;
  }
  std::filesystem::remove_all(dir);
}
