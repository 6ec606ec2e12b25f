// `quadmotion convert IN OUT [--format F] [--input-format F] [--unit mm|cm|m] [--individual NAME]
// [--likelihood P] [--fill-gaps SECONDS] [--json]`: one motion or 2D keypoint file into another
// format, no database or marker set needed (io::convert). Prints what was written and what the
// target could not hold; --json prints ConvertSummary::to_json() (keys: input, output,
// input_format, output_format, frames, markers|points, fps, first_frame, length_unit,
// analog_channels, force_platforms, events, samples_filled, missing_fraction, dropped, warnings).
#include "quadmotion/convert.hpp"

#include <fmt/format.h>

#include "commands.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/io_formats.hpp"

namespace quadmotion::cli {

namespace {

struct ConvertArgs {
  std::string in, out, format = "auto", input_format = "auto", unit, individual;
  double likelihood = 0, fill_gaps = 0, fps = 0;
  bool json = false;
};

void run_convert(const ConvertArgs& a) {
  io::ConvertOptions o;
  o.input_format = io::parse_format(a.input_format);
  o.output_format = io::parse_format(a.format);
  if (!a.unit.empty()) o.unit_mm = io::parse_length_unit(a.unit);
  o.individual = a.individual;
  o.fps = a.fps;
  o.likelihood_threshold = a.likelihood;
  o.fill_gaps_seconds = a.fill_gaps;
  const io::ConvertSummary s = io::convert(a.in, a.out, o);
  if (a.json) {
    fmt::print("{}\n", s.to_json());
    return;
  }
  fmt::print("{} ({}) -> {} ({})\n", s.input, io::format_name(s.input_format), s.output,
             io::format_name(s.output_format));
  fmt::print("{} frames, {} {}, {}", s.frames, s.names, s.two_d ? "points" : "markers",
             s.fps > 0 ? fmt::format("{:g} Hz", s.fps) : std::string("frame rate unknown"));
  if (!s.two_d) {
    fmt::print(", first frame {}, {}", s.first_frame, s.length_unit);
    if (s.analog_channels > 0) fmt::print(", {} analog channels", s.analog_channels);
    if (s.force_platforms > 0) fmt::print(", {} force platforms", s.force_platforms);
    if (s.events > 0) fmt::print(", {} events", s.events);
    if (s.samples_filled > 0) fmt::print(", {} samples filled", s.samples_filled);
  }
  fmt::print(", {:.2f} % missing\n", s.missing_fraction * 100.0);
  for (const auto& d : s.dropped) fmt::print("not kept: {}\n", d);
  for (const auto& w : s.warnings) fmt::print(stderr, "warning: {}\n", w);
}

}  // namespace

void add_convert_command(CLI::App& app) {
  auto a = std::make_shared<ConvertArgs>();
  CLI::App* c = app.add_subcommand(
      "convert", "Convert a motion or 2D keypoint file to another format (no database needed)");
  c->add_option("in", a->in, "Input: C3D, TRC, marker CSV, BVH, dog joints, DeepLabCut CSV/H5, 2D CSV")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("out", a->out, "Output file (.c3d, .trc, .csv)")->required();
  c->add_option("--format", a->format,
                "Output format: auto|" +
                    io::format_list([](const io::FormatSpec& s) { return s.writable(); }, "|", "|") +
                    " (auto: by extension)")
      ->capture_default_str();
  c->add_option("--input-format", a->input_format,
                "Input format: auto|" + io::format_list([](const io::FormatSpec&) { return true; }, "|", "|"))
      ->capture_default_str();
  c->add_option("--unit", a->unit,
                "Length unit of an input that states none (BVH, dog joints, CSV): mm|cm|m");
  c->add_option(
      "--input-fps", a->fps,
      "Frame rate of the input, Hz: for files that state none, or wins over the file's with a warning");
  c->add_option("--individual", a->individual, "Multi-animal DeepLabCut: keep this individual only");
  c->add_option("--likelihood", a->likelihood, "DeepLabCut predictions below this likelihood become gaps")
      ->capture_default_str();
  c->add_option("--fill-gaps", a->fill_gaps,
                "3D: fill gaps up to this many seconds (default: gaps stay gaps)")
      ->capture_default_str();
  c->add_flag("--json", a->json, "Print the summary as JSON");
  c->callback([a] { run_convert(*a); });
}

}  // namespace quadmotion::cli
