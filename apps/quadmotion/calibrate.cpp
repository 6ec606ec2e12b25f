// `quadmotion calibrate --points2d F --points3d F [--frames 0,10,20] [--square-pixels]
// [--json] [-o camera.json --image-size WxH]`: pinhole intrinsics and pose from synchronous
// 2D-3D correspondences (a 2D track file and a 3D motion file recorded together; points
// matched by name, frames by index). Prints the names that matched, the intrinsics with
// their uncertainty, the pose and the RMS/max reprojection error; --json prints
// CalibrationResult::to_json plus the names (keys in docs/camera.md); -o writes a camera file.
#include <fmt/format.h>

#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "quadmotion/camera.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::cli {
namespace {

struct CalibrateArgs {
  std::string points2d, points3d, camera_out, image_size;
  std::vector<int64_t> frames;
  bool square_pixels = false, free_skew = false, no_refine = false, json = false;
  int max_iterations = 100;
  double max_focal_uncertainty = 0.05;
};

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out.empty() ? "none" : out;
}

std::string num(double v, int decimals = 2) { return fmt::format("{:.{}f}", v, decimals); }

void run_calibrate(const CalibrateArgs& a) {
  camera::CalibrationOptions o;
  o.square_pixels = a.square_pixels;
  o.zero_skew = !a.free_skew;
  o.refine = !a.no_refine;
  o.max_iterations = a.max_iterations;
  o.max_focal_uncertainty = a.max_focal_uncertainty;
  std::string error;
  if (!o.IsValid(&error)) throw InvalidArgument("calibrate: " + error);
  camera::CameraFile file;
  if (!a.image_size.empty()) {
    char tail = 0;
    if (std::sscanf(a.image_size.c_str(), "%dx%d%c", &file.width, &file.height, &tail) != 2 ||
        file.width <= 0 || file.height <= 0)
      throw InvalidArgument(
          "calibrate: --image-size: expected WIDTHxHEIGHT in pixels, e.g. 1280x720, found '" + a.image_size +
          "'");
  }
  camera::NameMatch names;
  const auto cs = camera::read_correspondences(a.points2d, a.points3d, a.frames, &names);
  // The names go to stderr first, so a refusal below still shows what was paired.
  fmt::print(stderr, "names matched ({}): {}\n", names.matched.size(), join(names.matched));
  fmt::print(stderr, "only in {} ({}): {}\n", a.points2d, names.only_2d.size(), join(names.only_2d));
  fmt::print(stderr, "only in {} ({}): {}\n", a.points3d, names.only_3d.size(), join(names.only_3d));
  const camera::CalibrationResult r = camera::calibrate(cs, o);
  if (!a.camera_out.empty()) {
    file.camera = r.camera;
    file.save(a.camera_out);
    fmt::print(stderr, "wrote {}{}\n", a.camera_out,
               file.width > 0 ? "" : " (image_size null: pass --image-size WxH to record it)");
  }
  if (a.json) {
    auto j = nlohmann::json::parse(r.to_json());
    j["names"] = {{"matched", names.matched}, {"only_2d", names.only_2d}, {"only_3d", names.only_3d}};
    if (!a.camera_out.empty()) j["camera_file"] = a.camera_out;
    fmt::print("{}\n", j.dump(2));
    return;
  }
  const auto& k = r.camera.intrinsics;
  const auto& d = r.dlt.intrinsics;
  report::Table t;
  t.title = fmt::format("Intrinsics from {} correspondences", r.correspondences);
  t.header = {"", "fx (px)", "fy (px)", "cx (px)", "cy (px)", "skew", "RMS error (px)"};
  t.rows.push_back({"refined", num(k.fx), num(k.fy), num(k.cx), num(k.cy), num(k.skew, 3), num(r.rms_px, 3)});
  const auto& u = r.uncertainty;
  t.rows.push_back({"+- 1 sd", num(u.fx), num(u.fy), num(u.cx), num(u.cy), num(u.skew, 3),
                    fmt::format("sigma {}", num(r.sigma_px, 3))});
  t.rows.push_back({"DLT", num(d.fx), num(d.fy), num(d.cx), num(d.cy), num(d.skew, 3), num(r.dlt_rms_px, 3)});
  fmt::print("{}\n", t.to_text());
  report::Table p;
  p.title = "Pose (world -> camera: Xc = R X + t; mm)";
  p.header = {"", "x", "y", "z"};
  const auto& R = r.camera.R;
  for (int i = 0; i < 3; ++i)
    p.rows.push_back({fmt::format("R row {}", i + 1), num(R[static_cast<size_t>(3 * i)], 6),
                      num(R[static_cast<size_t>(3 * i + 1)], 6), num(R[static_cast<size_t>(3 * i + 2)], 6)});
  p.rows.push_back({"t", num(r.camera.t[0], 1), num(r.camera.t[1], 1), num(r.camera.t[2], 1)});
  const auto c = r.camera.centre();
  p.rows.push_back({"camera centre", num(c[0], 1), num(c[1], 1), num(c[2], 1)});
  fmt::print("{}\n", p.to_text());
  fmt::print("reprojection error: RMS {:.3f} px, max {:.3f} px over {} correspondences\n", r.rms_px, r.max_px,
             r.correspondences);
}

}  // namespace

void add_calibrate_command(CLI::App& app) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate", "Camera intrinsics and pose from 2D-3D correspondences (DLT, then refinement)");
  cmd->add_option("--points2d", args->points2d, "2D points: DeepLabCut CSV or generic 2D CSV (pixels)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--points3d", args->points3d,
                  "3D points recorded in sync: C3D, TRC, marker CSV, ... (mm); names matched to the 2D "
                  "points case-insensitively, a 'Subject:' prefix ignored")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--frames", args->frames, "0-based frame indices to use, e.g. 0,10,20 (default: all)")
      ->delimiter(',');
  cmd->add_flag("--square-pixels", args->square_pixels, "estimate one focal length (fx = fy)");
  cmd->add_flag("--free-skew", args->free_skew, "estimate the skew too (default: fixed at 0)");
  cmd->add_flag("--no-refine", args->no_refine, "stop after the linear DLT estimate");
  cmd->add_option("--max-iterations", args->max_iterations, "refinement iterations")->capture_default_str();
  cmd->add_option("--max-focal-uncertainty", args->max_focal_uncertainty,
                  "refuse when one standard deviation of fx or fy exceeds this fraction of it")
      ->capture_default_str();
  cmd->add_option("-o,--camera-out", args->camera_out,
                  "write the camera file (JSON: intrinsics, R, t, image size; docs/camera.md) that "
                  "reconstruct, recognize --input2d and track read with --camera-file");
  cmd->add_option("--image-size", args->image_size, "image size recorded in the camera file, WIDTHxHEIGHT");
  cmd->add_flag("--json", args->json, "print the result as JSON (keys in docs/camera.md)");
  cmd->callback([args] { run_calibrate(*args); });
}

}  // namespace quadmotion::cli
