// Video module: assignment against brute force, detection on images with known centres,
// key-frame parsing, rendering ground truth, tracking rendered walk and trot videos from one key
// frame per role (95% of visible markers within 2 px is the goal; ID switches counted), the
// role repairs, key-frame correction and bad input.
#include "quadmotion/video.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace qv = quadmotion::video;
using quadmotion::testing::run_cli;
using quadmotion::testing::temp_dir;

namespace {

// Minimum total cost by trying every assignment (rows <= 6): each row takes a distinct column
// with cost <= gate, or nothing at cost gate.
double brute_force(const std::vector<double>& cost, int rows, int cols, double gate, int row,
                   std::vector<char>& used) {
  if (row == rows) return 0;
  double best = gate + brute_force(cost, rows, cols, gate, row + 1, used);
  for (int c = 0; c < cols; ++c) {
    if (used[c] || cost[row * cols + c] > gate) continue;
    used[c] = 1;
    best = std::min(best, cost[row * cols + c] + brute_force(cost, rows, cols, gate, row + 1, used));
    used[c] = 0;
  }
  return best;
}

TEST(Assign, MatchesBruteForceOnRandomGatedMatrices) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 10);
  int trials = 0;
  for (int rows = 0; rows <= 6; ++rows)
    for (int cols = 0; cols <= 6; ++cols)
      for (int rep = 0; rep < 20; ++rep, ++trials) {
        std::vector<double> cost(rows * cols);
        for (auto& c : cost) c = u(rng);
        const double gate = rep % 3 == 0 ? 100.0 : 2.0 + rep % 5;
        const auto match = qv::assign(cost, rows, cols, gate);
        ASSERT_EQ(match.size(), static_cast<size_t>(rows));
        double total = 0;
        std::vector<int> seen(cols, 0);
        for (int r = 0; r < rows; ++r) {
          if (match[r] < 0) {
            total += gate;
            continue;
          }
          ASSERT_LT(match[r], cols);
          ASSERT_LE(cost[r * cols + match[r]], gate) << "matched beyond the gate";
          ASSERT_EQ(seen[match[r]]++, 0) << "column used twice";
          total += cost[r * cols + match[r]];
        }
        std::vector<char> used(cols, 0);
        ASSERT_NEAR(total, brute_force(cost, rows, cols, gate, 0, used), 1e-9)
            << rows << "x" << cols << " gate " << gate;
      }
  EXPECT_EQ(trials, 7 * 7 * 20);
}

TEST(Assign, RejectsMismatchedSize) {
  std::vector<double> cost(5);
  EXPECT_THROW(qv::assign(cost, 2, 3, 1.0), quadmotion::InvalidArgument);
}

// A textured grey image with bright anti-aliased blurred discs at sub-pixel centres.
qv::GrayImage disc_image(const std::vector<std::array<double, 3>>& discs, int w = 320, int h = 200) {
  qv::GrayImage img;
  img.width = w, img.height = h;
  img.pixels.resize(w * h);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 2);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double v = 100 + 30 * std::sin(x * 0.05) * std::cos(y * 0.07);
      for (const auto& d : discs) {
        // Gaussian-edged disc: the edge profile of a blurred reflective marker.
        const double r = std::hypot(x - d[0], y - d[1]);
        const double c = 0.5 * std::erfc((r - d[2]) / 1.0);
        v = v * (1 - c) + 250 * c;
      }
      img.pixels[y * w + x] = static_cast<uint8_t>(std::clamp(v + noise(rng), 0.0, 255.0));
    }
  return img;
}

