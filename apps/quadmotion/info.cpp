// `quadmotion info FILE [--json]`: what a motion file holds (format, rate, frames, marker or
// point names, missing samples). JSON keys: format, fps, frames, markers (3D) or points
// (2D keypoints), missing_fraction, duration_s, warnings.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "quadmotion/io.hpp"

namespace quadmotion::cli {

namespace {

struct InfoArgs {
  std::string file;
  bool json = false;
  std::string format = "auto";
  double fps = 0;
};

// Per-name fraction of missing samples, in the order of the names.
template <class Count>
std::vector<double> per_name_missing(int64_t frames, size_t names, Count missing_at) {
  std::vector<double> out(names, 0.0);
  if (frames == 0) return out;
  for (size_t n = 0; n < names; ++n) {
    int64_t miss = 0;
    for (int64_t f = 0; f < frames; ++f) miss += missing_at(f, static_cast<int>(n)) ? 1 : 0;
    out[n] = static_cast<double>(miss) / static_cast<double>(frames);
  }
  return out;
}

void run_info(const InfoArgs& a) {
  io::Format fmt = io::parse_format(a.format);
  if (fmt == io::Format::kAuto) fmt = io::detect_format(a.file);
  io::Warnings warnings;
  const bool two_d = fmt == io::Format::kDlc || fmt == io::Format::kCsv2d;
  std::vector<std::string> names;
  double fps = 0, missing = 0;
  int64_t frames = 0;
  std::vector<double> per_name;
  if (two_d) {
    io::Read2DOptions o;
    o.format = fmt;
    o.fps = a.fps;
    Track2D t = io::read_track2d(a.file, o, &warnings);
    names = t.points;
    fps = t.fps;
    frames = t.num_frames;
    missing = t.missing_fraction();
    per_name = per_name_missing(frames, names.size(), [&](int64_t f, int p) { return !t.present(f, p); });
  } else {
    io::ReadOptions o;
    o.format = fmt;
    o.fps = a.fps;
    Motion m = io::read_motion(a.file, o, &warnings);
    names = m.markers;
    fps = m.fps;
    frames = m.num_frames;
    missing = m.missing_fraction();
    per_name = per_name_missing(frames, names.size(), [&](int64_t f, int p) { return !m.present(f, p); });
  }
  const double duration = fps > 0 ? static_cast<double>(frames) / fps : 0.0;
  if (a.json) {
    nlohmann::json j;
    j["file"] = a.file;
    j["format"] = io::format_name(fmt);
    j["fps"] = fps;
    j["frames"] = frames;
    j[two_d ? "points" : "markers"] = names;
    j["missing_fraction"] = missing;
    j["duration_s"] = duration;
    j["warnings"] = warnings;
    fmt::print("{}\n", j.dump(2));
    return;
  }
  fmt::print("{:<18}{}\n", "file", a.file);
  fmt::print("{:<18}{}\n", "format", io::format_name(fmt));
  fmt::print("{:<18}{}\n", "fps",
             fps > 0 ? fmt::format("{:g}", fps) : std::string("unknown (set it with --input-fps)"));
  fmt::print("{:<18}{}\n", "frames", frames);
  fmt::print("{:<18}{:.3f} s\n", "duration", duration);
  fmt::print("{:<18}{:.2f} %\n", "missing", missing * 100.0);
  size_t width = 4;
  for (const auto& n : names) width = std::max(width, n.size());
  fmt::print("{} ({}):\n", two_d ? "points" : "markers", names.size());
  for (size_t i = 0; i < names.size(); ++i)
    fmt::print("  {:<{}}  missing {:6.2f} %\n", names[i], width, per_name[i] * 100.0);
  for (const auto& w : warnings) fmt::print("warning: {}\n", w);
}

}  // namespace

void add_info_command(CLI::App& app) {
  auto args = std::make_shared<InfoArgs>();
  CLI::App* c = app.add_subcommand("info", "Show what a motion or 2D keypoint file holds");
  c->add_option("file", args->file, "Motion file (C3D, BVH, TRC, CSV, dog joints, DeepLabCut CSV)")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_flag("--json", args->json,
              "Print JSON (keys: format, fps, frames, markers|points, missing_fraction, ...)");
  c->add_option("--format", args->format, "Input format: auto|c3d|bvh|trc|csv|dog-joints|dlc|csv2d")
      ->capture_default_str();
  c->add_option(
      "--input-fps,--fps", args->fps,
      "Frame rate of the file, Hz: for files that state none, or wins over the file's with a warning");
  c->callback([args] { run_info(*args); });
}

}  // namespace quadmotion::cli
