// `quadmotion track`: track markers in a video into a DeepLabCut CSV (and render synthetic
// test videos with ground truth: --render).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "quadmotion/camera.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/synth.hpp"
#include "quadmotion/video.hpp"

namespace quadmotion::cli {
namespace {

struct TrackArgs {
  std::string video, keyframes, out, preview, preview_png, detector = "blob";
  int64_t preview_png_frame = 0;
  bool json = false, no_repairs = false;
  video::TrackOptions options;
  // --render
  std::string render, gait = "walk", markerset = "horse-vhdc", size = "640x360";
  std::string camera_file;  // the camera that filmed VIDEO (docs/camera.md): checked, recorded
  int horse = 0, take = 1, keyframe_every = 0;
  uint64_t seed = 1;
  double seconds = 4.0, input_fps = 0;
  video::RenderOptions render_options;
};

void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text << "\n";
  if (!out) throw Error(path.string() + ": cannot write");
}

// Renders a synthetic trial and writes the video plus its ground truth beside it:
// <stem>.truth2d.csv (DLC, parts = markers, visible samples only), <stem>.truth3d.csv (marker CSV,
// mm), <stem>.keyframes.json (each role at the first frame its marker is visible, plus every
// --keyframe-every frames, from the truth), <stem>.camera.json.
void run_render(TrackArgs& a) {
  auto& ro = a.render_options;
  if (std::sscanf(a.size.c_str(), "%dx%d", &ro.width, &ro.height) != 2)
    throw InvalidArgument("--size must be WIDTHxHEIGHT, found '" + a.size + "'");
  ro.seed = a.seed;
  std::string error;
  if (!ro.IsValid(&error)) throw InvalidArgument(error);
  if (!(a.seconds > 0 && a.seconds <= 600))
    throw InvalidArgument(fmt::format("--seconds must be in (0, 600], found {:g}", a.seconds));
  synth::SynthOptions so;
  so.seed = a.seed;
  so.markerset = a.markerset;
  so.horses = std::max(5, a.horse + 1);
  const Motion motion = synth::video_motion(so, a.horse, synth::parse_gait(a.gait), a.take, a.seconds, ro);
  const std::filesystem::path out = a.render;
  Progress progress("render", static_cast<int64_t>(motion.num_frames / ro.step()));
  const video::GroundTruth gt = video::render_video(motion, ro, out, &progress);
  progress.finish();
  auto beside = [&](const std::string& suffix) {
    auto p = out;
    p.replace_filename(out.stem().string() + suffix);
    return p;
  };
  io::TrackSidecar side;
  side.width = ro.width, side.height = ro.height, side.video = out.string();
  side.generator = "quadmotion track --render";
  io::write_dlc_csv(gt.to_track(true), beside(".truth2d.csv"), side);
  io::write_marker_csv(gt.to_motion(), beside(".truth3d.csv"));
  write_text(beside(".keyframes.json"), video::keyframes_to_json(gt.first_keyframes(a.keyframe_every)));
  // A camera file (docs/camera.md; `reconstruct --camera-file` reads it) plus the
  // weak-perspective scale a reconstruction needs (mm per normalised image unit): the withers'
  // mean depth, which `reconstruct --camera pinhole --scale` takes for a calibrated camera.
  camera::CameraFile file;
  file.camera = gt.camera, file.width = ro.width, file.height = ro.height;
  auto cj = nlohmann::json::parse(file.to_json());
  cj["withers_depth_mm"] = gt.mean_depth("root");
  write_text(beside(".camera.json"), cj.dump(2));
  if (a.json) {
    nlohmann::json j;
    j["video"] = out.string();
    j["frames"] = gt.frames, j["fps"] = gt.fps, j["width"] = gt.width, j["height"] = gt.height;
    j["visible_fraction"] = gt.visible_fraction();
    j["truth2d"] = beside(".truth2d.csv").string(), j["truth3d"] = beside(".truth3d.csv").string();
    j["keyframes"] = beside(".keyframes.json").string(), j["camera"] = cj;
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf(
      "%s: %lld frames %dx%d at %g fps, %s %s (horse %d, take %d, seed %llu), %.1f%% of marker samples "
      "visible\n",
      out.string().c_str(), static_cast<long long>(gt.frames), gt.width, gt.height, gt.fps, a.gait.c_str(),
      a.markerset.c_str(), a.horse, a.take, static_cast<unsigned long long>(a.seed),
      100 * gt.visible_fraction());
  std::printf("camera fx %.1f fy %.1f cx %.1f cy %.1f; truth: %s, %s, %s; camera file %s\n",
              gt.camera.intrinsics.fx, gt.camera.intrinsics.fy, gt.camera.intrinsics.cx,
              gt.camera.intrinsics.cy, beside(".truth2d.csv").string().c_str(),
              beside(".truth3d.csv").string().c_str(), beside(".keyframes.json").string().c_str(),
              beside(".camera.json").string().c_str());
}

void run_track(TrackArgs& a) {
  if (!a.render.empty()) {
    run_render(a);
    if (a.video.empty()) return;
  }
  if (a.video.empty()) throw InvalidArgument("track: give a VIDEO to track (or --render OUT.mp4)");
  if (a.out.empty()) throw InvalidArgument("track: -o TRACKS.csv is required");
  a.options.detect.detector = video::parse_detector(a.detector);
  if (a.no_repairs) a.options.stitch = a.options.repair_order = false;
  std::string error;
  if (!a.options.IsValid(&error)) throw InvalidArgument(error);
  std::vector<video::KeyFrame> keys;
  if (!a.keyframes.empty()) keys = video::read_keyframes(a.keyframes);
  std::optional<camera::CameraFile> cf;  // read before the work: a bad file fails at once
  if (!a.camera_file.empty()) cf = camera::CameraFile::load(a.camera_file);
  video::TrackIO io;
  io.preview = a.preview, io.preview_png = a.preview_png, io.preview_png_frame = a.preview_png_frame;
  // The frame count from the container is an estimate; the bar only needs to be close.
  Progress progress("track", std::max<int64_t>(1, video::video_frame_count(a.video)));
  video::TrackResult res = video::track_video(a.video, a.options, keys, io, &progress);
  progress.finish();
  auto& s = res.summary;
  if (cf) {
    // The camera must be the one of this video: a file for another image size is refused.
    if (cf->width > 0 && (cf->width != s.width || cf->height != s.height))
      throw InvalidArgument(fmt::format("track: --camera-file {}: key 'image_size' is {}x{}, but {} is {}x{}",
                                        a.camera_file, cf->width, cf->height, a.video, s.width, s.height));
  }
  if (a.input_fps > 0) {
    // The video's rate given by hand: it wins over the container's (whose "none, 30 assumed"
    // warning no longer applies), with a warning when the container states another.
    if (std::erase_if(s.warnings, [](const std::string& w) { return w.find("no frame rate") != w.npos; }) ==
            0 &&
        std::abs(s.fps - a.input_fps) > 5e-3 * a.input_fps)
      s.warnings.push_back(
          fmt::format("the video states {:g} fps, --input-fps {:g} wins", s.fps, a.input_fps));
    s.fps = res.roles.fps = a.input_fps;
  } else if (!(a.input_fps >= 0) || !std::isfinite(a.input_fps)) {
    throw InvalidArgument(fmt::format("track: --input-fps must be > 0, found {:g}", a.input_fps));
  }
  // The rate, image size and video go into the sidecar TRACKS.csv.json (docs/formats.md),
  // which the 2D readers pick up.
  io::TrackSidecar side;
  side.width = s.width, side.height = s.height, side.video = s.source, side.generator = "quadmotion track";
  io::write_dlc_csv(res.roles, a.out, side);
  if (a.json) {
    auto j = nlohmann::json::parse(s.to_json());
    if (!a.camera_file.empty()) j["camera_file"] = a.camera_file;
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  if (!a.camera_file.empty())
    std::printf("camera %s matches the video (%dx%d); give it to reconstruct/recognize as --camera-file\n",
                a.camera_file.c_str(), s.width, s.height);
  std::printf(
      "%s: %lld frames %dx%d at %g fps, %lld tracks, %.1f detections per frame, %lld ambiguous associations, "
      "%lld re-acquisitions; roles: %lld stitched, %lld fore/hind order repairs\n",
      s.source.c_str(), static_cast<long long>(s.frames), s.width, s.height, s.fps,
      static_cast<long long>(s.tracks), s.detections_per_frame, static_cast<long long>(s.ambiguous),
      static_cast<long long>(s.reacquired), static_cast<long long>(s.stitched),
      static_cast<long long>(s.order_repairs));
  std::printf("%.2f s, %.1f frames/s (decode %.2f s, detect %.2f s, flow %.2f s, assign %.2f s)\n", s.seconds,
              s.frames_per_second, s.decode_seconds, s.detect_seconds, s.flow_seconds, s.assign_seconds);
  if (!s.roles.empty()) {
    std::printf("%-8s %8s %8s %8s %7s %s\n", "role", "present", "detected", "coasted", "reassig", "tracks");
    for (const auto& r : s.roles) {
      std::string ids;
      for (int t : r.tracks) ids += (ids.empty() ? "" : ",") + std::to_string(t);
      std::printf("%-8s %8lld %8lld %8lld %7d %s\n", r.role.c_str(), static_cast<long long>(r.present),
                  static_cast<long long>(r.detected), static_cast<long long>(r.coasted), r.reassignments,
                  ids.c_str());
    }
  } else {
    std::printf("no key frames: %d tracks written as track_<id>\n", res.roles.num_points());
  }
  for (const auto& w : s.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  std::printf("wrote %s%s%s\n", a.out.c_str(), a.preview.empty() ? "" : (", " + a.preview).c_str(),
              a.preview_png.empty() ? "" : (", " + a.preview_png).c_str());
}

}  // namespace

void add_track_command(CLI::App& app) {
  auto a = std::make_shared<TrackArgs>();
  auto& o = a->options;
  CLI::App* cmd = app.add_subcommand("track",
                                     "Track bright markers in a video into a DeepLabCut CSV (roles from key "
                                     "frames); --render makes a test video");
  cmd->add_option("VIDEO", a->video, "Video file to track (any FFmpeg-readable format)");
  cmd->add_option(
      "--keyframes", a->keyframes,
      "Key-frame JSON [{\"frame\": 0, \"role\": \"head\", \"x\": 312.5, \"y\": 140}, ...]; roles: head, "
      "root, heading, hoof_lf, hoof_rf, hoof_lh, hoof_rh");
  cmd->add_option("-o,--output", a->out, "Tracks CSV to write (DeepLabCut layout, parts = roles)");
  cmd->add_option("--preview", a->preview, "Overlay video with the tracks drawn (.mp4 or .avi)");
  cmd->add_option("--camera-file", a->camera_file,
                  "the calibrated camera of VIDEO (JSON, docs/camera.md): its image size is checked against "
                  "the video's and the file named in the summary");
  cmd->add_option("--preview-png", a->preview_png, "One overlay frame as PNG");
  cmd->add_option("--preview-frame", a->preview_png_frame, "Frame of --preview-png")->capture_default_str();
  cmd->add_option("--detector", a->detector, "blob (threshold + connected components) or mser")
      ->capture_default_str();
  cmd->add_option("--threshold", o.detect.threshold, "Grey level a marker pixel exceeds")
      ->capture_default_str();
  cmd->add_option("--min-area", o.detect.min_area, "Smallest marker area (pixels)")->capture_default_str();
  cmd->add_option("--max-area", o.detect.max_area, "Largest marker area (pixels)")->capture_default_str();
  cmd->add_option("--min-circularity", o.detect.min_circularity, "Smallest 4 pi A / P^2")
      ->capture_default_str();
  cmd->add_option("--gate", o.gate_px, "Association gate in pixels (0 = 6% of the width)")
      ->capture_default_str();
  cmd->add_option("--max-coast", o.max_coast_frames, "Frames a track coasts without a detection")
      ->capture_default_str();
  cmd->add_flag("--no-repairs", a->no_repairs,
                "Leave role tracks as labelled: no stitching of ended tracks, no fore/hind ordering repair");
  cmd->add_flag("--json", a->json, "Print the summary as JSON (keys in docs/video.md)");
  cmd->add_option("--input-fps", a->input_fps,
                  "frame rate of VIDEO, Hz (default: the container's; wins over it with a warning)");
  auto* r = cmd->add_option("--render", a->render,
                            "Render a synthetic test video to this file (plus .truth2d.csv, .truth3d.csv, "
                            ".keyframes.json, .camera.json beside it); tracks it too when VIDEO is given");
  cmd->add_option("--gait", a->gait, "--render: gait")->capture_default_str()->needs(r);
  cmd->add_option("--horse", a->horse, "--render: horse index (0-based)")->capture_default_str()->needs(r);
  cmd->add_option("--take", a->take, "--render: trial number (1-based)")->capture_default_str()->needs(r);
  cmd->add_option("--seed", a->seed, "--render: synthetic seed")->capture_default_str()->needs(r);
  cmd->add_option("--seconds", a->seconds, "--render: duration (s)")->capture_default_str()->needs(r);
  cmd->add_option("--size", a->size, "--render: WIDTHxHEIGHT")->capture_default_str()->needs(r);
  cmd->add_option("--keyframe-every", a->keyframe_every,
                  "--render: key frames from the truth every this many frames too (0 = one per role, at the "
                  "first frame its marker is visible)")
      ->capture_default_str()
      ->needs(r);
  cmd->add_option("--fps", a->render_options.fps, "--render: frame rate")->capture_default_str()->needs(r);
  cmd->add_option("--markerset", a->markerset, "--render: horse-vhdc or horse14")
      ->capture_default_str()
      ->needs(r);
  cmd->add_option("--noise", a->render_options.noise_sigma, "--render: sensor noise (grey levels)")
      ->capture_default_str()
      ->needs(r);
  cmd->callback([a] { run_track(*a); });
}

}  // namespace quadmotion::cli
