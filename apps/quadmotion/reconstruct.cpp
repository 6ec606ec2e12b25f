// `quadmotion reconstruct DB --input2d FILE|--from-trial T ...`: 3D markers per frame from
// 2D input (paper section 6): kNN in the multi-view index of DB, local PCA prior, energy
// minimisation (reconstruction.hpp). Writes OUT.csv (markers, estimated view, scale and the
// per-term residuals per frame; docs/reconstruction.md) or OUT.c3d; with --from-trial the
// trial itself is excluded by default and the errors against its true pose are printed;
// --figure draws the reconstructed stick figure of a few frames next to the 2D input.
// --json prints ReconstructionResult::summary_json() (plus "input" and "index" objects).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "input2d_args.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/report.hpp"
#include "quadmotion/synth.hpp"

namespace quadmotion::cli {
namespace {

struct ReconstructArgs {
  std::string db, out, figure;
  Input2DArgs in;
  // k, alpha, beta, gamma, placement_sigma and the switches are bound to the library's
  // options (one definition of each default: the struct's); the scale is taken apart because
  // the input's own scale (mm input, a sidecar) fills it when the option is not given.
  reconstruction::ReconstructionOptions r;
  double scale = 0;
  bool json = false;
};

// The 2D input as a flat Motion (x -> X, y -> Z) with five markers and the trunk points
// (root, heading; missing when the input has none), for the stick figure (which centres each
// frame on the centroid of its points, as the motion has no marker named like the root).
Motion input_motion(const reconstruction::Input2D& in, double scale) {
  // Own names ("2D ..."), so the marker set's edges (Head, HFL, ...) do not draw into this
  // panel and the input's edges do not draw into the reconstruction.
  Motion m(in.frames, {"2D Head", "2D HFL", "2D HFR", "2D HHL", "2D HHR", "2D root", "2D heading"}, in.fps);
  for (int64_t f = 0; f < in.frames; ++f) {
    for (int p = 0; p < 5; ++p) {
      float* x = m.at(f, p);
      x[0] = static_cast<float>(in.frame(f)[p * 2] * scale);
      x[1] = 0;
      x[2] = static_cast<float>(in.frame(f)[p * 2 + 1] * scale);
      if (std::isnan(x[0]) || std::isnan(x[2])) x[0] = x[1] = x[2] = kMissing;
    }
    const float* t = in.trunk_frame(f);
    for (int p = 0; p < 2; ++p) {
      float* x = m.at(f, 5 + p);
      const bool ok = t && !std::isnan(t[p * 2]) && !std::isnan(t[p * 2 + 1]);
      x[0] = ok ? static_cast<float>(t[p * 2] * scale) : kMissing;
      x[1] = ok ? 0.0f : kMissing;
      x[2] = ok ? static_cast<float>(t[p * 2 + 1] * scale) : kMissing;
    }
  }
  return m;
}

// The ground truth of a synthetic input (normalised like the reconstruction) as a Motion.
Motion truth_motion(const reconstruction::Input2D& in) {
  Motion m(in.frames, in.truth_markers, in.fps);
  const size_t n = in.truth_markers.size() * 3;
  for (int64_t f = 0; f < in.frames; ++f)
    for (size_t i = 0; i < n; ++i) m.at(f, 0)[i] = in.truth[static_cast<size_t>(f) * n + i];
  return m;
}

// The stick figure draws the ground at Z = 0 and clips below it, while reconstructed poses
// are normalised (root at the origin, hooves about a withers height below it) and the 2D
// input is centred: lift every frame so that its lowest marker touches the ground. Returns
// the lift per frame (0 for a frame without markers), so a truth can follow the same lift.
std::vector<float> lift_to_ground(Motion& m) {
  std::vector<float> lift(static_cast<size_t>(m.num_frames), 0.0f);
  for (int64_t f = 0; f < m.num_frames; ++f) {
    float low = std::numeric_limits<float>::infinity();
    for (int p = 0; p < m.num_markers(); ++p)
      if (!std::isnan(m.at(f, p)[2])) low = std::min(low, m.at(f, p)[2]);
    if (!std::isfinite(low)) continue;
    lift[static_cast<size_t>(f)] = -low;
    for (int p = 0; p < m.num_markers(); ++p) m.at(f, p)[2] -= low;
  }
  return lift;
}

// Whether the horse of the 2D input faces left in the image over `frames`: its head left of
// its hind hooves on average.
bool input_faces_left(const Motion& flat, const std::vector<int64_t>& frames) {
  double sum = 0;
  for (int64_t f : frames) {
    const float* head = flat.at(f, 0);
    double hind = 0;
    int n = 0;
    for (int p : {3, 4})
      if (flat.present(f, p)) {
        hind += flat.at(f, p)[0];
        ++n;
      }
    if (flat.present(f, 0) && n > 0) sum += head[0] - hind / n;
  }
  return sum < 0;
}

void write_figure(const ReconstructArgs& a, const reconstruction::MultiViewIndex& mv, const Input2DQuery& q,
                  const reconstruction::ReconstructionResult& r) {
  // Frames with all five points show the input best; frames with 3-4 points only when there
  // are not five complete ones.
  std::vector<int64_t> valid, complete;
  for (const auto& f : r.frames) {
    if (f.valid) valid.push_back(f.frame);
    if (f.valid && f.points == 5) complete.push_back(f.frame);
  }
  if (valid.empty()) throw InvalidArgument("reconstruct: --figure: no frame was reconstructed");
  if (complete.size() >= 5) valid = complete;
  std::vector<int64_t> frames;
  for (int i = 0; i < 5 && i < static_cast<int>(valid.size()); ++i)
    frames.push_back(valid[static_cast<size_t>(i) * valid.size() / std::min<size_t>(5, valid.size())]);
  Motion rec = r.to_motion();
  const std::vector<float> lift = lift_to_ground(rec);
  const double scale = r.frames[static_cast<size_t>(frames[0])].scale;
  std::string root = "Withers";
  for (const auto& [name, role] : mv.poses().markerset.markers)
    if (role == Role::kRoot) root = name;
  Motion flat = input_motion(q.input, scale > 0 ? scale : 1.0);
  lift_to_ground(flat);
  // The reconstruction is drawn from the side the input shows, so both rows face one way.
  const bool from_left = input_faces_left(flat, frames);
  std::optional<Motion> truth;
  if (!q.input.truth.empty()) {
    truth = truth_motion(q.input);
    for (int64_t f = 0; f < truth->num_frames; ++f)
      for (int p = 0; p < truth->num_markers(); ++p) truth->at(f, p)[2] += lift[static_cast<size_t>(f)];
  }
  std::vector<report::StickPanel> panels;
  panels.push_back({"2D input (image x right, y up)", &flat, frames, 0});
  report::StickPanel rec_panel{std::string("reconstruction seen from the horse's ") +
                                   (from_left ? "left (near) side" : "right (off) side") +
                                   (truth ? ", ground truth dashed" : ""),
                               &rec, frames, 0};
  rec_panel.from_left = from_left;
  rec_panel.truth = truth ? &*truth : nullptr;
  panels.push_back(rec_panel);
  auto edges = mv.poses().markerset.edges;
  if (edges.empty()) edges = synth::stick_edges(mv.poses().markerset.name);
  // The 2D input's edges: with trunk points a body (head - root - heading) and legs (root to
  // the fore hooves, heading to the hind ones); without, head to each fore hoof and fore to
  // hind hoof per side.
  const std::vector<std::pair<std::string, std::string>> flat_edges =
      q.input.trunk.empty()
          ? std::vector<std::pair<std::string, std::string>>{{"2D Head", "2D HFL"},
                                                             {"2D Head", "2D HFR"},
                                                             {"2D HFL", "2D HHL"},
                                                             {"2D HFR", "2D HHR"}}
          : std::vector<std::pair<std::string, std::string>>{
                {"2D Head", "2D root"}, {"2D root", "2D heading"}, {"2D root", "2D HFL"},
                {"2D root", "2D HFR"},  {"2D heading", "2D HHL"},  {"2D heading", "2D HHR"}};
  // Two scripts drawn one under the other would need two files; draw both panels with the
  // union of the edges (names that a motion lacks are skipped by the script).
  auto all = edges;
  all.insert(all.end(), flat_edges.begin(), flat_edges.end());
  std::filesystem::path stem(a.figure);
  stem.replace_extension();
  report::gnuplot(report::stick_figure_script(panels, all, root), stem, 1200, 600);
}

// Mean scale (mm per input unit) over the reconstructed frames.
double mean_scale(const reconstruction::ReconstructionResult& r) {
  double sum = 0;
  int n = 0;
  for (const auto& f : r.frames)
    if (f.valid) {
      sum += f.scale;
      ++n;
    }
  return n ? sum / n : 0.0;
}

// The options, before the index is built; the camera comes from --camera-file later.
void check_options(const ReconstructArgs& a, const reconstruction::ReconstructionOptions& ro) {
  if (!std::isnan(ro.withers_height_mm) && a.in.camera_file.empty())
    throw InvalidArgument(
        "reconstruct: --withers-height needs a camera (--camera-file): it sets the depth of the "
        "world path");
  reconstruction::ReconstructionOptions early = ro;
  if (!a.in.camera_file.empty()) early.camera = camera::PinholeCamera{};
  std::string error;
  if (!early.IsValid(&error)) throw InvalidArgument("reconstruct: " + error);
}

// An estimated view that puts the camera below the ground is wrong (docs/reconstruction.md,
// "A camera below the ground"); with a camera file the view is the camera's own.
void refuse_camera_below_ground(const ReconstructArgs& a, const reconstruction::ReconstructionResult& r) {
  const reconstruction::GroundCheck g = r.ground_check(a.in.camera == "pinhole");
  if (g.below)
    throw InvalidArgument("reconstruct: " + (a.in.input2d.empty() ? a.in.from_trial : a.in.input2d) + ": " +
                          g.message +
                          "; refused (more frames give the view more evidence, or give the camera with "
                          "--camera-file)");
}

// The human-readable summary: counts and timing, the view and its confidence, the world path
// (with a camera file), the placement offset and the errors against a ground truth.
void print_summary(const reconstruction::ReconstructionOptions& ro, const Input2DQuery& q,
                   const reconstruction::MultiViewIndex& mv, const reconstruction::ReconstructionResult& r,
                   int64_t valid) {
  fmt::print(
      "{}: {} frames, {} reconstructed (k = {}, alpha {:g}, beta {:g}, gamma {:g}) in {:.2f} s; index {} "
      "entries ({} views) built in {:.2f} s\n",
      q.input.source, r.frames.size(), valid, ro.k, ro.alpha, ro.beta, ro.gamma, r.seconds, mv.size(),
      mv.grid().size(), mv.build_seconds());
  if (const auto view = r.mean_view()) {
    fmt::print(
        "estimated view: azimuth {:.1f}, elevation {:.1f} (mean over frames); scale {:.4g} mm per input unit",
        view->azimuth, view->elevation, mean_scale(r));
    if (q.input.true_view)
      fmt::print("; true {:g}, {:g}", q.input.true_view->azimuth, q.input.true_view->elevation);
    fmt::print("\n");
    const auto vc = r.view_confidence();
    fmt::print(
        "view confidence: the frames' own estimates lie {:.1f} deg (rms) from the view used, {:.0f}% within "
        "30 "
        "deg; their azimuths spread {:.1f} deg (circular sd): {}\n",
        vc.spread_deg, 100 * vc.agreeing, vc.azimuth_sd_deg,
        vc.stable ? "stable"
                  : "UNSTABLE (the view rests on few agreeing frames; check it or give --camera-file)");
    if (r.world) {
      const reconstruction::FrameReconstruction* first = nullptr;
      const reconstruction::FrameReconstruction* last = nullptr;
      for (const auto& f : r.frames)
        if (f.valid && std::isfinite(f.root_world[0])) {
          if (!first) first = &f;
          last = &f;
        }
      if (first)
        fmt::print(
            "world path (camera file): root from ({:.0f}, {:.0f}, {:.0f}) to ({:.0f}, {:.0f}, {:.0f}) mm, "
            "heading "
            "{:.1f} to {:.1f} deg\n",
            first->root_world[0], first->root_world[1], first->root_world[2], last->root_world[0],
            last->root_world[1], last->root_world[2], first->heading, last->heading);
    }
    const auto off = r.mean_offset();  // zero unless the trunk points were used
    if (off[0] != 0 || off[1] != 0 || off[2] != 0)
      fmt::print("marker placement offset (all but the root, normalised frame): {:.0f}, {:.0f}, {:.0f} mm\n",
                 off[0], off[1], off[2]);
    else if (q.input.trunk.empty())
      fmt::print("no root or heading points in the input: the five points only\n");
  }
  if (!r.errors.empty()) {
    fmt::print("{:<10} {:>14} {:>10}\n", "method", "head+hooves cm", "all cm");
    for (const char* m : {"full", "mean", "nn"}) {
      auto it = r.errors.find(m);
      if (it == r.errors.end()) continue;
      auto get = [&](const char* key) {
        auto e = it->second.find(key);
        return e == it->second.end() ? std::nan("") : e->second;
      };
      fmt::print("{:<10} {:>14.2f} {:>10.2f}\n", m, get("head+hooves"), get("all"));
    }
  }
}

void run_reconstruct(const ReconstructArgs& a) {
  if (a.out.empty()) throw InvalidArgument("reconstruct: -o OUT.csv|.trc|.c3d is required");
  const std::string ext = std::filesystem::path(a.out).extension().string();
  if (ext != ".csv" && ext != ".c3d" && ext != ".trc")
    throw InvalidArgument("reconstruct: -o: expected a .csv, .trc or .c3d file, found '" + a.out + "'");
  // Checked before the work: a missing folder is made only under the current directory.
  io::prepare_output_path(a.out);
  reconstruction::ReconstructionOptions ro = a.r;
  check_options(a, ro);
  const reconstruction::MultiViewOptions mo = multiview_options(a.in);
  const Database db = Database::open(a.db, /*read_only=*/true);
  if (db.trials().empty()) throw InvalidArgument("reconstruct: database " + a.db + " has no trials");
  Progress build_progress("multi-view index", static_cast<int64_t>(db.trials().size()));
  const reconstruction::MultiViewIndex mv = reconstruction::MultiViewIndex::build(db, mo, &build_progress);
  const Input2DQuery q = load_input2d(a.in, db, mv, "reconstruct");
  const index::RowRanges excluded = retrieval::excluded_rows(mv.entries(), q.exclude, q.who);
  // A known scale is fixed; an unknown one (pixels, pinhole) is estimated and refined per
  // frame by the reconstructor (docs/reconstruction.md, step 7).
  ro.scale = a.scale > 0 ? a.scale : (q.scale > 0 ? q.scale : 0.0);
  // A camera file fixes the view up to the heading and places the frames in the world.
  if (q.camera) ro.camera = q.camera;
  reconstruction::ReconstructionResult r = reconstruction::reconstruct(mv, q.input, ro, excluded);
  if (!ro.camera) refuse_camera_below_ground(a, r);
  // reconstruct() carries the input's warnings into r.warnings.
  r.write(a.out);
  if (!a.figure.empty()) write_figure(a, mv, q, r);
  int64_t valid = 0;
  for (const auto& f : r.frames) valid += f.valid ? 1 : 0;
  // Warnings (an assumed frame rate, missing points) go to stderr with --json too.
  for (const auto& w : r.warnings) fmt::print(stderr, "quadmotion: warning: {}\n", w);
  if (a.json) {
    nlohmann::ordered_json j = nlohmann::ordered_json::parse(r.summary_json());
    j["input"] = {{"source", q.input.source},
                  {"frames", q.input.frames},
                  {"fps", q.input.fps},
                  {"units", q.input.units},
                  {"scale_mm_per_unit", mean_scale(r)},
                  {"exclude", retrieval::exclude_name(q.exclude)}};
    j["index"] = {{"entries", mv.size()}, {"views", mv.grid().size()}, {"build_seconds", mv.build_seconds()}};
    fmt::print("{}\n", j.dump(2));
    return;
  }
  print_summary(ro, q, mv, r, valid);
  fmt::print("wrote {}{}\n", a.out, a.figure.empty() ? "" : " and " + a.figure);
}

}  // namespace

void add_reconstruct_command(CLI::App& app) {
  auto args = std::make_shared<ReconstructArgs>();
  CLI::App* cmd = app.add_subcommand("reconstruct", "Reconstruct 3D motion from 2D input (paper section 6)");
  cmd->add_option("db", args->db, "database of 3D motions (the prior)")->required();
  add_input2d_options(cmd, args->in);
  reconstruction::ReconstructionOptions& r = args->r;
  cmd->add_option("--k", r.k, "neighbours from the multi-view index")->capture_default_str();
  cmd->add_option("--alpha", r.alpha, "prior weight")->capture_default_str();
  cmd->add_option("--beta", r.beta, "2D control weight (per mm^2)")->capture_default_str();
  cmd->add_option("--gamma", r.gamma, "smoothness weight (per mm^2)")->capture_default_str();
  cmd->add_option(
      "--withers-height", r.withers_height_mm,
      "with --camera-file: the animal's withers height in mm (root above the ground), which fixes "
      "the depth of the world path (default: the database's body size)");
  cmd->add_option("--placement-sigma", r.placement_sigma,
                  "with trunk points: prior sigma (mm) of the marker placement offset, 0 = off")
      ->capture_default_str();
  cmd->add_option("--scale", args->scale, "mm per input unit (default: 1 for mm input, else estimated)");
  cmd->add_flag("!--no-refine", r.refine_view, "keep the view from the neighbours (no Ceres refinement)");
  cmd->add_flag(
      "!--moving-camera", r.static_camera,
      "estimate the view per frame (default: a static camera, the view pooled over the frames so far)");
  cmd->add_flag("!--no-trunk", r.trunk_points,
                "only the five F_2D10 points in the control energy (default: also root and heading when "
                "the input has them)");
  cmd->add_flag("!--no-distinct", r.distinct_frames,
                "neighbours are the k nearest entries (default: k distinct database frames)");
  cmd->add_option("-o,--output", args->out, "output: .csv (markers, view, residuals per frame), .trc or .c3d")
      ->required();
  cmd->add_option("--figure", args->figure,
                  "stick figure of a few frames next to the 2D input (.svg, and .png)");
  cmd->add_flag("--json", args->json, "print the summary as JSON");
  cmd->callback([args] { run_reconstruct(*args); });
}

}  // namespace quadmotion::cli
