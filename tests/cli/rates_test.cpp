// Frame rates on the command line: --input-fps for 2D files (recognize, reconstruct, info) and
// 3D files without a rate (db import), the tracker's sidecar, the stream's Time column against
// --stream-fps, and `search motion` on a database whose trials have several rates (VHDC).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "quadmotion/database.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace quadmotion {
namespace {

using testing::run_cli;

// Two horses x walk, trot x 2 trials x 4 s at 120 Hz, VHDC markers.
const std::filesystem::path& small_db() {
  static const std::filesystem::path path = [] {
    auto dir = testing::temp_dir("rates-cli");
    synth::SynthOptions o;
    o.horses = 2;
    o.trials = 2;
    o.seconds = 4.0;
    o.markerset = "horse-vhdc";
    synth::create_database(o, dir / "small.qmdb", true, false);
    return dir / "small.qmdb";
  }();
  return path;
}

std::filesystem::path dir() {
  static const auto d = testing::temp_dir("rates-cli-files");
  return d;
}

// A DeepLabCut-like file: trial H1_walk_1 seen from its left side (x -> u, z -> -v), every
// fourth frame (30 Hz of the 120 Hz trial), parts named by role, no sidecar.
std::filesystem::path dlc_file() {
  static const std::filesystem::path path = [] {
    const Database db = Database::open(small_db(), true);
    const Motion m = db.load(db.find_trial("H1_walk_1")->id);
    const std::vector<std::pair<std::string, std::string>> parts = {
        {"head", "Head"},   {"root", "Withers"}, {"heading", "Sacrum"}, {"hoof_lf", "HFL"},
        {"hoof_rf", "HFR"}, {"hoof_lh", "HHL"},  {"hoof_rh", "HHR"}};
    std::vector<std::string> names;
    for (const auto& p : parts) names.push_back(p.first);
    const int64_t frames = m.num_frames / 4;
    Track2D t(frames, names, 0.0);
    for (int64_t f = 0; f < frames; ++f)
      for (size_t p = 0; p < parts.size(); ++p) {
        const float* x = m.at(f * 4, m.marker_index(parts[p].second));
        t.at(f, static_cast<int>(p))[0] = 0.5f * x[0] + 900;
        t.at(f, static_cast<int>(p))[1] = 1000 - 0.5f * x[2];
      }
    const auto out = dir() / "walk_side.csv";
    io::write_dlc_csv(t, out);
    return out;
  }();
  return path;
}

nlohmann::json recognize_2d(const std::string& file, const std::string& extra, std::string* err = nullptr) {
  const auto r = run_cli("recognize " + small_db().string() + " --input2d " + file +
                         " --views-az 0:30:330 --views-el 0 --k 32 --json " + extra);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  if (err) *err = r.err;
  return r.exit_code == 0 ? nlohmann::json::parse(r.out) : nlohmann::json{};
}

// The same 30 fps track said to be 15 fps (an option or a sidecar) is resampled to the 30 Hz
// index: twice the feature frames; without any rate, 30 is assumed with a warning.
TEST(RatesCli, Recognize2dTakesTheInputRate) {
  const std::string file = dlc_file().string();
  const int64_t n = 120;  // 4 s at 30 Hz
  std::string err;
  const auto unknown = recognize_2d(file, "", &err);
  ASSERT_EQ(unknown["frames"].size(), static_cast<size_t>(n));
  EXPECT_NE(err.find("the file states no frame rate"), std::string::npos) << err;
  EXPECT_NE(err.find("30 fps assumed, set it with --input-fps"), std::string::npos) << err;
  const auto at30 = recognize_2d(file, "--input-fps 30", &err);
  EXPECT_EQ(at30["frames"].size(), static_cast<size_t>(n));
  EXPECT_EQ(err.find("assumed"), std::string::npos) << err;
  const auto at15 = recognize_2d(file, "--input-fps 15", &err);
  EXPECT_EQ(at15["frames"].size(), static_cast<size_t>(2 * n - 1));  // floor(119 * 30 / 15) + 1
  // Played at half speed the walk is slower than every database walk; at its true rate it is walk.
  EXPECT_GT(at30["summary"]["walk"].get<double>(), 0.8) << at30["summary"].dump();
  EXPECT_NE(at15["summary"].dump(), at30["summary"].dump());
  // A sidecar saying 15 fps gives the same as --input-fps 15; the option wins over it.
  const auto side_csv = dir() / "walk_side15.csv";
  std::filesystem::copy_file(file, side_csv, std::filesystem::copy_options::overwrite_existing);
  io::write_track_sidecar({.fps = 15}, side_csv);
  const auto side = recognize_2d(side_csv.string(), "", &err);
  EXPECT_EQ(side["frames"].size(), static_cast<size_t>(2 * n - 1));
  EXPECT_EQ(side["summary"], at15["summary"]);
  const auto over = recognize_2d(side_csv.string(), "--input-fps 30", &err);
  EXPECT_EQ(over["frames"].size(), static_cast<size_t>(n));
  EXPECT_NE(err.find("gives 15 fps, the given rate is 30 fps; the given rate (--input-fps) wins"),
            std::string::npos)
      << err;
  const auto bad = run_cli("recognize " + small_db().string() + " --input2d " + file + " --input-fps -3");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--input-fps must be > 0"), std::string::npos) << bad.err;
}

TEST(RatesCli, ReconstructAndInfoReportTheRate) {
  const std::string file = dlc_file().string();
  const auto r = run_cli("reconstruct " + small_db().string() + " --input2d " + file +
                         " --views-az 0:30:330 --views-el 0 --k 16 --input-fps 15 --json -o " +
                         (dir() / "rec.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["input"]["fps"], 15.0);
  auto i = run_cli("info " + file + " --json");
  ASSERT_EQ(i.exit_code, 0) << i.err;
  EXPECT_EQ(nlohmann::json::parse(i.out)["fps"], 0.0);
  i = run_cli("info " + file);
  EXPECT_NE(i.out.find("unknown (set it with --input-fps)"), std::string::npos) << i.out;
  i = run_cli("info " + file + " --input-fps 15 --json");
  ASSERT_EQ(i.exit_code, 0) << i.err;
  const auto j = nlohmann::json::parse(i.out);
  EXPECT_EQ(j["fps"], 15.0);
  EXPECT_NEAR(j["duration_s"].get<double>(), 120 / 15.0, 1e-9);
}

TEST(RatesCli, DbImportTakesInputFpsForAFileWithoutARate) {
  const auto csv = dir() / "no_time.csv";
  {
    std::ofstream f(csv);
    const char* names[] = {"Head", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"};
    for (int k = 0; k < 7; ++k)
      f << (k ? "," : "") << names[k] << "X," << names[k] << "Y," << names[k] << "Z";
    f << "\n";
    const double xz[7][2] = {{600, 1600}, {0, 1500},   {-1000, 1450}, {300, 20},
                             {300, 20},   {-1000, 20}, {-1000, 20}};
    for (int i = 0; i < 50; ++i)
      for (int k = 0; k < 7; ++k)
        f << (k ? "," : "") << xz[k][0] + i << "," << (k % 2 ? 150 : -150) << "," << xz[k][1]
          << (k == 6 ? "\n" : "");
  }
  const auto db = dir() / "import.qmdb";
  ASSERT_EQ(run_cli("db create " + db.string() + " --force").exit_code, 0);
  auto r = run_cli("db import " + db.string() + " " + csv.string() + " --markerset horse-vhdc");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("pass --input-fps"), std::string::npos) << r.err;
  r = run_cli("db import " + db.string() + " " + csv.string() + " --input-fps 50 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_cli("db list " + db.string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)[0]["fps"], 50.0);
}

// A reader's rate warning names the file once (the import printed it twice before).
TEST(RatesCli, DbImportNamesTheFileOnceInAReadersWarning) {
  QM_SHARED_OR_SKIP(clip, "dog-mann/joints/dog_walk00_joint_pos.txt");
  const auto db = dir() / "dog.qmdb";
  ASSERT_EQ(run_cli("db create " + db.string() + " --force").exit_code, 0);
  const auto r = run_cli("db import " + db.string() + " " + clip.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string all = r.out + r.err;
  const std::string line = "warning: " + clip.string() + ": dog joint text carries no frame rate";
  EXPECT_NE(all.find(line), std::string::npos) << all;
  EXPECT_EQ(all.find(clip.string() + ": " + clip.string()), std::string::npos) << all;
}

// A 3D marker CSV without a Time column: refused without a rate, resampled from the given one.
TEST(RatesCli, RecognizeInputTakesInputFpsForA3dFileWithoutARate) {
  const Database db = Database::open(small_db(), true);
  const Motion m = db.load(db.find_trial("H1_walk_1")->id);  // 480 frames at 120 Hz
  const auto csv = dir() / "walk_no_time.csv";
  {
    std::ofstream f(csv);
    for (int k = 0; k < m.num_markers(); ++k)
      f << (k ? "," : "") << m.markers[static_cast<size_t>(k)] << "X," << m.markers[static_cast<size_t>(k)]
        << "Y," << m.markers[static_cast<size_t>(k)] << "Z";
    f << "\n";
    for (int64_t fr = 0; fr < m.num_frames; ++fr)
      for (int c = 0; c < m.num_markers() * 3; ++c)
        f << (c ? "," : "") << m.xyz[static_cast<size_t>(fr * m.num_markers() * 3 + c)]
          << (c + 1 == m.num_markers() * 3 ? "\n" : "");
  }
  const std::string cmd = "recognize " + small_db().string() + " --input " + csv.string() + " --k 32 --json";
  auto r = run_cli(cmd);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("pass --input-fps"), std::string::npos) << r.err;
  r = run_cli(cmd + " --input-fps 120");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["frames"].size(), 120u);  // 4 s at 30 Hz
  r = run_cli(cmd + " --input-fps 60");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["frames"].size(), 240u);  // the same frames as 8 s
}

// The tracker keeps the video's rate and image size in TRACKS.csv.json, which readers take.
TEST(RatesCli, TrackWritesASidecarThatReadersTake) {
  const auto v = dir() / "walk.mp4";
  auto r = run_cli("track --render " + v.string() + " --seconds 1 --size 320x180 --fps 25");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto truth = io::read_track_sidecar(dir() / "walk.truth2d.csv");
  ASSERT_TRUE(truth.has_value());
  EXPECT_DOUBLE_EQ(truth->fps, 25.0);
  EXPECT_EQ(truth->width, 320);
  const auto csv = dir() / "walk_tracks.csv";
  r = run_cli("track " + v.string() + " --keyframes " + (dir() / "walk.keyframes.json").string() + " -o " +
              csv.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto side = io::read_track_sidecar(csv);
  ASSERT_TRUE(side.has_value());
  EXPECT_DOUBLE_EQ(side->fps, 25.0);
  EXPECT_EQ(side->width, 320);
  EXPECT_EQ(side->height, 180);
  EXPECT_EQ(side->video, v.string());
  EXPECT_EQ(side->frames, 25);
  r = run_cli("info " + csv.string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["fps"], 25.0);
  // --input-fps overrides the container's rate, with a warning.
  r = run_cli("track " + v.string() + " --keyframes " + (dir() / "walk.keyframes.json").string() + " -o " +
              csv.string() + " --input-fps 50");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("the video states 25 fps, --input-fps 50 wins"), std::string::npos) << r.err;
  EXPECT_DOUBLE_EQ(io::read_track_sidecar(csv)->fps, 50.0);
}

// A stream of trial H1_trot_1 at 60 Hz (every second frame of the 120 Hz trial), with or
// without a header naming a Time column.
std::filesystem::path stream_file(bool header, bool time) {
  const auto out = dir() / (std::string("stream") + (header ? "_h" : "") + (time ? "_t" : "") + ".csv");
  const Database db = Database::open(small_db(), true);
  const Motion m = db.load(db.find_trial("H1_trot_1")->id);
  std::ofstream f(out);
  if (header) {
    f << (time ? "Frame,Time" : "Frame");
    for (const auto& n : m.markers) f << "," << n << "X," << n << "Y," << n << "Z";
    f << "\n";
  }
  for (int64_t fr = 0; fr < m.num_frames; fr += 2) {
    if (header) f << fr / 2 << (time ? "," + std::to_string(fr / 120.0) : std::string());
    for (int c = 0; c < 21; ++c) f << (c || header ? "," : "") << m.xyz[static_cast<size_t>(fr * 21 + c)];
    f << "\n";
  }
  return out;
}

int new_frames(const std::string& out) {
  std::istringstream in(out);
  std::string line;
  int n = 0;
  while (std::getline(in, line))
    if (!line.empty() && nlohmann::json::parse(line).value("new", false)) ++n;
  return n;
}

TEST(RatesCli, StreamRateFromTheTimeColumnOrTheOption) {
  const std::string db = small_db().string(), cmd = "recognize " + db + " --stream --k 32 --method knn";
  // 240 lines at 60 Hz = 4 s = 120 feature frames at 30 Hz, taken from the Time column.
  auto r = run_cli(cmd, stream_file(true, true).string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(new_frames(r.out), 120);
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  // --stream-fps wins over the Time column, with a warning: 240 lines at 120 Hz = 2 s.
  r = run_cli(cmd + " --stream-fps 120", stream_file(true, true).string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(new_frames(r.out), 60);
  EXPECT_NE(r.err.find("the Time column gives 60 fps, --stream-fps is 120; --stream-fps wins"),
            std::string::npos)
      << r.err;
  r = run_cli(cmd + " --stream-fps 60", stream_file(true, true).string());
  EXPECT_EQ(new_frames(r.out), 120);
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  // No Time column and no --stream-fps: 120 assumed, said once.
  r = run_cli(cmd, stream_file(false, false).string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(new_frames(r.out), 60);
  EXPECT_NE(r.err.find("120 fps assumed, set it with --stream-fps"), std::string::npos) << r.err;
  r = run_cli(cmd + " --stream-fps 60", stream_file(true, false).string());
  EXPECT_EQ(new_frames(r.out), 120);
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
}

TEST(RatesCli, StreamTimeThatDoesNotIncreaseIsALineError) {
  const auto path = dir() / "stream_back.csv";
  {
    std::ifstream in(stream_file(true, true));
    std::ofstream out(path);
    std::string line;
    for (int i = 0; std::getline(in, line); ++i) {
      if (i == 6) {  // line 7: its Time field (the second) set back to 0
        const size_t a = line.find(','), b = line.find(',', a + 1);
        line.replace(a + 1, b - a - 1, "0");
      }
      out << line << "\n";
    }
  }
  const auto r = run_cli("recognize " + small_db().string() + " --stream --k 32 --method knn", path.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"line\":7"), std::string::npos);
  EXPECT_NE(r.err.find("line 7: time 0 s does not increase"), std::string::npos) << r.err;
  EXPECT_EQ(new_frames(r.out), 120);  // the line is left out; the stamps keep the time base
}

// VHDC M1 (60 Hz) and M2 (120 Hz) in one database: with the default --fps the search runs at
// the common 60 Hz and a session-excluded query finds the other session's walk.
TEST(RatesCli, SearchMotionOverTrialsAtSeveralRates) {
  QM_SHARED_OR_SKIP(data, "horse-vhdc");
  const auto db = dir() / "vhdc.qmdb";
  ASSERT_EQ(run_cli("db create " + db.string() + " --force").exit_code, 0);
  std::string files;
  for (const char* s : {"M1", "M2"})
    for (const char* g : {"walk1", "trot1"})
      files += " " + (data / (std::string("Horse1_") + s + "_" + g + "_kinematics.csv")).string();
  auto r = run_cli("db import " + db.string() + files +
                   " --meta-from-name '{subject}_{session}_{label}{take}_kinematics' --fix-swaps");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* feat : {"pos", "vel"}) {
    r = run_cli(
        "search motion " + db.string() +
        " --query Horse1_M2_walk1_kinematics:200-320 --exclude same-session --top 5 --json --features " +
        feat);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("trials are at 60 and 120 Hz; searching at their common rate 60 Hz"),
              std::string::npos)
        << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["fps"], 60.0);
    EXPECT_EQ(j["fps_source"], "common");
    EXPECT_EQ(j["query"]["frames"], 61);  // 121 frames at 120 Hz are 61 at 60 Hz
    ASSERT_EQ(j["matches"].size(), 5u) << feat;
    for (const auto& m : j["matches"]) {
      EXPECT_EQ(m["trial"], "Horse1_M1_walk1_kinematics") << feat;
      // Own (60 Hz) frame numbers of M1, about one second long like the 1 s query.
      EXPECT_NEAR(m["end"].get<double>() - m["start"].get<double>(), 60.0, 8.0) << m.dump();
    }
  }
  // An explicit rate is used as given.
  r = run_cli("search motion " + db.string() +
              " --query Horse1_M2_walk1_kinematics:200-320 --exclude same-session --top 3 --fps 30 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["fps"], 30.0);
  EXPECT_EQ(nlohmann::json::parse(r.out)["fps_source"], "option");
  EXPECT_EQ(r.err.find("common rate"), std::string::npos);
}

}  // namespace
}  // namespace quadmotion
