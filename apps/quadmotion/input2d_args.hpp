// The 2D-input options shared by `reconstruct` and `recognize --input2d|--from-trial`:
// a 2D file (DeepLabCut or generic CSV, a keypoint map, a camera model) or a database trial
// projected synthetically at a view; and the multi-view index options.
#pragma once

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <filesystem>
#include <optional>
#include <string>

#include "quadmotion/camera.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/prepare.hpp"
#include "quadmotion/reconstruction.hpp"

namespace quadmotion::cli {

// The rate taken for a 2D file that states none (DeepLabCut CSV without a sidecar) when
// --input-fps is not given; a warning says so.
inline constexpr double kAssumedInputFps = 30.0;

struct Input2DArgs {
  std::string input2d, from_trial, map, camera = "ortho", views_az = "0:10:350", views_el = "0:10:90",
                                        exclude;
  std::string markerset;
  std::string noise_model = "none";  // synthetic input: none or dlc (DeepLabCut-like errors)
  std::string individual;            // multi-animal DeepLabCut: the animal to use
  std::string camera_file;           // a calibrated camera (quadmotion calibrate -o; docs/camera.md)
  double az = 90, el = 0, noise = 0, drop = 0, likelihood = 0, fx = 0, fy = 0, cx = 0, cy = 0,
         pixels_per_mm = 0, fps = 30, input_fps = 0;
  uint64_t seed = 1;
};

// `common` = false leaves out --fps, --markerset and --exclude (for a command that has its own).
inline void add_input2d_options(CLI::App* cmd, Input2DArgs& a, bool common = true) {
  cmd->add_option("--input2d", a.input2d,
                  "2D keypoint file: DeepLabCut CSV or .h5 (labelled or predicted) or 2D CSV");
  cmd->add_option("--individual", a.individual, "multi-animal DeepLabCut --input2d: use this individual");
  cmd->add_option("--from-trial", a.from_trial,
                  "synthetic 2D input: this database trial (name or id) projected at --az/--el");
  cmd->add_option("--az", a.az, "azimuth of the synthetic view, degrees (90 = the animal's left side)")
      ->capture_default_str();
  cmd->add_option("--el", a.el, "elevation of the synthetic view, degrees (90 = from above)")
      ->capture_default_str();
  cmd->add_option("--noise", a.noise, "synthetic input: Gaussian noise per image coordinate, mm")
      ->capture_default_str();
  cmd->add_option("--drop", a.drop, "synthetic input: probability that a point is missing")
      ->capture_default_str();
  cmd->add_option("--seed", a.seed, "synthetic input: random seed")->capture_default_str();
  cmd->add_option(
         "--noise-model", a.noise_model,
         "synthetic input: none (--noise, --drop) or dlc (DeepLabCut-like: 15 fps, pixels of unknown "
         "scale, jitter, dropouts with low likelihood, left/right leg swaps; docs/recognition2d.md)")
      ->capture_default_str();
  cmd->add_option(
      "--map", a.map,
      "keypoint map: horse-dlc, roles or a JSON file (default: roles if the file uses role names, "
      "else horse-dlc)");
  cmd->add_option("--likelihood", a.likelihood, "DeepLabCut predictions below this likelihood are missing")
      ->capture_default_str();
  cmd->add_option("--camera", a.camera, "ortho or pinhole")->capture_default_str();
  cmd->add_option("--camera-file", a.camera_file,
                  "--input2d seen by this calibrated camera (JSON from `quadmotion calibrate -o`; "
                  "docs/camera.md): its intrinsics, and its pose for the view and the root's world path");
  cmd->add_option("--fx", a.fx, "pinhole focal length x, pixels");
  cmd->add_option("--fy", a.fy, "pinhole focal length y, pixels");
  cmd->add_option("--cx", a.cx, "pinhole principal point x, pixels");
  cmd->add_option("--cy", a.cy, "pinhole principal point y, pixels");
  cmd->add_option("--pixels-per-mm", a.pixels_per_mm,
                  "orthographic input: pixels per mm (default: unknown, estimated from the data)");
  cmd->add_option("--views-az", a.views_az, "index azimuths first:step:last or a list, degrees")
      ->capture_default_str();
  cmd->add_option("--views-el", a.views_el, "index elevations, degrees")->capture_default_str();
  cmd->add_option("--input-fps", a.input_fps,
                  "frame rate of the input file, Hz (2D files, and 3D files without one); wins over the "
                  "file's own with a warning (default: the file's Time column or sidecar, else " +
                      fmt::format("{:g}", kAssumedInputFps) + " with a warning)");
  if (!common) return;
  cmd->add_option("--fps", a.fps, "index rate, Hz (database trials and synthetic input are resampled)")
      ->capture_default_str();
  cmd->add_option("--markerset", a.markerset, "marker set for all database trials (default: each trial's)");
  cmd->add_option("--exclude", a.exclude,
                  "what the input must not find: none, same-trial, same-session, same-subject (default: "
                  "same-trial with --from-trial, none for a file)");
}

inline reconstruction::MultiViewOptions multiview_options(const Input2DArgs& a) {
  reconstruction::MultiViewOptions o;
  o.grid = reconstruction::ViewGrid::parse(a.views_az, a.views_el);
  if (!(a.fps > 0)) throw InvalidArgument(fmt::format("--fps must be > 0, found {:g}", a.fps));
  o.fps = a.fps;
  o.markerset = a.markerset;
  return o;
}

struct Input2DQuery {
  reconstruction::Input2D input;
  retrieval::QueryIdentity who;
  retrieval::Exclude exclude = retrieval::Exclude::kNone;
  // mm per input unit: 1 for synthetic input or a known pixel scale; 0 = unknown (estimate).
  double scale = 1.0;
  double file_fps = 0;  // the input file's rate as read (or assumed); 0 for --from-trial
  std::optional<camera::PinholeCamera> camera;  // from --camera-file
};

// The camera of --camera-file, checked against the other camera options and the input's
// image size (its sidecar's) when both state one.
inline camera::CameraFile load_camera_file(const Input2DArgs& a, const std::string& command) {
  if (a.camera != "ortho" || a.fx != 0 || a.fy != 0 || a.cx != 0 || a.cy != 0 || a.pixels_per_mm != 0)
    throw InvalidArgument(command +
                          ": --camera-file gives the camera; leave out --camera, --fx, --fy, --cx, --cy and "
                          "--pixels-per-mm");
  const camera::CameraFile file = camera::CameraFile::load(a.camera_file);
  const auto side = io::read_track_sidecar(a.input2d);
  if (side && side->width > 0 && file.width > 0 && (side->width != file.width || side->height != file.height))
    throw InvalidArgument(
        fmt::format("{}: --camera-file {} is for {}x{} images, but {} states {}x{} (its sidecar {})", command,
                    a.camera_file, file.width, file.height, a.input2d, side->width, side->height,
                    io::sidecar_path(a.input2d).string()));
  return file;
}

// The rate of a 2D track: the file's (read_track2d took --input-fps, the Time column or the
// sidecar), else kAssumedInputFps with a warning that names the option.
inline void settle_track_rate(Track2D& track, const std::string& file, io::Warnings& warnings) {
  if (track.fps > 0) return;
  track.fps = kAssumedInputFps;
  warnings.push_back(fmt::format(
      "{}: the file states no frame rate (no Time column, no sidecar {}); {:g} fps assumed, set it with "
      "--input-fps",
      file, io::sidecar_path(file).filename().string(), kAssumedInputFps));
}

// The input the options describe, against the index built from `db`.
// resample_fps > 0: a file's track is resampled to that rate first (recognition votes at
// the index rate, so a 15 or 120 fps track must be brought to it).
inline Input2DQuery load_input2d(const Input2DArgs& a, const Database& db,
                                 const reconstruction::MultiViewIndex& mv, const std::string& command,
                                 double resample_fps = 0) {
  if (a.input2d.empty() == a.from_trial.empty())
    throw InvalidArgument(command + ": give exactly one of --input2d FILE and --from-trial TRIAL");
  Input2DQuery q;
  if (!a.from_trial.empty()) {
    if (!a.camera_file.empty())
      throw InvalidArgument(command +
                            ": --camera-file describes the camera of an --input2d file, not --from-trial");
    const auto& pts = mv.poses().points;
    const int ti = pts.find_trial(a.from_trial);
    if (ti < 0)
      throw InvalidArgument(command + ": --from-trial '" + a.from_trial + "' is not a trial of the database");
    const auto& t = pts.trials[static_cast<size_t>(ti)];
    Motion motion = db.load(t.id);
    motion.meta.name = t.name;
    reconstruction::SyntheticInputOptions so;
    so.view = {a.az, a.el};
    so.fps = mv.options().fps;
    so.noise_mm = a.noise;
    so.drop_rate = a.drop;
    so.seed = a.seed;
    if (a.noise_model == "dlc") {
      so.dlc.enabled = true;
      so.fps = so.dlc.fps;
      q.scale = 0;  // pixels of unknown scale
    } else if (a.noise_model != "none") {
      throw InvalidArgument(command + ": --noise-model: expected none or dlc, found '" + a.noise_model + "'");
    }
    q.input = reconstruction::synthetic_input(motion, mv.poses().markerset, so);
    q.who = retrieval::identity_of(pts, ti);
    q.exclude = retrieval::Exclude::kSameTrial;  // the trial never finds itself
  } else {
    if (!std::filesystem::exists(a.input2d))
      throw InvalidArgument(command + ": --input2d '" + a.input2d + "' does not exist");
    if (!(a.input_fps >= 0) || !std::isfinite(a.input_fps))
      throw InvalidArgument(fmt::format("{}: --input-fps must be > 0, found {:g}", command, a.input_fps));
    io::Read2DOptions ro;
    ro.likelihood_threshold = a.likelihood;
    ro.fps = a.input_fps;
    ro.individual = a.individual;
    io::Warnings warnings;
    Track2D track = io::read_track2d(a.input2d, ro, &warnings);
    if (track.meta.source.empty()) track.meta.source = a.input2d;
    settle_track_rate(track, a.input2d, warnings);
    q.file_fps = track.fps;
    if (resample_fps > 0 && std::abs(track.fps - resample_fps) > 1e-9 * resample_fps) {
      prepare::ResampleOptions rs;
      rs.target_fps = resample_fps;
      track = prepare::resample_track(track, rs);
    }
    reconstruction::KeypointMap map;
    if (!a.map.empty()) {
      map = reconstruction::resolve_keypoint_map(a.map);
    } else {
      map = reconstruction::resolve_keypoint_map("roles");
      bool any = false;
      for (const auto& kp : map.keypoints) any = any || track.point_index(kp.first) >= 0;
      if (!any) map = reconstruction::resolve_keypoint_map("horse-dlc");
    }
    reconstruction::CameraModel cam;
    if (!a.camera_file.empty()) {
      const camera::CameraFile file = load_camera_file(a, command);
      cam.kind = reconstruction::CameraModel::Kind::kPinhole;
      cam.intrinsics = file.camera.intrinsics;
      q.camera = file.camera;
      q.scale = 0;
    } else if (a.camera == "pinhole") {
      cam.kind = reconstruction::CameraModel::Kind::kPinhole;
      cam.intrinsics.fx = a.fx;
      cam.intrinsics.fy = a.fy;
      cam.intrinsics.cx = a.cx;
      cam.intrinsics.cy = a.cy;
      q.scale = 0;
    } else if (a.camera == "ortho") {
      cam.pixels_per_mm = a.pixels_per_mm > 0 ? a.pixels_per_mm : 1.0;
      q.scale = a.pixels_per_mm > 0 ? 1.0 : 0.0;
    } else {
      throw InvalidArgument(command + ": --camera: expected ortho or pinhole, found '" + a.camera + "'");
    }
    q.input = reconstruction::input_from_track(track, map, cam);
    for (const auto& w : warnings) q.input.warnings.insert(q.input.warnings.begin(), w);
    // Pixels without a known scale: the reconstructor (and recognition) estimate one.
    if (q.scale == 0) q.input.units = "normalised";
    q.who = {-1, track.meta.session, track.meta.subject};
  }
  if (!a.exclude.empty()) q.exclude = retrieval::parse_exclude(a.exclude);
  return q;
}

}  // namespace quadmotion::cli
