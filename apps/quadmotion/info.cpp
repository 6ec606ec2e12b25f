// `quadmotion info FILE [--json]`: what a motion file holds (format, rate, frames, marker or
// point names, missing samples; for C3D also the first frame, unit, analog channels, force
// platforms and events, and an analog-only file; for multi-animal DeepLabCut the individuals).
// JSON keys: file, format, fps, frames, markers (3D) or points (2D keypoints), missing_fraction,
// duration_s, warnings; C3D adds first_frame, length_unit, analog {rate, samples, channels
// [{name, unit, description}]}, force_platforms [{type, channels, corners_mm, centre_mm}],
// events [{label, context, time_s, frame, description}]; DeepLabCut adds individuals.
#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/io_formats.hpp"

namespace quadmotion::cli {

namespace {

struct InfoArgs {
  std::string file;
  bool json = false;
  std::string format = "auto";
  double fps = 0;
  std::string unit, individual;
};

// Analog channels, force platforms and events of a C3D file, for the table and for JSON.
void c3d_extras(const AnalogData& an, int64_t samples, const std::vector<MotionEvent>& events, double fps,
                int64_t first_frame, nlohmann::json* j, bool print) {
  nlohmann::json chans = nlohmann::json::array();
  for (int c = 0; c < an.num_channels(); ++c)
    chans.push_back(
        {{"name", an.names[static_cast<size_t>(c)]},
         {"unit", c < static_cast<int>(an.units.size()) ? an.units[static_cast<size_t>(c)] : ""},
         {"description",
          c < static_cast<int>(an.descriptions.size()) ? an.descriptions[static_cast<size_t>(c)] : ""}});
  nlohmann::json plates = nlohmann::json::array();
  for (const auto& p : an.platforms) {
    double cx = 0, cy = 0, cz = 0;
    for (int k = 0; k < 4; ++k)
      cx += p.corners[3 * k] / 4.0, cy += p.corners[3 * k + 1] / 4.0, cz += p.corners[3 * k + 2] / 4.0;
    plates.push_back(
        {{"type", p.type}, {"channels", p.channels}, {"corners_mm", p.corners}, {"centre_mm", {cx, cy, cz}}});
  }
  nlohmann::json evs = nlohmann::json::array();
  for (const auto& e : events) {
    const int64_t frame = static_cast<int64_t>(std::llround(e.time_s * fps)) + 1;  // the file's frame number
    evs.push_back({{"label", e.label},
                   {"context", e.context},
                   {"time_s", e.time_s},
                   {"frame", frame},
                   {"description", e.description}});
  }
  (*j)["analog"] = {{"rate", an.rate}, {"samples", samples}, {"channels", chans}};
  (*j)["force_platforms"] = plates;
  (*j)["events"] = evs;
  if (!print) return;
  if (an.num_channels() > 0) {
    fmt::print("{:<18}{} at {:g} Hz, {} samples each\n", "analog channels", an.num_channels(), an.rate,
               samples);
    size_t w = 4;
    for (const auto& n : an.names) w = std::max(w, n.size());
    for (int c = 0; c < an.num_channels(); ++c) {
      const auto& u =
          c < static_cast<int>(an.units.size()) ? an.units[static_cast<size_t>(c)] : std::string();
      const auto& d = c < static_cast<int>(an.descriptions.size()) ? an.descriptions[static_cast<size_t>(c)]
                                                                   : std::string();
      fmt::print("  {:<{}}  {:<6} {}\n", an.names[static_cast<size_t>(c)], w, u.empty() ? "-" : u, d);
    }
  } else {
    fmt::print("{:<18}none\n", "analog channels");
  }
  if (!an.platforms.empty()) {
    fmt::print("force platforms ({}):\n", an.platforms.size());
    for (size_t k = 0; k < an.platforms.size(); ++k) {
      const auto& p = plates[k];
      std::string ch;
      for (int c : an.platforms[k].channels) {
        if (!ch.empty()) ch += ", ";
        ch += c >= 1 && c <= an.num_channels() ? an.names[static_cast<size_t>(c - 1)] : std::to_string(c);
      }
      fmt::print("  {}  type {}, centre ({:.0f}, {:.0f}, {:.0f}) mm, channels {}\n", k + 1,
                 an.platforms[k].type, p["centre_mm"][0].get<double>(), p["centre_mm"][1].get<double>(),
                 p["centre_mm"][2].get<double>(), ch);
    }
  }
  if (!events.empty()) {
    fmt::print("events ({}):\n", events.size());
    for (size_t k = 0; k < events.size(); ++k)
      fmt::print("  {:>9.4f} s  frame {:>6}  {:<8} {}{}\n", events[k].time_s, evs[k]["frame"].get<int64_t>(),
                 events[k].context.empty() ? "-" : events[k].context, events[k].label,
                 events[k].description.empty() ? "" : "  (" + events[k].description + ")");
  }
  (void)first_frame;
}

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

// Over 80 lines: one reader branch per kind of file (2D, analog-only C3D, 3D) feeding one
// printout, JSON or a table.
void run_info(const InfoArgs& a) {
  io::Format fmt = io::parse_format(a.format);
  if (fmt == io::Format::kAuto) fmt = io::detect_format(a.file);
  io::Warnings warnings;
  const bool two_d = io::is_2d_format(fmt);
  std::vector<std::string> names, individuals;
  double fps = 0, missing = 0;
  int64_t frames = 0, first_frame = 1;
  std::string unit;
  std::vector<double> per_name;
  nlohmann::json extra = nlohmann::json::object();
  bool c3d_print = false;
  AnalogData analog;
  int64_t analog_samples = 0;
  std::vector<MotionEvent> events;
  if (two_d) {
    io::Read2DOptions o;
    o.format = fmt;
    o.fps = a.fps;
    o.individual = a.individual;
    Track2D t = io::read_track2d(a.file, o, &warnings);
    names = t.points;
    individuals = t.individuals;
    fps = t.fps;
    frames = t.num_frames;
    missing = t.missing_fraction();
    per_name = per_name_missing(frames, names.size(), [&](int64_t f, int p) { return !t.present(f, p); });
  } else if (fmt == io::Format::kC3d && io::read_c3d_info(a.file).points == 0) {
    // Analog only (EMG, force plates): no markers to read, but the channels are described.
    const io::C3dInfo info = io::read_c3d_info(a.file, &warnings);
    fps = info.rate;
    frames = info.frames;
    first_frame = info.first_frame;
    analog = info.analog;
    analog_samples = info.analog_samples;
    events = info.events;
    c3d_print = true;
    warnings.push_back(a.file + ": the file holds no 3D points (analog channels only)");
  } else {
    io::ReadOptions o;
    o.format = fmt;
    o.fps = a.fps;
    if (!a.unit.empty()) o.unit_mm = io::parse_length_unit(a.unit);
    Motion m = io::read_motion(a.file, o, &warnings);
    names = m.markers;
    fps = m.fps;
    frames = m.num_frames;
    first_frame = m.first_frame;
    unit = m.meta.length_unit;
    missing = m.missing_fraction();
    per_name = per_name_missing(frames, names.size(), [&](int64_t f, int p) { return !m.present(f, p); });
    if (fmt == io::Format::kC3d) {
      analog = m.analog;
      analog_samples = m.analog.num_samples;
      analog.samples.clear();
      events = m.events;
      c3d_print = true;
    }
  }
  const double duration = fps > 0 ? static_cast<double>(frames) / fps : 0.0;
  if (c3d_print) c3d_extras(analog, analog_samples, events, fps, first_frame, &extra, false);
  if (a.json) {
    nlohmann::json j;
    j["file"] = a.file;
    j["format"] = io::format_name(fmt);
    j["fps"] = fps;
    j["frames"] = frames;
    j[two_d ? "points" : "markers"] = names;
    if (!two_d) j["first_frame"] = first_frame;
    if (!two_d) j["length_unit"] = unit.empty() ? "mm" : unit;
    if (two_d && !individuals.empty()) j["individuals"] = individuals;
    j["missing_fraction"] = missing;
    j["duration_s"] = duration;
    for (auto& [k, v] : extra.items()) j[k] = v;
    j["warnings"] = warnings;
    fmt::print("{}\n", j.dump(2));
    return;
  }
  fmt::print("{:<18}{}\n", "file", a.file);
  fmt::print("{:<18}{}\n", "format", io::format_name(fmt));
  fmt::print("{:<18}{}\n", "fps",
             fps > 0 ? fmt::format("{:g}", fps) : std::string("unknown (set it with --input-fps)"));
  fmt::print("{:<18}{}\n", "frames", frames);
  if (!two_d) fmt::print("{:<18}{}\n", "first frame", first_frame);
  if (!two_d && !unit.empty() && unit != "mm") fmt::print("{:<18}{} (read as mm)\n", "length unit", unit);
  fmt::print("{:<18}{:.3f} s\n", "duration", duration);
  fmt::print("{:<18}{:.2f} %\n", "missing", missing * 100.0);
  if (!individuals.empty()) {
    std::string list;
    for (const auto& i : individuals) list += (list.empty() ? "" : ", ") + i;
    fmt::print("{:<18}{} ({}; choose one with --individual NAME)\n", "individuals", individuals.size(), list);
  }
  size_t width = 4;
  for (const auto& n : names) width = std::max(width, n.size());
  fmt::print("{} ({}):\n", two_d ? "points" : "markers", names.size());
  for (size_t i = 0; i < names.size(); ++i)
    fmt::print("  {:<{}}  missing {:6.2f} %\n", names[i], width, per_name[i] * 100.0);
  if (c3d_print) c3d_extras(analog, analog_samples, events, fps, first_frame, &extra, true);
  for (const auto& w : warnings) fmt::print("warning: {}\n", w);
}

}  // namespace

void add_info_command(CLI::App& app) {
  auto args = std::make_shared<InfoArgs>();
  CLI::App* c = app.add_subcommand("info", "Show what a motion or 2D keypoint file holds");
  c->add_option("file", args->file, "Motion file (C3D, BVH, TRC, CSV, dog joints, DeepLabCut CSV/H5, 2D CSV)")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_flag("--json", args->json,
              "Print JSON (keys: format, fps, frames, markers|points, missing_fraction, ...)");
  c->add_option("--format", args->format,
                "Input format: auto|" + io::format_list([](const io::FormatSpec&) { return true; }, "|", "|"))
      ->capture_default_str();
  c->add_option(
      "--input-fps,--fps", args->fps,
      "Frame rate of the file, Hz: for files that state none, or wins over the file's with a warning");
  c->add_option("--unit", args->unit,
                "Length unit of a file that states none (BVH, dog joints, CSV): mm|cm|m");
  c->add_option("--individual", args->individual, "Multi-animal DeepLabCut: describe this individual only");
  c->callback([args] { run_info(*args); });
}

}  // namespace quadmotion::cli
