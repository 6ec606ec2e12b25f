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

// frames_in_view(cam, s, 10) as the CLI's --frames list, "174,228,...".
std::string frame_list(const PinholeCamera& cam, const CameraSetup& s) {
  std::string out;
  for (int64_t fr : frames_in_view(cam, s, 10)) out += (out.empty() ? "" : ",") + std::to_string(fr);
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
  const std::string frames = frame_list(cam, s);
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
    double efx = 0, efy = 0, ecx = 0, ecy = 0, mfx = 0, bias = 0, ufx = 0, ucx = 0;
    const int n = 40;
    for (int seed = 0; seed < n; ++seed) {
      const auto r = calibrate(observe(truth, frames, 0.5, 100 + static_cast<uint32_t>(seed)));
      const auto& k = r.camera.intrinsics;
      ufx += std::pow(r.uncertainty.fx / s.k.fx, 2);
      ucx += std::pow(r.uncertainty.cx, 2);
      efx += std::pow(k.fx / s.k.fx - 1, 2);
      efy += std::pow(k.fy / s.k.fy - 1, 2);
      ecx += std::pow(k.cx - s.k.cx, 2);
      ecy += std::pow(k.cy - s.k.cy, 2);
      mfx = std::max({mfx, std::abs(k.fx / s.k.fx - 1), std::abs(k.fy / s.k.fy - 1)});
      bias += k.fx / s.k.fx - 1;
    }
    efx = std::sqrt(efx / n), efy = std::sqrt(efy / n), ecx = std::sqrt(ecx / n), ecy = std::sqrt(ecy / n);
    ufx = std::sqrt(ufx / n), ucx = std::sqrt(ucx / n);
    // The reported uncertainty (covariance from the Jacobian) is the spread over the draws:
    // with 40 draws the empirical rms itself varies by ~11% (1/sqrt(2*40)).
    std::printf("%-22s reported sd fx %.2f%% cx %.1f px; observed rms fx %.2f%% cx %.1f px\n", s.name,
                100 * ufx, ucx, 100 * efx, ecx);
    EXPECT_NEAR(ufx / efx, 1.0, 0.35) << s.name;
    EXPECT_NEAR(ucx / ecx, 1.0, 0.35) << s.name;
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

namespace quadmotion::camera {
namespace {

// The message of calibrate() on `cs` ("no error" when it succeeds).
std::string refusal(std::span<const Correspondence> cs, const CalibrationOptions& o = {}) {
  try {
    calibrate(cs, o);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "no error";
}

// 7 markers from 7 frames at 0.5 px noise: the DLT and the refinement give a camera, but the
// focal length is not determined (fx 876 against 1000 in the example); the
// covariance says so and the calibration is refused.
TEST(CalibrateRefuses, AnUncertainFocalLength) {
  const CameraSetup& s = setups()[1];
  const PinholeCamera cam = camera_for(s);
  const auto frames = frames_in_view(cam, s, 10);
  const auto all = observe(cam, frames, 0.5);
  const size_t markers = all.size() / frames.size();
  std::vector<Correspondence> cs;
  for (size_t k = 0; k < 7; ++k) cs.push_back(all[k * markers + (k * 2) % markers]);  // frame k, marker 2k
  const std::string m = refusal(cs);
  EXPECT_EQ(m.rfind("quadmotion: calibrate: the focal length is not determined: fx ", 0), 0u) << m;
  EXPECT_NE(m.find("% > the limit of 5%, --max-focal-uncertainty); use more frames"), std::string::npos) << m;
  // The same points pass with a loose enough limit, and then report the uncertainty.
  CalibrationOptions loose;
  loose.max_focal_uncertainty = 10;
  const auto r = calibrate(cs, loose);
  EXPECT_GT(r.uncertainty.fx / r.camera.intrinsics.fx, 0.05);
  // Ten frames of the same camera: within the limit.
  const auto good = calibrate(observe(cam, frames, 0.5));
  EXPECT_LT(good.uncertainty.fx / good.camera.intrinsics.fx, 0.02);
  EXPECT_GT(good.uncertainty.fx, 0.0);
  EXPECT_GT(good.dlt_condition, 0.0);
  EXPECT_NEAR(good.sigma_px, 0.5, 0.1);  // the noise per coordinate
}

// Points behind the camera: projective geometry fits them (u = fx x/z + cx holds for z < 0),
// so the DLT succeeds, but a real camera cannot see them; the reprojection error is not
// finite and the calibration is refused.
TEST(CalibrateRefuses, PointsBehindTheCamera) {
  const CameraSetup& s = setups()[0];
  const PinholeCamera cam = camera_for(s);
  auto cs = observe(cam, frames_in_view(cam, s, 3), 0.0);
  const auto c = cam.centre();
  for (int i = 0; i < 4; ++i) {
    Correspondence b = cs[static_cast<size_t>(i * 5)];
    // The point mirrored through the camera centre: same image ray, negative depth.
    for (int a = 0; a < 3; ++a)
      b.world[static_cast<size_t>(a)] = 2 * c[static_cast<size_t>(a)] - b.world[static_cast<size_t>(a)];
    const auto& R = cam.R;
    double xc[3];
    for (int r = 0; r < 3; ++r)
      xc[r] = R[static_cast<size_t>(3 * r)] * b.world[0] + R[static_cast<size_t>(3 * r + 1)] * b.world[1] +
              R[static_cast<size_t>(3 * r + 2)] * b.world[2] + cam.t[static_cast<size_t>(r)];
    ASSERT_LT(xc[2], 0);
    b.pixel = {s.k.fx * xc[0] / xc[2] + s.k.cx, s.k.fy * xc[1] / xc[2] + s.k.cy};
    cs.push_back(b);
  }
  const std::string m = refusal(cs);
  EXPECT_EQ(
      m, "quadmotion: calibrate: the solution is degenerate: 4 of " + std::to_string(cs.size()) +
             " points lie behind the estimated camera (reprojection error not finite); the correspondences "
             "do not determine the camera (check the point names and frames)")
      << m;
}

TEST(CalibrateRefuses, AnInvalidUncertaintyLimit) {
  CalibrationOptions o;
  o.max_focal_uncertainty = 0;
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_EQ(error, "max_focal_uncertainty must be > 0, found 0");
}

// The CLI on files the test writes: the names that matched (and not) on stderr, the
// uncertainty in the table and the JSON, a refusal with exit code 1 and one message line.
TEST(CalibrateCli, ListsNamesAndRefusesWithExitOne) {
  const CameraSetup& s = setups()[1];
  const PinholeCamera cam = camera_for(s);
  const auto dir = testing::temp_dir("calibrate-names-cli");
  const Motion& m = horse();
  const auto frames = frames_in_view(cam, s, 10);
  // 2D: the first 7 markers plus "tail" (not in 3D); 3D: every marker.
  std::vector<std::string> names(m.markers.begin(), m.markers.begin() + 7);
  names.push_back("tail");
  Track2D t(m.num_frames, names, m.fps);
  t.likelihood.assign(static_cast<size_t>(m.num_frames) * names.size(), 0.99f);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.5);
  for (int64_t fr = 0; fr < m.num_frames; ++fr)
    for (int k = 0; k < 8; ++k) {
      const float* p = m.at(fr, k == 7 ? 0 : k);
      const auto px = cam.project({p[0], p[1], p[2]});
      t.at(fr, k)[0] = static_cast<float>(px[0] + noise(rng));
      t.at(fr, k)[1] = static_cast<float>(px[1] + noise(rng));
    }
  const auto p2 = dir / "points2d.csv", p3 = dir / "points3d.csv";
  io::write_dlc_csv(t, p2);
  io::write_marker_csv(m, p3);
  std::string all;
  for (int64_t fr : frames) all += (all.empty() ? "" : ",") + std::to_string(fr);
  auto r = testing::run_cli("calibrate --points2d " + p2.string() + " --points3d " + p3.string() +
                            " --frames " + all + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string matched;
  for (int k = 0; k < 7; ++k) matched += (k ? ", " : "") + m.markers[static_cast<size_t>(k)];
  EXPECT_NE(r.err.find("names matched (7): " + matched + "\n"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("only in " + p2.string() + " (1): tail\n"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("only in " + p3.string() + " (" + std::to_string(m.num_markers() - 7) +
                       "): " + m.markers[7]),
            std::string::npos)
      << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["names"]["matched"].size(), 7u);
  EXPECT_EQ(j["names"]["only_2d"], nlohmann::json::array({"tail"}));
  for (const char* k : {"fx", "fy", "cx", "cy"}) {
    EXPECT_GT(j["uncertainty"][k].get<double>(), 0.0) << k;
    EXPECT_LT(j["uncertainty"][k].get<double>(), 20.0) << k;
  }
  // The table has the uncertainty row.
  r = testing::run_cli("calibrate --points2d " + p2.string() + " --points3d " + p3.string() + " --frames " +
                       all);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("+- 1 sd"), std::string::npos) << r.out;
  // One frame of 7 head and neck points (nearly a line): the DLT puts points behind the
  // camera (the "RMS inf px, exit 0"); refused, exit 1, the names still listed, one
  // error line.
  r = testing::run_cli("calibrate --points2d " + p2.string() + " --points3d " + p3.string() + " --frames " +
                       std::to_string(frames[4]));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("names matched (7)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("quadmotion: calibrate: the solution is degenerate: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(" of 7 points lie behind the estimated camera (reprojection error not finite)"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 4) << r.err;  // 3 name lines + the error
  EXPECT_TRUE(r.out.empty()) << r.out;
}

}  // namespace
}  // namespace quadmotion::camera

namespace quadmotion::camera {
namespace {
// `calibrate -o` writes the camera file the readers take; its camera is the calibration's.
TEST(CalibrateCli, WritesACameraFile) {
  const CameraSetup& s = setups()[0];
  const PinholeCamera cam = camera_for(s);
  const Files f = write_files(cam, "cli-out");
  const std::string frames = frame_list(cam, s);
  const auto out = f.dir / "camera.json";
  auto r = testing::run_cli("calibrate --points2d " + f.dlc.string() + " --points3d " + f.c3d.string() +
                            " --frames " + frames + " -o " + out.string() + " --image-size 1280x720 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const CameraFile file = CameraFile::load(out);
  EXPECT_EQ(file.width, 1280);
  EXPECT_EQ(file.height, 720);
  EXPECT_EQ(file.camera.intrinsics.fx, j["fx"].get<double>());
  EXPECT_EQ(file.camera.intrinsics.cy, j["cy"].get<double>());
  EXPECT_EQ(file.camera.t[2], j["t"][2].get<double>());
  EXPECT_EQ(j["camera_file"], out.string());
  EXPECT_NEAR(file.camera.intrinsics.fx / s.k.fx, 1.0, 0.01);
  const auto c = file.camera.centre(), ct = cam.centre();
  EXPECT_LT(std::hypot(c[0] - ct[0], c[1] - ct[1], c[2] - ct[2]), 60.0);
  // Without --image-size the size is null, and the CLI says how to record it.
  r = testing::run_cli("calibrate --points2d " + f.dlc.string() + " --points3d " + f.c3d.string() +
                       " --frames " + frames + " --camera-out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("wrote " + out.string() + " (image_size null: pass --image-size WxH to record it)"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(CameraFile::load(out).width, 0);
  r = testing::run_cli("calibrate --points2d " + f.dlc.string() + " --points3d " + f.c3d.string() +
                       " --image-size 1280 -o " + out.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(
      r.err.find("calibrate: --image-size: expected WIDTHxHEIGHT in pixels, e.g. 1280x720, found '1280'"),
      std::string::npos)
      << r.err;
}
}  // namespace
}  // namespace quadmotion::camera
