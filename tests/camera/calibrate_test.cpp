// Calibration from 2D-3D correspondences on synthetic cameras: the 3D points are markers of
// a few frames of a synthetic horse trial (a realistic, non-planar configuration), projected
// by known cameras with 0.5 px noise; exact data must give a near-exact answer; degenerate
// input must give a clear message; read_correspondences on files written by the io writers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "quadmotion/camera.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace quadmotion::camera {
namespace {

// An overground walk (the horse passes the camera, as in a calibration recording of the
// paper's kind); 10 s at 120 Hz.
const Motion& horse() {
  static const Motion m = [] {
    synth::SynthOptions o;
    o.overground = true;
    return synth::generate_trial(o, 0, synth::Gait::kWalk, 1).motion;
  }();
  return m;
}

// Centroid of the markers of frame f.
std::array<double, 3> centroid(const Motion& m, int64_t f) {
  std::array<double, 3> c{0, 0, 0};
  int n = 0;
  for (int k = 0; k < m.num_markers(); ++k) {
    const float* p = m.at(f, k);
    if (std::isnan(p[0])) continue;
    for (int a = 0; a < 3; ++a) c[static_cast<size_t>(a)] += p[a];
    ++n;
  }
  for (auto& v : c) v /= n;
  return c;
}

// Every marker of the given frames, projected by `cam`, with Gaussian pixel noise.
std::vector<Correspondence> observe(const PinholeCamera& cam, const std::vector<int64_t>& frames,
                                    double noise_px, uint32_t seed = 7) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px > 0 ? noise_px : 1.0);
  std::vector<Correspondence> out;
  const Motion& m = horse();
  for (int64_t f : frames)
    for (int k = 0; k < m.num_markers(); ++k) {
      const float* p = m.at(f, k);
      Correspondence c;
      c.world = {p[0], p[1], p[2]};
      c.pixel = cam.project(c.world);
      if (noise_px > 0) {
        c.pixel[0] += noise(rng);
        c.pixel[1] += noise(rng);
      }
      c.name = "frame " + std::to_string(f) + ", " + m.markers[static_cast<size_t>(k)];
      out.push_back(c);
    }
  return out;
}

struct CameraSetup {
  const char* name;
  Intrinsics k;
  int width, height;
  std::array<double, 3> offset;  // eye relative to the horse's centroid, mm
};

const std::vector<CameraSetup>& setups() {
  static const std::vector<CameraSetup> s = {
      {"1280x720 side", {900, 900, 640, 360}, 1280, 720, {0, -4000, 200}},
      {"1280x720 oblique high", {1000, 1005, 650, 355}, 1280, 720, {2500, -3000, 1500}},
      {"1920x1080 front-left", {1600, 1590, 955, 548}, 1920, 1080, {-3000, -2500, 500}},
      {"640x480 low wide", {520, 520, 322, 236}, 640, 480, {1000, -3500, -300}},
  };
  return s;
}

// The camera looks at the horse in the middle of the trial.
PinholeCamera camera_for(const CameraSetup& s) {
  const auto c = centroid(horse(), horse().num_frames / 2);
  return PinholeCamera::look_at(s.k, {c[0] + s.offset[0], c[1] + s.offset[1], c[2] + s.offset[2]}, c);
}

// `count` frames evenly spread over those in which every marker is at least 10 px inside
// the image: the frames a person would pick from a recording.
std::vector<int64_t> frames_in_view(const PinholeCamera& cam, const CameraSetup& s, int count = 6) {
  const Motion& m = horse();
  std::vector<int64_t> in;
  for (int64_t f = 0; f < m.num_frames; ++f) {
    bool ok = true;
    for (int k = 0; k < m.num_markers() && ok; ++k) {
      const float* p = m.at(f, k);
      const auto px = cam.project({p[0], p[1], p[2]});
      ok = px[0] > 10 && px[0] < s.width - 10 && px[1] > 10 && px[1] < s.height - 10;
    }
    if (ok) in.push_back(f);
  }
  std::vector<int64_t> out;
  if (static_cast<int>(in.size()) < count) return out;
  for (int i = 0; i < count; ++i) out.push_back(in[static_cast<size_t>(i * (in.size() - 1) / (count - 1))]);
  return out;
}

