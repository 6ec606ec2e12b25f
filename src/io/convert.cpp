// Format conversion (see convert.hpp). The readers and writers do the work; this file picks
// them, fills gaps when asked (prepare::fill_gaps, the one call from io into prepare) and
// lists what the target cannot hold.
#include "quadmotion/convert.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "quadmotion/error.hpp"
#include "quadmotion/io_formats.hpp"
#include "quadmotion/prepare.hpp"

namespace quadmotion::io {

namespace {

bool writable(Format f) { return format_spec(f).writable(); }

std::string read_only_reason(Format f) {
  const FormatSpec& spec = format_spec(f);
  if (!spec.read_only_reason.empty()) return std::string(spec.read_only_reason);
  return format_name(f) + " cannot be written";
}

std::string fmt_rate(double hz) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", hz);
  return buf;
}

// Lists what the target cannot hold and removes it from `m` (the writer then writes the rest).
void note_dropped(const FormatSpec& target, Motion* m, std::vector<std::string>* dropped) {
  const std::string name(target.name);
  if (!(target.holds & kHoldsAnalog) && !m->analog.empty())
    dropped->push_back(std::to_string(m->analog.num_channels()) + " analog channels (" +
                       std::to_string(m->analog.num_samples) + " samples at " + fmt_rate(m->analog.rate) +
                       " Hz): " + name + " holds no analog data");
  if (!(target.holds & kHoldsForcePlatforms) && !m->analog.platforms.empty())
    dropped->push_back(std::to_string(m->analog.platforms.size()) + " force platforms: " + name +
                       " holds none");
  if (!(target.holds & kHoldsEvents) && !m->events.empty())
    dropped->push_back(std::to_string(m->events.size()) + " events: " + name + " holds none");
  if (!(target.holds & kHoldsForcePlatforms)) m->analog.platforms.clear();
  if (!(target.holds & kHoldsAnalog)) m->analog = {};
  if (!(target.holds & kHoldsEvents)) m->events.clear();
  const std::string& lu = m->meta.length_unit;
  if (!(target.holds & kHoldsLengthUnit) && !lu.empty() && lu != "mm")
    dropped->push_back("length unit " + lu + ": " + std::string(target.title) + " is written in mm");
}

}  // namespace

bool ConvertOptions::IsValid(std::string* error) const {
  auto bad = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (!(fps >= 0) || !std::isfinite(fps)) return bad("--input-fps must be > 0 (0 = the file's rate)");
  if (!(unit_mm >= 0) || !std::isfinite(unit_mm))
    return bad("unit must be a positive length in mm (0 = the file's)");
  if (!(fill_gaps_seconds >= 0) || !std::isfinite(fill_gaps_seconds))
    return bad("--fill-gaps must be >= 0 seconds");
  if (!(likelihood_threshold >= 0 && likelihood_threshold <= 1))
    return bad("--likelihood must lie in [0, 1]");
  if (output_format != Format::kAuto && !writable(output_format)) return bad(read_only_reason(output_format));
  return true;
}

Format output_format_for(const std::filesystem::path& out, Format input, Format requested) {
  const bool in2d = is_2d_format(input);
  const auto writable_row = [](const FormatSpec& s) { return s.writable(); };
  Format f = requested;
  if (f == Format::kAuto) {
    // By extension: the input's own format when it has the extension and is written (a
    // DeepLabCut CSV stays one), else the first row of the extension that holds what the input
    // holds, else the first row of the extension (whose read-only or 3D/2D message follows).
    const std::string e = lower_extension(out);
    const FormatSpec* same = nullptr;
    const FormatSpec* first = nullptr;
    for (const FormatSpec& s : formats()) {
      if (!s.has_extension(e)) continue;
      if (!first) first = &s;
      if (!same && s.writable() && s.two_d == in2d) same = &s;
      if (s.format == input && s.writable()) {
        same = &s;
        break;
      }
    }
    if (!first)
      throw InvalidArgument("convert: cannot tell the output format of " + out.string() +
                            " from its extension (" + format_list(writable_row, ", ", ", ", true) +
                            "); pass --format " + format_list(writable_row, "|", "|"));
    f = same ? same->format : first->format;
  }
  if (!writable(f)) throw InvalidArgument("convert: " + out.string() + ": " + read_only_reason(f));
  if (in2d != is_2d_format(f)) {
    const auto choices = [&](bool two_d) {
      return format_list([&](const FormatSpec& s) { return s.writable() && s.two_d == two_d; }, ", ", " or ");
    };
    throw InvalidArgument(
        "convert: " + format_name(input) + " holds " + (in2d ? "2D keypoints" : "3D motion") + " and " +
        format_name(f) + " holds " + (in2d ? "3D motion" : "2D keypoints") + "; choose a " +
        (in2d ? "2D format (" + choices(true) + ")" : "3D format (" + choices(false) + ")"));
  }
  return f;
}

