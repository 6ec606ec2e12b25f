// The CLI of the 2D side: reconstruct, recognize --input2d/--from-trial and
// eval recognition-2d, on a small synthetic database, and their bad-input messages.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace quadmotion {
namespace {

using testing::run_cli;

const std::filesystem::path& dir() {
  static const std::filesystem::path d = [] {
    const auto p = testing::temp_dir("reconstruction-cli");
    synth::SynthOptions o;
    o.horses = 2;
    o.trials = 1;
    o.seconds = 3.0;
    o.markerset = "horse-vhdc";
    synth::create_database(o, p / "small.qmdb", true, false);
    // A 2D CSV whose names match no keypoint map.
    std::ofstream f(p / "foo.csv");
    f << "Frame,foo_x,foo_y,bar_x,bar_y\n0,1,2,3,4\n1,1,2,3,4\n";
    // A 2D CSV in role names with one complete frame and one with two points.
    std::ofstream g(p / "roles.csv");
    g << "Frame,head_x,head_y,hoof_lf_x,hoof_lf_y,hoof_rf_x,hoof_rf_y,hoof_lh_x,hoof_lh_y,hoof_rh_x,hoof_rh_"
         "y\n"
      << "0,-900,300,-500,-950,-480,-960,600,-940,620,-950\n"
      << "1,-900,300,-500,-950,,,,,,\n";
    return p;
  }();
  return d;
}

std::string db() { return (dir() / "small.qmdb").string(); }

TEST(RecognizeCli, FromTrialJson) {
  const auto r = run_cli("recognize " + db() +
                         " --from-trial 1 --az 90 --el 0 --views-az 0:30:330 --views-el 0:30:60 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames"].size(), 90u);
  // Trial 1 is H1's walk; excluded itself, the other walk decides.
  EXPECT_GE(j["summary"]["walk"].get<double>(), 0.9) << j["summary"].dump();
}

