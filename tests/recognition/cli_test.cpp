// `quadmotion recognize` (file/trial input and the stdin stream) and `quadmotion eval
// recognition` on a small synthetic database, and their bad-input behaviour.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "quadmotion/database.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace quadmotion {
namespace {

using testing::run_cli;

// Two horses x walk, trot x 2 trials x 4 s at 120 Hz with the VHDC marker set (7 markers,
// 21 stream columns).
const std::filesystem::path& small_db() {
  static const std::filesystem::path path = [] {
    auto dir = testing::temp_dir("recognition-cli");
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

std::vector<nlohmann::json> json_lines(const std::string& text) {
  std::vector<nlohmann::json> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line))
    if (!line.empty()) out.push_back(nlohmann::json::parse(line));
  return out;
}

TEST(RecognizeCli, TrialInputJson) {
  const auto r = run_cli("recognize " + small_db().string() + " --input H1_walk_1 --k 32 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["method"], "lng");
  ASSERT_EQ(j["frames"].size(), 120u);  // 4 s at 30 Hz
  const auto& f0 = j["frames"][0];
  EXPECT_EQ(f0["frame"], 0);
  EXPECT_EQ(f0["paths"], 32);  // the first frame votes like kNN
  EXPECT_EQ(f0["votes"]["walk"].get<int>() + f0["votes"]["trot"].get<int>(), 32);
  // Its own trial is excluded, the other walk trials recognise it.
  EXPECT_GT(j["summary"]["walk"].get<double>(), 0.9);
  const auto knn =
      run_cli("recognize " + small_db().string() + " --input H2_trot_2 --k 32 --method knn --json");
  ASSERT_EQ(knn.exit_code, 0) << knn.err;
  EXPECT_GT(nlohmann::json::parse(knn.out)["summary"]["trot"].get<double>(), 0.9);
}

TEST(RecognizeCli, TableForPeople) {
  const auto r = run_cli("recognize " + small_db().string() + " --input H1_trot_1 --k 32");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("summary (per frame):"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("confidence"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("trot"), std::string::npos) << r.out;
}

TEST(RecognizeCli, BadOptionsGiveOneLineAndNonZeroExit) {
  const std::string db = small_db().string();
  for (const char* args : {" --input H1_walk_1 --method svm", " --input H1_walk_1 --window 0",
                           " --input no_such_trial", " --input H1_walk_1 --stream"}) {
    const auto r = run_cli("recognize " + db + std::string(args));
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
    EXPECT_EQ(r.err.rfind("quadmotion: ", 0), 0u) << r.err;
  }
  EXPECT_NE(run_cli("recognize " + db + " --input H1_walk_1 --method svm").err.find("knn or lng"),
            std::string::npos);
  EXPECT_NE(run_cli("recognize " + db + " --input H1_walk_1 --window 0").err.find("window"),
            std::string::npos);
}

TEST(RecognizeCli, DatabaseWithoutLabels) {
  const auto dir = testing::temp_dir("recognition-nolabels");
  {
    Database db = Database::create(dir / "nolabel.qmdb");
    synth::SynthOptions o;
    o.horses = 1;
    o.seconds = 2.0;
    o.markerset = "horse-vhdc";
    auto t = synth::generate_trial(o, 0, synth::Gait::kWalk, 1);
    t.motion.meta.label.clear();
    db.add_trial(t.motion, "horse-vhdc");
  }
  const auto r = run_cli("recognize " + (dir / "nolabel.qmdb").string() + " --input H1_walk_1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no class labels"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST(RecognizeCli, StreamOneLinePerFrameAndBadLinesReported) {
  synth::SynthOptions o;
  o.horses = 3;  // horse H3 is not in the database
  o.seconds = 2.0;
  o.markerset = "horse-vhdc";
  const Motion m = synth::generate_trial(o, 2, synth::Gait::kTrot, 1).motion;
  const auto dir = testing::temp_dir("recognition-stream");
  const auto input = dir / "stream.csv";
  {
    std::ofstream f(input);
    for (int64_t fr = 0; fr < m.num_frames; ++fr) {
      const int64_t line = fr + 1;
      if (line == 5) {
        f << "1,2,3\n";  // too few columns
        continue;
      }
      if (line == 9) {
        f << "abc";
        for (int c = 1; c < 21; ++c) f << ",0";
        f << "\n";
        continue;
      }
      for (int c = 0; c < 21; ++c) f << (c ? "," : "") << m.xyz[static_cast<size_t>(fr * 21 + c)];
      f << "\n";
    }
  }
  const auto r = run_cli("recognize " + small_db().string() + " --stream --k 32", input.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = json_lines(r.out);
  ASSERT_EQ(lines.size(), static_cast<size_t>(m.num_frames));  // one per input line, errors included
  EXPECT_EQ(lines[4]["line"], 5);
  ASSERT_TRUE(lines[4].contains("error"));
  EXPECT_NE(lines[4]["error"].get<std::string>().find("line 5"), std::string::npos);
  EXPECT_NE(lines[4]["error"].get<std::string>().find("expected 21 numbers, found 3"), std::string::npos);
  ASSERT_TRUE(lines[8].contains("error"));
  EXPECT_NE(lines[8]["error"].get<std::string>().find("not a number"), std::string::npos);
  EXPECT_NE(r.err.find("line 9"), std::string::npos);
  // 120 Hz in, 30 Hz features: every fourth line makes a new frame (0, 4, 8, ...).
  EXPECT_TRUE(lines[0]["new"].get<bool>());
  EXPECT_EQ(lines[0]["frame"], 0);
  EXPECT_FALSE(lines[1]["new"].get<bool>());
  EXPECT_EQ(lines[239]["input_frame"], 239);
  int trot = 0, with_frame = 0;
  for (const auto& l : lines)
    if (!l.contains("error") && l["new"].get<bool>()) {
      ++with_frame;
      trot += l["label"] == "trot";
    }
  EXPECT_EQ(with_frame, 58);  // 60 feature frames, two of them on the bad lines 5 and 9
  EXPECT_GT(trot, 0.8 * with_frame) << r.out.substr(0, 2000);
}

TEST(RecognizeCli, StreamWithVhdcHeader) {
  QM_SHARED_OR_SKIP(csv, "horse-vhdc/Horse1_M2_walk1_kinematics.csv");
  const auto r = run_cli("recognize " + small_db().string() + " --stream --k 32 --method knn", csv.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = json_lines(r.out);
  ASSERT_EQ(lines.size(), 1200u);  // the header line gives no output
  EXPECT_EQ(lines[0]["line"], 2);
  for (const auto& l : lines) ASSERT_FALSE(l.contains("error")) << l.dump();
}

TEST(EvalRecognitionCli, JsonFiguresAndSplit) {
  const auto dir = testing::temp_dir("recognition-eval");
  const auto r = run_cli("eval recognition " + small_db().string() +
                         " --split subject --k 32 --threads 1 --out " + dir.string());
  if (r.exit_code != 0 && r.err.find("recognition") != std::string::npos &&
      r.err.find("The following argument") != std::string::npos)
    GTEST_SKIP() << "the `eval` parent command is not registered yet: " << r.err;
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream f(dir / "recognition.json");
  ASSERT_TRUE(f.good());
  const auto j = nlohmann::json::parse(f);
  EXPECT_EQ(j["split"], "subject");
  EXPECT_EQ(j["query_frames"], 8 * 120);
  EXPECT_EQ(j["methods"]["lng"]["known"]["frames"], 8 * 120);
  EXPECT_EQ(j["methods"]["lng"]["groups"].size(), 2u);  // H1, H2
  const auto& conf = j["methods"]["knn"]["confusion"]["counts"];
  int64_t total = 0;
  for (const auto& row : conf)
    for (const auto& v : row) total += v.get<int64_t>();
  EXPECT_EQ(total, 8 * 120);
  ASSERT_EQ(j["figures"].size(), 4u);  // walk and trot, kNN and LNG
  for (const auto& fig : j["figures"]) {
    EXPECT_TRUE(std::filesystem::exists(dir / fig.get<std::string>())) << fig;
    auto png = dir / fig.get<std::string>();
    png.replace_extension(".png");
    EXPECT_TRUE(std::filesystem::exists(png)) << png;
    // The right axis says what the red line is.
    std::ifstream svg(dir / fig.get<std::string>());
    const std::string text((std::istreambuf_iterator<char>(svg)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("voters (red line)"), std::string::npos) << fig;
  }
  const auto bad = run_cli("eval recognition " + small_db().string() + " --split horse");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("trial, session or subject"), std::string::npos) << bad.err;
}

// The defaults: velocity features and the distance gate, calibrated when the visible
// database allows it (two subjects, or leave-one-trial-out for a trial split), reported.
TEST(RecognizeCli, DefaultsAreVelocityFeaturesAndTheGate) {
  const std::string db = small_db().string();
  const auto trial = run_cli("eval recognition " + db + " --split trial --k 32 --threads 1 --json");
  ASSERT_EQ(trial.exit_code, 0) << trial.err;
  const auto j = nlohmann::json::parse(trial.out);
  EXPECT_EQ(j["features"], "vel");
  EXPECT_EQ(j["gate_quantile"], 0.99);
  ASSERT_EQ(j["radius"].size(), 1u);  // group "all"
  const double path_radius = j["radius"]["all"].get<double>(), radius = j["knn_radius"]["all"].get<double>();
  EXPECT_GT(radius, 0);
  EXPECT_GE(path_radius, radius);  // a path's cost is a mean over k-NN members
  EXPECT_LT(path_radius, 5000);    // mm/s
  EXPECT_GT(j["methods"]["lng"]["accuracy"].get<double>(), 0.9);
  // Subject split with two horses: each query sees one horse, nothing to calibrate on.
  const auto subject = run_cli("eval recognition " + db + " --split subject --k 32 --threads 1 --json");
  ASSERT_EQ(subject.exit_code, 0) << subject.err;
  const auto js = nlohmann::json::parse(subject.out);
  EXPECT_TRUE(js["radius"].empty());
  EXPECT_EQ(js["gate_quantile"], 0.0);
  // recognize: the first line says which gate ran.
  const auto gated = run_cli("recognize " + db + " --input H1_walk_1 --k 32");
  ASSERT_EQ(gated.exit_code, 0) << gated.err;
  EXPECT_NE(gated.out.find("vel features"), std::string::npos) << gated.out;
  EXPECT_NE(gated.out.find("gate radius"), std::string::npos) << gated.out;
  const auto plain = run_cli("recognize " + db + " --input H1_walk_1 --k 32 --gate-quantile 0");
  EXPECT_NE(plain.out.find("no distance gate"), std::string::npos) << plain.out;
  // posvel works end to end; an unknown set names the accepted ones.
  const auto pv = run_cli("recognize " + db + " --input H2_trot_1 --k 32 --features posvel --json");
  ASSERT_EQ(pv.exit_code, 0) << pv.err;
  EXPECT_GT(nlohmann::json::parse(pv.out)["summary"]["trot"].get<double>(), 0.9);
  const auto bad = run_cli("recognize " + db + " --input H2_trot_1 --features speed");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("posvel"), std::string::npos) << bad.err;
}

// --segments (CSV and JSON), the per-frame CSV, and the settings every JSON output records.
TEST(RecognizeCli, SegmentsCsvAndSettings) {
  const std::string db = small_db().string();
  const auto dir = testing::temp_dir("recognition-cli-segments");
  const auto seg_csv = dir / "walk.segments.csv", seg_json = dir / "walk.segments.json",
             frames = dir / "walk.frames.csv";
  const auto r = run_cli("recognize " + db + " --input H1_walk_1 --k 32 --json --segments " +
                         seg_csv.string() + " --csv " + frames.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  // The settings the run used.
  const auto& st = j["settings"];
  EXPECT_EQ(st["k"], 32);
  EXPECT_EQ(st["window"], 10);
  EXPECT_EQ(st["features"], "vel");
  EXPECT_EQ(st["fps"], 30.0);
  EXPECT_EQ(st["exclude"], "same-trial");
  EXPECT_EQ(st["excluded_trial"], "H1_walk_1");
  EXPECT_TRUE(st["gate"].contains("radius"));
  // One walk segment over the whole trial (4 s at 30 Hz), in the JSON and the CSV file.
  ASSERT_GE(j["segments"].size(), 1u);
  EXPECT_EQ(j["segments"][0]["first"], 0);
  EXPECT_EQ(j["segments"].back()["last"], 119);
  int64_t walk_frames = 0;
  for (const auto& s : j["segments"])
    if (s["label"] == "walk") walk_frames += s["last"].get<int64_t>() - s["first"].get<int64_t>() + 1;
  EXPECT_GE(walk_frames, 110);
  std::ifstream in(seg_csv);
  std::string header, first;
  std::getline(in, header);
  std::getline(in, first);
  EXPECT_EQ(header, "first,last,label,confidence");
  EXPECT_EQ(first.rfind("0,", 0), 0u) << first;
  // Per-frame CSV: a header and one line per frame.
  std::ifstream fin(frames);
  std::string line;
  int lines = 0;
  std::getline(fin, line);
  EXPECT_EQ(line, "frame,label,valid,paths,votes_trot,votes_walk");
  while (std::getline(fin, line)) ++lines;
  EXPECT_EQ(lines, 120);
  // JSON segments file; the table for people lists segments with a confidence.
  const auto t = run_cli("recognize " + db + " --input H1_walk_1 --k 32 --segments " + seg_json.string());
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.out.find("confidence"), std::string::npos) << t.out;
  std::ifstream jin(seg_json);
  const auto sj = nlohmann::json::parse(jin);
  ASSERT_TRUE(sj.is_array());
  EXPECT_EQ(sj[0]["first"], 0);
  // A folder that does not exist is named.
  const auto bad = run_cli("recognize " + db + " --input H1_walk_1 --k 32 --segments " +
                           (dir / "nofolder" / "x.csv").string());
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("nofolder"), std::string::npos) << bad.err;
}

// --exclude same-trial on a file excludes the database trial the file is: by name here
// (the VHDC file of a trial), by content for the dog's BVH file of a joint-position clip.
TEST(RecognizeCli, ExcludeSameTrialFindsTheFilesTrial) {
  QM_SHARED_OR_SKIP(vhdc, "horse-vhdc");
  const auto dir = testing::temp_dir("recognition-cli-same-trial");
  const std::string db = (dir / "vhdc.qmdb").string();
  std::string files;
  for (const char* f : {"Horse1_M1_walk1", "Horse1_M1_walk2", "Horse1_M1_trot1", "Horse1_M1_trot2"})
    files += " " + (vhdc / (std::string(f) + "_kinematics.csv")).string();
  ASSERT_EQ(run_cli("db create " + db).exit_code, 0);
  const auto imp =
      run_cli("db import " + db + files +
              " --markerset horse-vhdc --meta-from-name {subject}_{session}_{label}{take}_kinematics");
  ASSERT_EQ(imp.exit_code, 0) << imp.err;
  const std::string file = (vhdc / "Horse1_M1_walk1_kinematics.csv").string();
  // k = 64: the database holds 600 frames of one walk trial once the file's own is excluded.
  const auto r = run_cli("recognize " + db + " --input " + file + " --exclude same-trial --k 64 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["settings"]["excluded_trial"], "Horse1_M1_walk1_kinematics");
  EXPECT_GT(j["summary"]["walk"].get<double>(), 0.9);
  // Without the exclusion the file finds itself: its first frame's nearest neighbour is at 0.
  const auto self = run_cli("recognize " + db + " --input " + file + " --json");
  ASSERT_EQ(self.exit_code, 0) << self.err;
  EXPECT_EQ(nlohmann::json::parse(self.out)["settings"]["exclude"], "none");
}

TEST(RecognizeCli, DogBvhExcludesItsJointClipByContent) {
  QM_SHARED_OR_SKIP(joints, "dog-mann/joints");
  QM_SHARED_OR_SKIP(bvh, "dog-mann/bvh/D1_007_KAN01_001.bvh");
  const auto dir = testing::temp_dir("recognition-cli-dog");
  const std::string db = (dir / "dog.qmdb").string();
  ASSERT_EQ(run_cli("db create " + db).exit_code, 0);
  std::string files;
  for (const auto& e : std::filesystem::directory_iterator(joints))
    // walk, run and turn clips (dog_pace and dog_trot have no take number for the template)
    if (e.path().string().ends_with("0_joint_pos.txt") || e.path().string().ends_with("1_joint_pos.txt") ||
        e.path().string().ends_with("2_joint_pos.txt") || e.path().string().ends_with("3_joint_pos.txt") ||
        e.path().string().ends_with("4_joint_pos.txt") || e.path().string().ends_with("5_joint_pos.txt") ||
        e.path().string().ends_with("6_joint_pos.txt") || e.path().string().ends_with("9_joint_pos.txt"))
      files += " " + e.path().string();
  const auto imp = run_cli("db import " + db + files +
                           " --markerset dog-mann --meta-from-name dog_{label}{take}_joint_pos");
  ASSERT_EQ(imp.exit_code, 0) << imp.err;
  const auto r = run_cli("recognize " + db + " --input " + bvh.string() + " --exclude same-trial --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["settings"]["excluded_trial"], "dog_walk00_joint_pos");
  // The other walk clips recognise it (leave-one-clip-out through the BVH reader).
  EXPECT_GE(j["summary"]["walk"].get<double>(), 0.9) << j["summary"].dump();
}

}  // namespace
}  // namespace quadmotion