ConvertSummary convert(const std::filesystem::path& in, const std::filesystem::path& out,
                       const ConvertOptions& options) {
  std::string err;
  if (!options.IsValid(&err)) throw InvalidArgument("convert: " + err);
  if (!std::filesystem::exists(in)) throw InvalidArgument("convert: no such file: " + in.string());
  std::error_code ec;
  if (std::filesystem::exists(out, ec) && std::filesystem::equivalent(in, out, ec))
    throw InvalidArgument("convert: the output " + out.string() + " is the input file");
  ConvertSummary s;
  s.input = in.string();
  s.output = out.string();
  s.input_format = options.input_format == Format::kAuto ? detect_format(in) : options.input_format;
  s.output_format = output_format_for(out, s.input_format, options.output_format);
  s.two_d = is_2d_format(s.input_format);
  prepare_output_path(out, options.create_dirs);

  if (s.two_d) {
    if (options.fill_gaps_seconds > 0)
      throw InvalidArgument("convert: --fill-gaps applies to 3D motion, not to 2D keypoints");
    if (options.unit_mm > 0) s.warnings.push_back(s.input + ": --unit is ignored for 2D keypoints (pixels)");
    Read2DOptions ro;
    ro.format = s.input_format;
    ro.likelihood_threshold = options.likelihood_threshold;
    ro.individual = options.individual;
    ro.fps = options.fps;
    Track2D t = read_track2d(in, ro, &s.warnings);
    format_spec(s.output_format).write_track(t, out);
    s.frames = t.num_frames;
    s.names = t.num_points();
    s.fps = t.fps;
    s.length_unit = "px";
    s.missing_fraction = t.missing_fraction();
    const FormatSpec& target = format_spec(s.output_format);
    if (!(target.holds & kHoldsIndividuals) && t.individuals.size() > 1)
      s.dropped.push_back("individuals as a header level: the " + std::string(target.title) +
                          " names points <individual>_<bodypart>");
    return s;
  }

  if (!options.individual.empty()) throw InvalidArgument("convert: --individual applies to DeepLabCut input");
  ReadOptions ro;
  ro.format = s.input_format;
  ro.unit_mm = options.unit_mm;
  ro.fps = options.fps;
  Motion m = read_motion(in, ro, &s.warnings);
  if (m.num_markers() == 0) throw InvalidArgument("convert: " + s.input + " holds no markers");
  if (options.fill_gaps_seconds > 0) {
    prepare::GapFillOptions go;
    go.max_gap_seconds = options.fill_gaps_seconds;
    s.samples_filled = prepare::fill_gaps(m, go).samples_filled;
  }
  const FormatSpec& spec = format_spec(s.output_format);
  note_dropped(spec, &m, &s.dropped);
  spec.write(m, out);
  s.frames = m.num_frames;
  s.names = m.num_markers();
  s.fps = m.fps;
  s.first_frame = m.first_frame;
  const std::string& lu = m.meta.length_unit;
  s.length_unit = !(spec.holds & kHoldsLengthUnit) ? "mm" : (lu == "cm" || lu == "m" ? lu : "mm");
  s.analog_channels = m.analog.num_channels();
  s.force_platforms = static_cast<int>(m.analog.platforms.size());
  s.events = static_cast<int>(m.events.size());
  s.missing_fraction = m.missing_fraction();
  return s;
}

std::string ConvertSummary::to_json() const {
  nlohmann::json j;
  j["input"] = input;
  j["output"] = output;
  j["input_format"] = format_name(input_format);
  j["output_format"] = format_name(output_format);
  j["frames"] = frames;
  j[two_d ? "points" : "markers"] = names;
  j["fps"] = fps;
  if (!two_d) j["first_frame"] = first_frame;
  j["length_unit"] = length_unit;
  if (!two_d) {
    j["analog_channels"] = analog_channels;
    j["force_platforms"] = force_platforms;
    j["events"] = events;
    j["samples_filled"] = samples_filled;
  }
  j["missing_fraction"] = missing_fraction;
  j["dropped"] = dropped;
  j["warnings"] = warnings;
  return j.dump(2);
}

}  // namespace quadmotion::io