TEST(RecognizeCli, Input2dFileRoles) {
  const auto r = run_cli("recognize " + db() + " --input2d " + (dir() / "roles.csv").string() +
                         " --views-az 0:30:330 --views-el 0:30:60 --method knn --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["frames"].size(), 2u);
  EXPECT_NE(j["frames"][0]["label"], "unknown");
  // Two of five points: not usable, so no votes of its own; the 1 s smoothing gives it the
  // label of its neighbour (docs/recognition2d.md).
  EXPECT_EQ(j["frames"][1]["valid"], false);
  EXPECT_EQ(j["frames"][1]["paths"], 0);
  EXPECT_EQ(j["frames"][1]["label"], j["frames"][0]["label"]);
  const auto frame = run_cli("recognize " + db() + " --input2d " + (dir() / "roles.csv").string() +
                             " --views-az 0:30:330 --views-el 0:30:60 --method knn --smooth 0 --json");
  ASSERT_EQ(frame.exit_code, 0) << frame.err;
  EXPECT_EQ(nlohmann::json::parse(frame.out)["frames"][1]["label"], "unknown");
}

TEST(RecognizeCli, Input2dWithoutAUsableFrameIsRefused) {
  const auto path = dir() / "two_points.csv";
  {
    std::ofstream f(path);
    f << "Frame,head_x,head_y,hoof_lf_x,hoof_lf_y,hoof_rf_x,hoof_rf_y,hoof_lh_x,hoof_lh_y,hoof_rh_x,hoof_rh_"
         "y\n"
      << "0,-900,300,-500,-950,,,,,,\n1,-900,300,,,-480,-960,,,,\n";
  }
  // The rate is given, so the refusal is the only line on stderr.
  const auto r = run_cli("recognize " + db() + " --input2d " + path.string() +
                         " --input-fps 30 --views-az 0:30:330 --views-el 0:30:60");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("two_points.csv': no usable frame"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;  // one line
}

TEST(ReconstructCli, BadInput) {
  const auto foo = run_cli("reconstruct " + db() + " --input2d " + (dir() / "foo.csv").string() + " -o " +
                           (dir() / "out.csv").string());
  EXPECT_EQ(foo.exit_code, 1);
  EXPECT_NE(foo.err.find("no keypoint name matches the map"), std::string::npos) << foo.err;
  EXPECT_NE(foo.err.find("foo"), std::string::npos) << foo.err;
  EXPECT_FALSE(std::filesystem::exists(dir() / "out.csv"));
  const auto grid = run_cli("reconstruct " + db() + " --from-trial 1 --views-az 10:10:0 -o " +
                            (dir() / "out.csv").string());
  EXPECT_EQ(grid.exit_code, 1);
  EXPECT_NE(grid.err.find("no views"), std::string::npos) << grid.err;
  const auto both = run_cli("reconstruct " + db() + " -o " + (dir() / "out.csv").string());
  EXPECT_EQ(both.exit_code, 1);
  EXPECT_NE(both.err.find("exactly one of --input2d FILE and --from-trial TRIAL"), std::string::npos)
      << both.err;
  const auto trial =
      run_cli("reconstruct " + db() + " --from-trial nosuch -o " + (dir() / "out.csv").string());
  EXPECT_EQ(trial.exit_code, 1);
  EXPECT_NE(trial.err.find("'nosuch' is not a trial"), std::string::npos) << trial.err;
  const auto ext = run_cli("reconstruct " + db() + " --from-trial 1 -o " + (dir() / "out.txt").string());
  EXPECT_EQ(ext.exit_code, 1);
  EXPECT_NE(ext.err.find(".csv, .trc or .c3d"), std::string::npos) << ext.err;
  const auto map = run_cli("reconstruct " + db() + " --input2d " + (dir() / "roles.csv").string() +
                           " --map nosuch.json -o " + (dir() / "out.csv").string());
  EXPECT_EQ(map.exit_code, 1);
  EXPECT_NE(map.err.find("neither a built-in"), std::string::npos) << map.err;
}

// The people's output of reconstruct: the table, the placement offset line, the CSV and the
// stick figure (SVG and PNG) with the trunk points drawn as the 2D input's body.
TEST(ReconstructCli, FromTrialTableCsvAndFigure) {
  const auto csv = dir() / "fig.csv", svg = dir() / "fig.svg";
  const auto r = run_cli("reconstruct " + db() + " --from-trial 1 --az 90 --el 10 --views-az 0:30:330 " +
                         "--views-el 0:30:60 -o " + csv.string() + " --figure " + svg.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("estimated view: azimuth"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("marker placement offset"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("head+hooves cm"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(csv));
  ASSERT_TRUE(std::filesystem::exists(svg));
  EXPECT_TRUE(std::filesystem::exists(dir() / "fig.png"));
  std::ifstream f(svg);
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("2D input"), std::string::npos);
  EXPECT_GT(text.size(), 2000u);
  // A person reads it: the colour legend, the frame numbers, the synthetic input's ground
  // truth, and the reconstruction seen from the side the input shows (azimuth 90: the left).
  for (const char* want :
       {"left limbs (near side)", "right limbs (off side)", "ground truth", "frame 0", "left (near) side"})
    EXPECT_NE(text.find(want), std::string::npos) << want;
  const auto svg270 = dir() / "fig270.svg";
  const auto r270 = run_cli("reconstruct " + db() + " --from-trial 1 --az 270 --el 10 --views-az 0:30:330 " +
                            "--views-el 0:30:60 -o " + csv.string() + " --figure " + svg270.string());
  ASSERT_EQ(r270.exit_code, 0) << r270.err;
  std::ifstream f270(svg270);
  const std::string text270((std::istreambuf_iterator<char>(f270)), std::istreambuf_iterator<char>());
  EXPECT_NE(text270.find("right (off) side"), std::string::npos);
  EXPECT_EQ(text270.find("left (near) side"), std::string::npos);
  // The five points only: no offset, and the CLI says why.
  const auto five = run_cli("reconstruct " + db() + " --from-trial 1 --az 90 --el 10 --views-az 0:30:330 " +
                            "--views-el 0:30:60 --no-trunk -o " + csv.string());
  ASSERT_EQ(five.exit_code, 0) << five.err;
  EXPECT_EQ(five.out.find("marker placement offset"), std::string::npos) << five.out;
}

TEST(EvalRecognition2dCli, TablesJsonAndBadSplit) {
  const auto out = dir() / "r2d";
  const auto r = run_cli("eval recognition-2d " + db() +
                         " --views-az 90 --views-el 0 --index-az 0:30:330 --index-el 0:30:60 --k 32 --out " +
                         out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("Recognition from 2D (trial split, 1 input views, 360 query frames)"),
            std::string::npos)
      << r.out;
  std::ifstream f(out / "recognition2d.json");
  const auto j = nlohmann::json::parse(f);
  EXPECT_EQ(j["query_frames"], 360);
  EXPECT_EQ(j["entries"], 4 * 90 * 36);
  const auto bad = run_cli("eval recognition-2d " + db() + " --split horse");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("--split: expected trial, session or subject"), std::string::npos) << bad.err;
  const auto grid = run_cli("eval recognition-2d " + db() + " --views-az 0:0:10");
  EXPECT_EQ(grid.exit_code, 1);
  EXPECT_NE(grid.err.find("step must be > 0"), std::string::npos) << grid.err;
}

}  // namespace
}  // namespace quadmotion