TEST(Calibrate, SyntheticCamerasWithHalfPixelNoise) {
  for (const CameraSetup& s : setups()) {
    SCOPED_TRACE(s.name);
    const PinholeCamera truth = camera_for(s);
    const auto frames = frames_in_view(truth, s, 10);
    ASSERT_EQ(frames.size(), 10u);
    const auto cs = observe(truth, frames, 0.5);
    // The markers are in the image.
    for (const auto& c : cs) {
      ASSERT_GT(c.pixel[0], 0);
      ASSERT_LT(c.pixel[0], s.width);
      ASSERT_GT(c.pixel[1], 0);
      ASSERT_LT(c.pixel[1], s.height);
    }
    const CalibrationResult r = calibrate(cs);
    const Intrinsics& k = r.camera.intrinsics;
    std::printf(
        "%-22s fx %8.2f (%7.2f) fy %8.2f (%7.2f) cx %7.2f (%6.1f) cy %7.2f (%6.1f) rms %.3f px (DLT %.3f)\n",
        s.name, k.fx, s.k.fx, k.fy, s.k.fy, k.cx, s.k.cx, k.cy, s.k.cy, r.rms_px, r.dlt_rms_px);
    EXPECT_EQ(r.correspondences, static_cast<int>(cs.size()));
    EXPECT_NEAR(k.fx / s.k.fx, 1.0, 0.01);
    EXPECT_NEAR(k.fy / s.k.fy, 1.0, 0.01);
    EXPECT_NEAR(k.cx, s.k.cx, 5.0);
    EXPECT_NEAR(k.cy, s.k.cy, 5.0);
    EXPECT_EQ(k.skew, 0.0);
    // Residuals are the noise: rms of a 2D Gaussian with sigma 0.5 px per axis is ~0.7 px.
    EXPECT_GT(r.rms_px, 0.5);
    EXPECT_LT(r.rms_px, 0.8);
    // The DLT fits 11 parameters (skew free), the refinement 10, so it may fit a little worse.
    EXPECT_LT(r.rms_px, r.dlt_rms_px + 0.01);
    EXPECT_LT(r.max_px, 3.0);
    ASSERT_EQ(r.residuals_px.size(), cs.size());
    // Pose: the camera centre within a few cm (of 6 m), the rotation proper.
    const auto c = r.camera.centre(), ct = truth.centre();
    EXPECT_LT(std::hypot(c[0] - ct[0], c[1] - ct[1], c[2] - ct[2]), 60.0);
    const auto& R = r.camera.R;
    const double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                       R[2] * (R[3] * R[7] - R[4] * R[6]);
    EXPECT_NEAR(det, 1.0, 1e-9);
  }
}

TEST(Calibrate, ExactDataGivesTheCameraBack) {
  for (const CameraSetup& s : setups()) {
    SCOPED_TRACE(s.name);
    const PinholeCamera truth = camera_for(s);
    const CalibrationResult r = calibrate(observe(truth, frames_in_view(truth, s), 0.0));
    const Intrinsics& k = r.camera.intrinsics;
    EXPECT_NEAR(k.fx, s.k.fx, 1e-3 * 1e-3 * s.k.fx);  // float32 3D points: about 1e-6 relative
    EXPECT_NEAR(k.fy, s.k.fy, 1e-6 * s.k.fy);
    EXPECT_NEAR(k.cx, s.k.cx, 1e-3);
    EXPECT_NEAR(k.cy, s.k.cy, 1e-3);
    EXPECT_LT(r.rms_px, 1e-6);
    EXPECT_LT(r.dlt_rms_px, 1e-4);
    for (int i = 0; i < 9; ++i)
      EXPECT_NEAR(r.camera.R[static_cast<size_t>(i)], truth.R[static_cast<size_t>(i)], 1e-8);
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(r.camera.t[static_cast<size_t>(i)], truth.t[static_cast<size_t>(i)], 1e-3);
    // The linear estimate alone is already exact on exact data.
    EXPECT_NEAR(r.dlt.intrinsics.fx, s.k.fx, 1e-3);
    EXPECT_NEAR(r.dlt.intrinsics.skew, 0.0, 1e-3);
  }
}

TEST(Calibrate, SquarePixelsAndSkew) {
  const CameraSetup& s = setups()[0];  // fx = fy
  const auto cs = observe(camera_for(s), frames_in_view(camera_for(s), s), 0.5);
  CalibrationOptions o;
  o.square_pixels = true;
  const CalibrationResult r = calibrate(cs, o);
  EXPECT_EQ(r.camera.intrinsics.fx, r.camera.intrinsics.fy);
  EXPECT_NEAR(r.camera.intrinsics.fx / s.k.fx, 1.0, 0.01);
  // Free skew on a zero-skew camera: estimated near zero.
  o = {};
  o.zero_skew = false;
  const CalibrationResult rs = calibrate(cs, o);
  EXPECT_LT(std::abs(rs.camera.intrinsics.skew), 3.0);
  EXPECT_LE(rs.rms_px, calibrate(cs).rms_px + 1e-9);  // one more parameter cannot fit worse
  // Without refinement the result is the DLT's.
  o = {};
  o.refine = false;
  const CalibrationResult rd = calibrate(cs, o);
  EXPECT_NEAR(rd.rms_px, rd.dlt_rms_px, 0.05);  // only the skew set to 0 differs
}

