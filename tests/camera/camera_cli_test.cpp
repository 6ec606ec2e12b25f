// --camera-file on the commands that read 2D input or video: reconstruct (the view fixed by
// the camera, the frames placed in the world), recognize --input2d (the intrinsics), track
// (the image size checked), and one clear line for a missing, malformed or mismatched file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "quadmotion/camera.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace quadmotion::camera {
namespace {

using testing::run_cli;

struct Files {
  std::filesystem::path dir, db, track, camera;
  // Two frames (0 and 1) of the walk from the side camera and from one 3 m below the ground.
  std::filesystem::path two_frames, two_frames_below;
};

// The roles' points of frames [first, first + count) of `m` seen by `camera`, as a DeepLabCut
// CSV with a sidecar stating the 1280x720 image.
void write_track(const Motion& m, const RoleIndices& roles, const PinholeCamera& camera, int64_t first,
                 int64_t count, const std::filesystem::path& path) {
  Track2D t(count, {"head", "root", "heading", "hoof_lf", "hoof_rf", "hoof_lh", "hoof_rh"}, m.fps);
  t.likelihood.assign(static_cast<size_t>(count) * 7, 1.0f);
  for (int64_t f = 0; f < count; ++f) {
    const int ids[7] = {roles.head[0],   roles.root,      roles.heading,  roles.hooves[0],
                        roles.hooves[1], roles.hooves[2], roles.hooves[3]};
    for (int p = 0; p < 7; ++p) {
      const float* q = m.at(first + f, ids[p]);
      const auto px = camera.project({q[0], q[1], q[2]});
      t.at(f, p)[0] = static_cast<float>(px[0]);
      t.at(f, p)[1] = static_cast<float>(px[1]);
    }
  }
  io::TrackSidecar side;
  side.width = 1280, side.height = 720;
  io::write_dlc_csv(t, path, side);
}

// A small database, and a horse outside it walking 4 s past a 1280x720 camera 7 m away,
// its roles projected into a DeepLabCut CSV (30 fps, sidecar with the image size).
const Files& setup() {
  static const Files s = [] {
    Files out;
    out.dir = testing::temp_dir("camera-cli");
    synth::SynthOptions o;
    o.horses = 2;
    o.trials = 1;
    o.seconds = 3.0;
    o.markerset = "horse-vhdc";
    out.db = out.dir / "small.qmdb";
    synth::create_database(o, out.db, true, false);
    synth::SynthOptions w = o;
    w.horses = 4;
    w.seconds = 4.0;
    w.overground = true;
    w.fps = 30;
    const Motion m = synth::generate_trial(w, 3, synth::Gait::kWalk, 1).motion;
    const RoleIndices roles = resolve_roles(builtin_markerset("horse-vhdc"), m);
    const float* a = m.at(0, roles.root);
    const float* b = m.at(m.num_frames - 1, roles.root);
    const std::array<double, 3> mid{0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 1000.0};
    CameraFile file;
    file.camera = PinholeCamera::look_at({1000, 1000, 640, 360}, {mid[0], mid[1] - 7000, 1400}, mid);
    file.width = 1280;
    file.height = 720;
    out.camera = out.dir / "camera.json";
    file.save(out.camera);
    out.track = out.dir / "walk.csv";
    write_track(m, roles, file.camera, 0, m.num_frames, out.track);
    out.two_frames = out.dir / "two.csv";
    write_track(m, roles, file.camera, 0, 2, out.two_frames);
    const PinholeCamera below =
        PinholeCamera::look_at({1000, 1000, 640, 360}, {mid[0], mid[1] - 7000, -3000}, mid);
    out.two_frames_below = out.dir / "two_below.csv";
    write_track(m, roles, below, 0, 2, out.two_frames_below);
    return out;
  }();
  return s;
}

std::string base(const std::string& command) {
  const Files& s = setup();
  return command + " " + s.db.string() + " --input2d " + s.track.string() + " --views-el 0:10:30";
}

TEST(CameraFileCli, ReconstructPlacesTheFramesInTheWorld) {
  const Files& s = setup();
  const auto out = s.dir / "rec.csv";
  const auto r = run_cli(base("reconstruct") + " --camera-file " + s.camera.string() + " -o " + out.string() +
                         " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["input"]["units"], "normalised");
  ASSERT_TRUE(j.contains("world")) << r.out;
  const double h = j["world"]["mean_heading_deg"].get<double>();
  EXPECT_LT(std::min(h, 360 - h), 15.0) << h;  // the horse walks along +X
  EXPECT_TRUE(j["view_confidence"].contains("spread_deg"));
  std::ifstream csv(out);
  std::string header;
  std::getline(csv, header);
  EXPECT_NE(header.find(",root_x,root_y,root_z,heading"), std::string::npos) << header;
  // The text summary names the world path and the view confidence.
  const auto t = run_cli(base("reconstruct") + " --camera-file " + s.camera.string() + " -o " + out.string());
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.out.find("world path (camera file): root from ("), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("view confidence: "), std::string::npos) << t.out;
}

TEST(CameraFileCli, WithersHeightNeedsTheCameraFile) {
  const Files& s = setup();
  const auto out = s.dir / "rec_withers.csv";
  const auto r = run_cli(base("reconstruct") + " --camera-file " + s.camera.string() +
                         " --withers-height 1400 -o " + out.string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto bad = run_cli(base("reconstruct") + " --withers-height 1400 -o " + out.string());
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("needs a camera (--camera-file)"), std::string::npos) << bad.err;
  EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
}

// A view estimate that puts the camera below the ground is refused: two frames from a camera
// 3 m below the ground (the true elevation from the withers about -32 degrees), against the
// same two frames from the side camera 1.4 m above it (accepted); as pixels of unknown scale
// (orthographic: the elevation rule) and with the intrinsics (pinhole: the depth rule).
TEST(CameraFileCli, ACameraBelowTheGroundIsRefused) {
  const Files& s = setup();
  const auto out = s.dir / "two_rec.csv";
  const std::string db = "reconstruct " + s.db.string() + " --views-el 0:10:30 -o " + out.string();
  for (const std::string camera : {"", " --camera pinhole --fx 1000 --fy 1000 --cx 640 --cy 360"}) {
    const auto ok = run_cli(db + camera + " --input2d " + s.two_frames.string() + " --json");
    ASSERT_EQ(ok.exit_code, 0) << ok.err;
    const auto j = nlohmann::json::parse(ok.out);
    std::printf("side camera, 2 frames%s: elevation %.1f\n", camera.c_str(),
                j["mean_view"]["elevation"].get<double>());
    std::filesystem::remove(out);
    const auto bad = run_cli(db + camera + " --input2d " + s.two_frames_below.string());
    EXPECT_EQ(bad.exit_code, 1) << bad.out;
    EXPECT_NE(bad.err.find("two_below.csv: the estimated view (elevation -"), std::string::npos) << bad.err;
    EXPECT_NE(bad.err.find(camera.empty() ? "below the ground (elevation below -5 deg); refused"
                                          : " mm below the ground; refused"),
              std::string::npos)
        << bad.err;
    EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << "no output for a refused input";
    std::printf("%s", bad.err.c_str());
  }
}

// The rule: withers + depth x sin(elevation) < 0 with a depth, elevation below -5 degrees
// orthographic.
TEST(CameraBelowGround, Rule) {
  using reconstruction::check_camera_above_ground;
  using reconstruction::View;
  EXPECT_FALSE(check_camera_above_ground(View{90, -10}, 1400, 7000).below);  // 1400 - 1216 mm
  const auto g = check_camera_above_ground(View{90, -12}, 1400, 7000);       // 1400 - 1455 mm
  EXPECT_TRUE(g.below);
  EXPECT_NEAR(g.camera_height_mm, 1400 - 7000 * std::sin(12 * M_PI / 180), 1e-6);
  EXPECT_NE(g.message.find("55 mm below the ground"), std::string::npos) << g.message;
  EXPECT_FALSE(check_camera_above_ground(View{90, -4}, 1400, std::nan("")).below);
  EXPECT_TRUE(check_camera_above_ground(View{90, -6}, 1400, std::nan("")).below);
  EXPECT_FALSE(check_camera_above_ground(View{90, 30}, 1400, 7000).below);
}

TEST(CameraFileCli, RecognizeTakesTheIntrinsics) {
  const Files& s = setup();
  const auto r = run_cli(base("recognize") + " --camera-file " + s.camera.string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("walk"), std::string::npos) << r.out;
}

TEST(CameraFileCli, BadFilesAreOneLineNamingFileAndKey) {
  const Files& s = setup();
  const auto out = (s.dir / "x.csv").string();
  auto one_line = [](const testing::CommandResult& r) {
    return std::count(r.err.begin(), r.err.end(), '\n') == 1;
  };
  auto r = run_cli(base("reconstruct") + " --camera-file " + (s.dir / "none.json").string() + " -o " + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "quadmotion: " + (s.dir / "none.json").string() + ": cannot open the camera file\n");
  auto j = nlohmann::json::parse(CameraFile::load(s.camera).to_json());
  j["intrinsics"].erase("cy");
  const auto bad = s.dir / "bad.json";
  std::ofstream(bad) << j.dump();
  for (const char* cmd : {"reconstruct", "recognize"}) {
    r = run_cli(base(cmd) + " --camera-file " + bad.string() +
                (std::string(cmd) == "reconstruct" ? " -o " + out : ""));
    EXPECT_EQ(r.exit_code, 1) << cmd;
    EXPECT_EQ(r.err, "quadmotion: " + bad.string() + ": key 'intrinsics.cy': missing (expected a number)\n")
        << cmd;
  }
  r = run_cli(base("reconstruct") + " --camera-file " + s.camera.string() + " --fx 900 -o " + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--camera-file gives the camera; leave out --camera, --fx"), std::string::npos)
      << r.err;
  EXPECT_TRUE(one_line(r)) << r.err;
  // A camera for another image size than the track's sidecar states.
  CameraFile other = CameraFile::load(s.camera);
  other.width = 1920, other.height = 1080;
  const auto big = s.dir / "big.json";
  other.save(big);
  r = run_cli(base("reconstruct") + " --camera-file " + big.string() + " -o " + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--camera-file " + big.string() + " is for 1920x1080 images, but " + s.track.string() +
                       " states 1280x720"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(one_line(r)) << r.err;
  r = run_cli("reconstruct " + s.db.string() + " --from-trial 1 --camera-file " + s.camera.string() + " -o " +
              out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--camera-file describes the camera of an --input2d file, not --from-trial"),
            std::string::npos)
      << r.err;
}

TEST(CameraFileCli, TrackChecksTheImageSize) {
  const Files& s = setup();
  const auto v = s.dir / "walk.mp4";
  auto r = run_cli("track --render " + v.string() + " --seconds 1 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto cam = s.dir / "walk.camera.json";
  const CameraFile rendered = CameraFile::load(cam);  // the render's camera file reads back
  EXPECT_EQ(rendered.width, 640);
  EXPECT_EQ(rendered.height, 360);
  const auto tracks = s.dir / "tracks.csv";
  r = run_cli("track " + v.string() + " --keyframes " + (s.dir / "walk.keyframes.json").string() + " -o " +
              tracks.string() + " --camera-file " + cam.string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["camera_file"], cam.string());
  r = run_cli("track " + v.string() + " --keyframes " + (s.dir / "walk.keyframes.json").string() + " -o " +
              tracks.string() + " --camera-file " + s.camera.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("track: --camera-file " + s.camera.string() + ": key 'image_size' is 1280x720, but " +
                       v.string() + " is 640x360"),
            std::string::npos)
      << r.err;
}

}  // namespace
}  // namespace quadmotion::camera