TEST(Detect, BlobAndMserCentresAreSubPixel) {
  const std::vector<std::array<double, 3>> discs = {
      {50.3, 40.7, 3.5}, {120.55, 100.2, 4.0}, {200.9, 60.45, 3.0}, {280.25, 150.8, 5.0}};
  const auto img = disc_image(discs);
  for (auto det : {qv::Detector::kBlob, qv::Detector::kMser}) {
    qv::DetectOptions o;
    o.detector = det;
    const auto found = qv::detect_markers(img, o);
    ASSERT_EQ(found.size(), discs.size()) << qv::detector_name(det);
    for (const auto& d : discs) {
      double best = 1e9;
      for (const auto& f : found) best = std::min(best, std::hypot(f.x - d[0], f.y - d[1]));
      EXPECT_LT(best, 0.15) << qv::detector_name(det) << " disc at " << d[0] << "," << d[1];
    }
  }
}

TEST(Detect, AreaAndCircularityGates) {
  // A large disc (area ~ 1250 px) beyond max_area and a thin bright bar (low circularity).
  auto img = disc_image({{60, 60, 20.0}, {200, 100, 4.0}});
  for (int x = 230; x < 300; ++x)
    for (int y = 150; y < 152; ++y) img.pixels[y * img.width + x] = 250;
  qv::DetectOptions o;
  const auto found = qv::detect_markers(img, o);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_NEAR(found[0].x, 200, 0.2);
  o.max_area = 5000;
  EXPECT_EQ(qv::detect_markers(img, o).size(), 2u);
  o.min_circularity = 0;
  EXPECT_EQ(qv::detect_markers(img, o).size(), 3u);
  o.min_area = 0;
  EXPECT_THROW(qv::detect_markers(img, o), quadmotion::InvalidArgument);
}