TEST(Calibrate, DegenerateInputGivesAClearMessage) {
  const PinholeCamera cam = camera_for(setups()[0]);
  auto message = [](std::span<const Correspondence> cs) {
    try {
      calibrate(cs);
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  auto cs = observe(cam, {0}, 0.0);
  EXPECT_NE(message(std::span(cs).first(5)).find("need at least 6 2D-3D correspondences"), std::string::npos)
      << message(std::span(cs).first(5));
  EXPECT_NE(message({}).find("found 0"), std::string::npos);
  // Coplanar points: a planar grid (a calibration board) is not enough for the DLT.
  std::vector<Correspondence> plane;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      Correspondence c;
      c.world = {i * 300.0, j * 200.0, 1000.0};
      c.pixel = cam.project(c.world);
      plane.push_back(c);
    }
  EXPECT_NE(message(plane).find("coplanar or collinear"), std::string::npos) << message(plane);
  // Collinear and coincident points.
  std::vector<Correspondence> line(8), same(8);
  for (int i = 0; i < 8; ++i) {
    line[static_cast<size_t>(i)].world = {i * 100.0, 0, 1000};
    line[static_cast<size_t>(i)].pixel = cam.project(line[static_cast<size_t>(i)].world);
    same[static_cast<size_t>(i)].world = {5, 5, 5};
    same[static_cast<size_t>(i)].pixel = {10, 10};
  }
  EXPECT_NE(message(line).find("coplanar or collinear"), std::string::npos);
  EXPECT_NE(message(same).find("all coincide"), std::string::npos) << message(same);
  // Non-finite values name the correspondence.
  auto bad = cs;
  bad[3].pixel[1] = NAN;
  EXPECT_NE(message(bad).find("correspondence 3 (frame 0, "), std::string::npos) << message(bad);
  bad = cs;
  bad[2].world[0] = INFINITY;
  EXPECT_NE(message(bad).find("non-finite"), std::string::npos);
  CalibrationOptions o;
  o.max_iterations = 0;
  EXPECT_THROW(calibrate(cs, o), InvalidArgument);
}

TEST(Calibrate, JsonHasTheDocumentedKeys) {
  const auto r =
      calibrate(observe(camera_for(setups()[1]), frames_in_view(camera_for(setups()[1]), setups()[1]), 0.5));
  const std::string j = r.to_json();
  for (const char* key : {"\"fx\"", "\"fy\"", "\"cx\"", "\"cy\"", "\"skew\"", "\"R\"", "\"t\"", "\"centre\"",
                          "\"rms_px\"", "\"max_px\"", "\"dlt\"", "\"residuals_px\"", "\"correspondences\""})
    EXPECT_NE(j.find(key), std::string::npos) << key;
}

// Files for read_correspondences and the CLI: the markers of the whole trial projected to a
// DLC CSV (names lower-case, some points missing) and the 3D motion as CSV, TRC and C3D.
struct Files {
  std::filesystem::path dir, dlc, csv, trc, c3d;
};
Files write_files(const PinholeCamera& cam, const std::string& tag) {
  Files f;
  f.dir = testing::temp_dir("calibrate-" + tag);
  const Motion& m = horse();
  std::vector<std::string> names;
  for (const auto& n : m.markers) {
    std::string l = n;
    for (auto& ch : l) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    names.push_back(l);
  }
  Track2D t(m.num_frames, names, m.fps);
  t.likelihood.assign(static_cast<size_t>(m.num_frames) * names.size(), 0.0f);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.5);
  for (int64_t fr = 0; fr < m.num_frames; ++fr)
    for (int k = 0; k < m.num_markers(); ++k) {
      const float* p = m.at(fr, k);
      const auto px = cam.project({p[0], p[1], p[2]});
      float* uv = t.at(fr, k);
      if ((fr + k) % 7 == 0) continue;  // missing in 2D
      uv[0] = static_cast<float>(px[0] + noise(rng));
      uv[1] = static_cast<float>(px[1] + noise(rng));
      t.likelihood[static_cast<size_t>(fr * m.num_markers() + k)] = 0.99f;
    }
  f.dlc = f.dir / "points2d.csv";
  io::write_dlc_csv(t, f.dlc);
  f.csv = f.dir / "points3d.csv";
  f.trc = f.dir / "points3d.trc";
  f.c3d = f.dir / "points3d.c3d";
  io::write_marker_csv(m, f.csv);
  io::write_trc(m, f.trc);
  io::write_c3d(m, f.c3d);
  return f;
}

TEST(ReadCorrespondences, MatchesNamesAndFramesAcrossFormats) {
  const PinholeCamera cam = camera_for(setups()[0]);
  const Files f = write_files(cam, "read");
  const std::vector<int64_t> frames = frames_in_view(cam, setups()[0], 10);
  const int markers = horse().num_markers();
  int expected = 0;
  for (int64_t fr : frames)
    for (int k = 0; k < markers; ++k) expected += (fr + k) % 7 != 0;
  for (const auto& p3 : {f.csv, f.trc, f.c3d}) {
    SCOPED_TRACE(p3.string());
    const auto cs = read_correspondences(f.dlc, p3, frames);
    ASSERT_EQ(static_cast<int>(cs.size()), expected);
    for (const auto& c : cs) {
      // The world point is the trial's marker; the pixel its projection within the noise.
      const auto px = cam.project(c.world);
      EXPECT_LT(std::hypot(px[0] - c.pixel[0], px[1] - c.pixel[1]), 3.0) << c.name;
    }
    // Names come from the 2D file (lower case here) and say the frame.
    EXPECT_EQ(cs.front().name.rfind("frame " + std::to_string(frames[0]) + ", ", 0), 0u) << cs.front().name;
    EXPECT_EQ(cs.front().name.find_first_of("ABCDEFGHIJKLMNOPQRSTUVWXYZ"), std::string::npos);
    const auto r = calibrate(cs);
    EXPECT_NEAR(r.camera.intrinsics.fx / cam.intrinsics.fx, 1.0, 0.01);
  }
  EXPECT_THROW(read_correspondences(f.dlc, f.csv, std::vector<int64_t>{100000}), InvalidArgument);
  EXPECT_THROW(read_correspondences(f.dlc, f.csv, std::vector<int64_t>{-1}), InvalidArgument);
}