TEST(KeyFrames, ParseAndRejectBadEntries) {
  const auto k = qv::parse_keyframes(R"([{"frame": 3, "role": "hoof_lf", "x": 10.5, "y": 20}])");
  ASSERT_EQ(k.size(), 1u);
  EXPECT_EQ(k[0].frame, 3);
  EXPECT_EQ(k[0].role, "hoof_lf");
  EXPECT_DOUBLE_EQ(k[0].x, 10.5);
  EXPECT_THROW(qv::parse_keyframes(R"([{"frame": 0, "role": "tail", "x": 1, "y": 2}])"),
               quadmotion::FormatError);
  EXPECT_THROW(qv::parse_keyframes(R"([{"frame": -1, "role": "head", "x": 1, "y": 2}])"),
               quadmotion::FormatError);
  EXPECT_THROW(qv::parse_keyframes(R"([{"frame": 0, "role": "head", "x": 1}])"), quadmotion::FormatError);
  EXPECT_THROW(qv::parse_keyframes(R"({"frame": 0})"), quadmotion::FormatError);
  EXPECT_THROW(qv::parse_keyframes("[{"), quadmotion::FormatError);
  try {
    qv::parse_keyframes(
        R"([{"frame": 0, "role": "head", "x": 1, "y": 2}, {"frame": 0, "role": "nose", "x": 1, "y": 2}])",
        "k.json");
    FAIL();
  } catch (const quadmotion::FormatError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("k.json"), std::string::npos) << m;
    EXPECT_NE(m.find("key frame 1"), std::string::npos) << m;
    EXPECT_NE(m.find("nose"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
  const auto round = qv::parse_keyframes(qv::keyframes_to_json(k));
  ASSERT_EQ(round.size(), 1u);
  EXPECT_EQ(round[0].role, "hoof_lf");
  EXPECT_DOUBLE_EQ(round[0].y, 20);
}

// One rendered test video per gait, shared by the tests below (rendered once per process).
struct Rendered {
  std::filesystem::path video;
  qv::GroundTruth truth;
};
const Rendered& rendered(quadmotion::synth::Gait gait) {
  static std::map<quadmotion::synth::Gait, Rendered> cache;
  auto it = cache.find(gait);
  if (it != cache.end()) return it->second;
  static const auto dir = temp_dir("video");
  qv::RenderOptions ro;  // 640x360, 30 fps
  quadmotion::synth::SynthOptions so;
  so.markerset = "horse-vhdc";
  const auto motion = quadmotion::synth::video_motion(so, 1, gait, 1, 5.0, ro);
  Rendered r;
  r.video = dir / (quadmotion::synth::gait_name(gait) + ".mp4");
  r.truth = qv::render_video(motion, ro, r.video);
  return cache.emplace(gait, std::move(r)).first->second;
}

TEST(Render, GroundTruthProjectsTheWorldAndHidesFarHooves) {
  const auto& r = rendered(quadmotion::synth::Gait::kWalk);
  const auto& gt = r.truth;
  EXPECT_EQ(gt.frames, 150);
  EXPECT_EQ(gt.width, 640);
  ASSERT_EQ(gt.markers.size(), 7u);
  // Pixels are the projection of the exposure-mean world point (to the blur's curvature).
  double worst = 0;
  for (int64_t f = 0; f < gt.frames; ++f)
    for (int m = 0; m < 7; ++m) {
      const float* w = gt.world.data() + (f * 7 + m) * 3;
      const auto p = gt.camera.project({w[0], w[1], w[2]});
      worst = std::max(worst, std::hypot(p[0] - gt.pixel(f, m)[0], p[1] - gt.pixel(f, m)[1]));
    }
  EXPECT_LT(worst, 0.1);
  // Near side (camera on the left): left hooves, head, withers and sacrum always visible;
  // the far (right) hooves hidden by the near legs in some frames only.
  auto visible_fraction = [&](const std::string& role) {
    const int m = gt.role_marker(role);
    int64_t n = 0;
    for (int64_t f = 0; f < gt.frames; ++f) n += gt.is_visible(f, m);
    return static_cast<double>(n) / gt.frames;
  };
  for (const char* role : {"head", "root", "heading"}) EXPECT_EQ(visible_fraction(role), 1.0) << role;
  // Near hooves: hidden only where the other near leg passes in front (fore and hind meet).
  for (const char* role : {"hoof_lf", "hoof_lh"}) EXPECT_GE(visible_fraction(role), 0.95) << role;
  const double rf = visible_fraction("hoof_rf"), rh = visible_fraction("hoof_rh");
  EXPECT_LT(std::min(rf, rh), 0.97) << "far hooves never occluded";
  EXPECT_GT(std::min(rf, rh), 0.6);
  std::printf("walk: far hoof visibility rf %.3f rh %.3f\n", rf, rh);
  EXPECT_TRUE(std::filesystem::exists(r.video));
  EXPECT_EQ(qv::video_frame_count(r.video), 150);
}

// Key frames from the truth: one per role at the first frame where its marker is visible,
// plus (interval > 0) every `interval` frames, as a labeller would click them. The paper
// labelled frames where tracking failed; the tracker's repairs (stitching, fore/hind ordering)
// make one key frame per role enough on these videos (docs/video.md has the table against the
// interval).
std::vector<qv::KeyFrame> truth_keys(const qv::GroundTruth& truth, int interval) {
  return truth.first_keyframes(interval);
}

struct Tracked {
  qv::TrackingScore score;
  qv::TrackSummary summary;
  int reassigned = 0;
};

Tracked expect_tracked(quadmotion::synth::Gait gait, int interval, const qv::TrackOptions& options = {}) {
  const auto& r = rendered(gait);
  const auto keys = truth_keys(r.truth, interval);
  EXPECT_GE(keys.size(), 7u);
  const auto res = qv::track_video(r.video, options, keys);
  EXPECT_EQ(res.summary.frames, r.truth.frames);
  Tracked t;
  t.score = qv::score_tracks(res.roles, r.truth);
  t.summary = res.summary;
  const auto& score = t.score;
  for (const auto& rs : res.summary.roles) t.reassigned += rs.reassignments;
  std::printf(
      "%s (%s, key frames %s): %lld visible, %.2f%% within 2 px, mean error %.3f px, %d ID switches, %lld "
      "wrong "
      "frames; tracker: %lld ambiguous, %lld stitched, %lld order repairs, %d key-frame reassignments, %lld "
      "re-acquired, %.0f frames/s\n",
      quadmotion::synth::gait_name(gait).c_str(), qv::detector_name(options.detect.detector).c_str(),
      interval > 0 ? ("every " + std::to_string(interval)).c_str() : "once per role",
      static_cast<long long>(score.visible), 100 * score.within_fraction, score.mean_error_px,
      score.id_switches, static_cast<long long>(score.wrong_frames),
      static_cast<long long>(res.summary.ambiguous), static_cast<long long>(res.summary.stitched),
      static_cast<long long>(res.summary.order_repairs), t.reassigned,
      static_cast<long long>(res.summary.reacquired), res.summary.frames_per_second);
  for (const auto& [role, rs] : score.roles)
    std::printf("  %-8s visible %lld within %lld mean %.3f px switches %d\n", role.c_str(),
                static_cast<long long>(rs.visible), static_cast<long long>(rs.within), rs.mean_error_px,
                rs.id_switches);
  EXPECT_GE(score.visible, 150 * 6);
  // Body markers never switch.
  for (const char* role : {"head", "root", "heading"}) {
    EXPECT_EQ(score.roles.at(role).id_switches, 0) << role;
    EXPECT_LT(score.roles.at(role).mean_error_px, 0.5) << role;
  }
  int sum = 0;
  for (const auto& [role, rs] : score.roles) sum += rs.id_switches;
  EXPECT_EQ(sum, score.id_switches);
  return t;
}

// The issue's goal is 95% of visible markers within 2 px; measured 99.4% on both videos from
// one key frame per role, with 8-9 output samples nearer another marker than their own (where
// a hoof passes another). ID switches here are mostly such passes (the nearest marker changes
// for a frame and back), not lasting swaps.
TEST(Track, WalkVideoWithin2PxFromOneKeyFramePerRole) {
  const auto t = expect_tracked(quadmotion::synth::Gait::kWalk, 0);
  EXPECT_GE(t.score.within_fraction, 0.98);
  EXPECT_LE(t.score.wrong_frames, 15);
  EXPECT_GE(t.summary.order_repairs, 1);  // the near fore and hind tracks exchange markers once
}
TEST(Track, TrotVideoWithin2PxFromOneKeyFramePerRole) {
  const auto t = expect_tracked(quadmotion::synth::Gait::kTrot, 0);
  EXPECT_GE(t.score.within_fraction, 0.98);
  EXPECT_LE(t.score.wrong_frames, 15);
  EXPECT_GE(t.summary.order_repairs + t.summary.stitched, 1);
}
// Denser key frames add little: the tracker leaves them at most a swap or two to repair (here a
// key frame falls inside the few frames the ordering repair waits before it acts).
TEST(Track, KeyFramesEvery15FramesHaveLittleLeftToRepair) {
  const auto t = expect_tracked(quadmotion::synth::Gait::kTrot, 15);
  EXPECT_GE(t.score.within_fraction, 0.98);
  EXPECT_LE(t.reassigned, 2);
}
// Without the two repairs the frame-by-frame tracker alone swaps hooves where they meet and
// loses roles whose tracks end: last session's 77.9% on this trot.
TEST(Track, WithoutRepairsHoovesSwapForGood) {
  qv::TrackOptions o;
  o.stitch = false, o.repair_order = false;
  const auto t = expect_tracked(quadmotion::synth::Gait::kTrot, 0, o);
  EXPECT_LT(t.score.within_fraction, 0.95);
  EXPECT_GT(t.score.wrong_frames, 50);
  EXPECT_EQ(t.summary.stitched + t.summary.order_repairs, 0);
}

TEST(Track, ScoreCountsAnIdSwitch) {
  // The truth itself with two roles exchanged half way: two switches (one per role), and the
  // samples after the exchange are wrong.
  const auto& r = rendered(quadmotion::synth::Gait::kWalk);
  auto t = r.truth.to_role_track(false);
  const int a = t.point_index("hoof_lf"), b = t.point_index("hoof_lh");
  for (int64_t f = 75; f < t.num_frames; ++f) std::swap_ranges(t.at(f, a), t.at(f, a) + 2, t.at(f, b));
  const auto s = qv::score_tracks(t, r.truth);
  EXPECT_EQ(s.id_switches, 2);
  EXPECT_EQ(s.wrong_frames, 2 * 75);
  int64_t lost = 0;  // visible samples of the two roles after the exchange
  for (int64_t f = 75; f < t.num_frames; ++f)
    lost += r.truth.is_visible(f, r.truth.role_marker("hoof_lf")) +
            r.truth.is_visible(f, r.truth.role_marker("hoof_lh"));
  EXPECT_EQ(s.within, s.visible - lost);
  const auto exact = qv::score_tracks(r.truth.to_role_track(true), r.truth);
  EXPECT_EQ(exact.within_fraction, 1.0);
  EXPECT_EQ(exact.id_switches, 0);
}

TEST(Track, LaterKeyFrameCorrectsAWrongAssignment) {
  const auto& r = rendered(quadmotion::synth::Gait::kWalk);
  const int64_t frames[] = {0};
  auto keys = r.truth.keyframes(frames);
  // Frame 0: hoof_lf is (wrongly) put on the left hind marker; frame 60 corrects it.
  const int lh = r.truth.role_marker("hoof_lh"), lf = r.truth.role_marker("hoof_lf");
  for (auto& k : keys)
    if (k.role == "hoof_lf") k.x = r.truth.pixel(0, lh)[0], k.y = r.truth.pixel(0, lh)[1];
  keys.push_back({60, "hoof_lf", r.truth.pixel(60, lf)[0], r.truth.pixel(60, lf)[1]});
  const auto res = qv::track_video(r.video, {}, keys);
  const auto score = qv::score_tracks(res.roles, r.truth);
  const auto& rs = score.roles.at("hoof_lf");
  EXPECT_GE(rs.id_switches, 1);  // the correction itself, reported
  // Before frame 60 the role followed LH; from 60 on it is right.
  const int p = res.roles.point_index("hoof_lf");
  int right_after = 0, wrong_before = 0;
  for (int64_t f = 0; f < res.roles.num_frames; ++f) {
    if (!res.roles.present(f, p)) continue;
    const double dlf = std::hypot(res.roles.at(f, p)[0] - r.truth.pixel(f, lf)[0],
                                  res.roles.at(f, p)[1] - r.truth.pixel(f, lf)[1]);
    const double dlh = std::hypot(res.roles.at(f, p)[0] - r.truth.pixel(f, lh)[0],
                                  res.roles.at(f, p)[1] - r.truth.pixel(f, lh)[1]);
    if (f < 60) wrong_before += dlh < 2;
    if (f >= 60 && f < 120) right_after += dlf < 2;
  }
  EXPECT_GE(wrong_before, 58);
  EXPECT_GE(right_after, 55);
  auto it = std::find_if(res.summary.roles.begin(), res.summary.roles.end(),
                         [](const auto& x) { return x.role == "hoof_lf"; });
  ASSERT_NE(it, res.summary.roles.end());
  EXPECT_EQ(it->reassignments, 1);  // the old track was still alive: a reported switch
  // The wrong track, possibly across a repair, then the right one from frame 60.
  EXPECT_GE(it->tracks.size(), 2u) << ::testing::PrintToString(it->tracks);
}

TEST(Track, KeyFramesOutsideTheVideoAreRejected) {
  const auto& r = rendered(quadmotion::synth::Gait::kWalk);
  std::vector<qv::KeyFrame> keys = {{150, "head", 100, 100}};
  try {
    qv::track_video(r.video, {}, keys);
    FAIL();
  } catch (const quadmotion::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("frame 150 does not exist"), std::string::npos) << e.what();
  }
  keys = {{0, "head", 1000, 100}};
  EXPECT_THROW(qv::track_video(r.video, {}, keys), quadmotion::InvalidArgument);
}

TEST(Track, NotAVideoOrEmptyVideoThrowsFormatError) {
  const auto dir = temp_dir("video-bad");
  const auto text = dir / "notes.mp4";
  std::ofstream(text) << "this is not a video\n";
  EXPECT_THROW(qv::track_video(text, {}, {}), quadmotion::FormatError);
  const auto empty = dir / "empty.mp4";
  std::ofstream(empty).close();
  EXPECT_THROW(qv::track_video(empty, {}, {}), quadmotion::FormatError);
  EXPECT_THROW(qv::track_video(dir / "missing.mp4", {}, {}), quadmotion::FormatError);
}

TEST(Track, MserDetectorTracksTheWalkToo) {
  qv::TrackOptions o;
  o.detect.detector = qv::Detector::kMser;
  const auto t = expect_tracked(quadmotion::synth::Gait::kWalk, 0, o);
  EXPECT_GE(t.score.within_fraction, 0.98);
}

// ---- CLI ----

TEST(TrackCli, RenderThenTrackWritesADlcCsvAndPreview) {
  const auto dir = temp_dir("video-cli");
  const auto v = dir / "trot.mp4";
  auto r = run_cli("track --render " + v.string() + " --gait trot --seconds 2 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames"], 60);
  for (const char* f : {"trot.truth2d.csv", "trot.truth3d.csv", "trot.keyframes.json", "trot.camera.json"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  // The camera file carries the weak-perspective scale for `reconstruct --scale`: the withers'
  // depth, the camera distance that fits a 2 s trot into 85% of the image (about 3.6-4.5 m).
  std::ifstream camera_file(dir / "trot.camera.json");
  const auto cam = nlohmann::json::parse(camera_file);
  EXPECT_NEAR(cam["intrinsics"]["fx"].get<double>(), 640.0, 1e-9);  // a camera file (docs/camera.md)
  EXPECT_EQ(cam["image_size"], nlohmann::json::array({640, 360}));
  EXPECT_GT(cam["withers_depth_mm"].get<double>(), 3000.0);
  EXPECT_TRUE(std::isnan(qv::GroundTruth{}.mean_depth("root")));  // no frames, no marker
  EXPECT_LT(cam["withers_depth_mm"].get<double>(), 6000.0);
  std::printf("trot.camera.json: withers depth %.1f mm\n", cam["withers_depth_mm"].get<double>());
  const auto csv = dir / "tracks.csv", preview = dir / "preview.mp4", png = dir / "frame.png";
  r = run_cli("track " + v.string() + " --keyframes " + (dir / "trot.keyframes.json").string() + " -o " +
              csv.string() + " --preview " + preview.string() + " --preview-png " + png.string() +
              " --preview-frame 10 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto s = nlohmann::json::parse(r.out);
  EXPECT_EQ(s["frames"], 60);
  EXPECT_EQ(s["roles"].size(), 7u);
  EXPECT_TRUE(s.contains("stitched") && s.contains("order_repairs")) << s.dump();
  const auto track = quadmotion::io::read_track2d(csv);
  EXPECT_EQ(track.num_frames, 60);
  ASSERT_EQ(track.num_points(), 7);
  EXPECT_EQ(track.points[0], "head");
  EXPECT_EQ(track.points[6], "hoof_rh");
  EXPECT_LT(track.missing_fraction(), 0.05);
  EXPECT_TRUE(std::filesystem::exists(preview));
  EXPECT_FALSE(std::filesystem::exists(dir / "preview.partial.mp4"));
  EXPECT_GT(std::filesystem::file_size(png), 1000u);
  EXPECT_EQ(qv::video_frame_count(preview), 60);
  r = run_cli("track " + v.string() + " --keyframes " + (dir / "trot.keyframes.json").string() + " -o " +
              csv.string() + " --no-repairs --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto plain = nlohmann::json::parse(r.out);
  EXPECT_EQ(plain["stitched"], 0);
  EXPECT_EQ(plain["order_repairs"], 0);
  // Human output: a table with one row per role.
  r = run_cli("track " + v.string() + " --keyframes " + (dir / "trot.keyframes.json").string() + " -o " +
              csv.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("hoof_rh"), std::string::npos) << r.out;
}

TEST(TrackCli, BadInputGivesOneLineAndNonZeroExit) {
  const auto dir = temp_dir("video-cli-bad");
  const auto text = dir / "notes.txt";
  std::ofstream(text) << "not a video\n";
  const auto csv = dir / "t.csv";
  auto one_line = [](const std::string& err) {
    return std::count(err.begin(), err.end(), '\n') == 1 && err.find("quadmotion") != std::string::npos;
  };
  auto r = run_cli("track " + text.string() + " -o " + csv.string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(one_line(r.err)) << r.err;
  EXPECT_NE(r.err.find("notes.txt"), std::string::npos) << r.err;
  const auto empty = dir / "empty.avi";
  std::ofstream(empty).close();
  r = run_cli("track " + empty.string() + " -o " + csv.string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(one_line(r.err)) << r.err;

  const auto v = dir / "walk.avi";
  r = run_cli("track --render " + v.string() + " --seconds 1 --size 320x180");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto bad_frame = dir / "bad_frame.json", bad_role = dir / "bad_role.json";
  std::ofstream(bad_frame) << R"([{"frame": 30, "role": "head", "x": 10, "y": 10}])";
  std::ofstream(bad_role) << R"([{"frame": 0, "role": "tail", "x": 10, "y": 10}])";
  for (const auto& k : {bad_frame, bad_role}) {
    r = run_cli("track " + v.string() + " --keyframes " + k.string() + " -o " + csv.string() + " --preview " +
                (dir / "p.mp4").string());
    EXPECT_NE(r.exit_code, 0) << k;
    EXPECT_TRUE(one_line(r.err)) << r.err;
    EXPECT_FALSE(std::filesystem::exists(csv)) << "half-written output after " << k;
    EXPECT_FALSE(std::filesystem::exists(dir / "p.mp4"));
  }
  EXPECT_NE(r.err.find("tail"), std::string::npos) << r.err;
}

}  // namespace

namespace {

// The paper's calibration: intrinsics from a few frames with known 3D marker positions. The
// renderer's ground truth (2D visible samples, 3D exposure means) goes through the CLI.
TEST(TrackCli, CalibrateRecoversTheRenderersIntrinsics) {
  const auto dir = temp_dir("video-calib");
  const auto v = dir / "walk.mp4";
  auto r = run_cli("track --render " + v.string() + " --seconds 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_cli("calibrate --points2d " + (dir / "walk.truth2d.csv").string() + " --points3d " +
              (dir / "walk.truth3d.csv").string() + " --frames 0,10,20 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["correspondences"], 21);
  EXPECT_NEAR(j["fx"].get<double>(), 640.0, 640.0 * 0.005);
  EXPECT_NEAR(j["fy"].get<double>(), 640.0, 640.0 * 0.005);
  EXPECT_NEAR(j["cx"].get<double>(), 319.5, 1.0);
  EXPECT_NEAR(j["cy"].get<double>(), 179.5, 1.0);
  std::printf("calibrate: fx %.3f fy %.3f cx %.3f cy %.3f rms %.4f px\n", j["fx"].get<double>(),
              j["fy"].get<double>(), j["cx"].get<double>(), j["cy"].get<double>(), j.value("rms_px", -1.0));
}

}  // namespace