TEST(ReadCorrespondences, NoCommonNamesIsAClearError) {
  const auto dir = testing::temp_dir("calibrate-names");
  Track2D t(3, {"nose", "ear"}, 30);
  for (auto& v : t.xy) v = 10;
  io::write_dlc_csv(t, dir / "a.csv");
  io::write_marker_csv(horse(), dir / "b.csv");
  try {
    read_correspondences(dir / "a.csv", dir / "b.csv");
    FAIL() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("no point of"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("nose, ear"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace quadmotion::camera

namespace quadmotion::camera {
namespace {
TEST(CalibrateCli, RecoversTheIntrinsicsFromFiles) {
  const CameraSetup& s = setups()[1];
  const PinholeCamera cam = camera_for(s);
  const Files f = write_files(cam, "cli");
  std::string frames;
  for (int64_t fr : frames_in_view(cam, s, 10)) frames += (frames.empty() ? "" : ",") + std::to_string(fr);
  for (const auto& p3 : {f.csv, f.trc, f.c3d}) {
    SCOPED_TRACE(p3.string());
    const auto r = testing::run_cli("calibrate --points2d " + f.dlc.string() + " --points3d " + p3.string() +
                                    " --frames " + frames + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_NEAR(j["fx"].get<double>() / s.k.fx, 1.0, 0.01);
    EXPECT_NEAR(j["fy"].get<double>() / s.k.fy, 1.0, 0.01);
    EXPECT_NEAR(j["cx"].get<double>(), s.k.cx, 8.0);
    EXPECT_NEAR(j["cy"].get<double>(), s.k.cy, 8.0);
    EXPECT_EQ(j["skew"].get<double>(), 0.0);
    EXPECT_LT(j["rms_px"].get<double>(), 0.8);
    EXPECT_GT(j["correspondences"].get<int>(), 100);
  }
  // All frames of the recording in view: more points, a tighter estimate.
  auto all = testing::run_cli("calibrate --points2d " + f.dlc.string() + " --points3d " + f.c3d.string() +
                              " --square-pixels --json");
  ASSERT_EQ(all.exit_code, 0) << all.err;
  auto j = nlohmann::json::parse(all.out);
  EXPECT_EQ(j["fx"].get<double>(), j["fy"].get<double>());
  // Tables for people.
  auto text = testing::run_cli("calibrate --points2d " + f.dlc.string() + " --points3d " + f.csv.string() +
                               " --frames " + frames);
  ASSERT_EQ(text.exit_code, 0) << text.err;
  for (const char* want : {"fx (px)", "refined", "DLT", "camera centre", "reprojection error: RMS"})
    EXPECT_NE(text.out.find(want), std::string::npos) << want << "\n" << text.out;
}

TEST(CalibrateCli, BadInputIsOneLineAndExitOne) {
  const Files f = write_files(camera_for(setups()[0]), "cli-bad");
  auto r = testing::run_cli("calibrate --points2d " + f.dlc.string() + " --points3d " + f.csv.string() +
                            " --frames 999999");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("frame 999999 is not in both files"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  // Too few correspondences.
  Track2D t(1, {"a", "b", "c"}, 30);  // one frame: 3 correspondences
  for (auto& v : t.xy) v = 10;
  t.likelihood.assign(3, 1.0f);
  io::write_dlc_csv(t, f.dir / "few2d.csv");
  Motion m(2, {"A", "B", "C"}, 30);
  for (size_t i = 0; i < m.xyz.size(); ++i) m.xyz[i] = static_cast<float>(i * 37 % 11);
  io::write_marker_csv(m, f.dir / "few3d.csv");
  r = testing::run_cli("calibrate --points2d " + (f.dir / "few2d.csv").string() + " --points3d " +
                       (f.dir / "few3d.csv").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("need at least 6 2D-3D correspondences"), std::string::npos) << r.err;
  r = testing::run_cli("calibrate --points2d /nonexistent.csv --points3d " + f.csv.string());
  EXPECT_NE(r.exit_code, 0);
}
}  // namespace
}  // namespace quadmotion::camera

namespace quadmotion::camera {
namespace {
// The spread of the estimate over noise draws (40 seeds, 10 frames each): the refinement is
// the maximum-likelihood estimate for Gaussian pixel noise, so this is the precision the
// geometry allows (a horse 3.5-5 m from the camera, 0.5 px noise). Measured: fx, fy rms
// error 0.4-0.7%, worst of 40 draws 1.0-1.6%; cx, cy rms 1.4-5.7 px (the principal point is
// the least determined parameter when the object covers part of the image).
TEST(Calibrate, SpreadOverNoiseDraws) {
  for (const CameraSetup& s : setups()) {
    const PinholeCamera truth = camera_for(s);
    const auto frames = frames_in_view(truth, s, 10);
    ASSERT_EQ(frames.size(), 10u) << s.name;
    double efx = 0, efy = 0, ecx = 0, ecy = 0, mfx = 0, bias = 0;
    const int n = 40;
    for (int seed = 0; seed < n; ++seed) {
      const auto r = calibrate(observe(truth, frames, 0.5, 100 + static_cast<uint32_t>(seed)));
      const auto& k = r.camera.intrinsics;
      efx += std::pow(k.fx / s.k.fx - 1, 2);
      efy += std::pow(k.fy / s.k.fy - 1, 2);
      ecx += std::pow(k.cx - s.k.cx, 2);
      ecy += std::pow(k.cy - s.k.cy, 2);
      mfx = std::max({mfx, std::abs(k.fx / s.k.fx - 1), std::abs(k.fy / s.k.fy - 1)});
      bias += k.fx / s.k.fx - 1;
    }
    efx = std::sqrt(efx / n), efy = std::sqrt(efy / n), ecx = std::sqrt(ecx / n), ecy = std::sqrt(ecy / n);
    std::printf(
        "%-22s over %d draws: rms error fx %.2f%% fy %.2f%% cx %.1f px cy %.1f px; worst fx/fy %.2f%%; "
        "mean fx error %+.2f%%\n",
        s.name, n, 100 * efx, 100 * efy, ecx, ecy, 100 * mfx, 100 * bias / n);
    EXPECT_LT(efx, 0.01) << s.name;
    EXPECT_LT(efy, 0.01) << s.name;
    EXPECT_LT(std::abs(bias / n), 0.003) << s.name;  // unbiased
    EXPECT_LT(ecx, 8.0) << s.name;
    EXPECT_LT(ecy, 8.0) << s.name;
  }
}
}  // namespace
}  // namespace quadmotion::camera
