// Format conversion (see convert.hpp). The readers and writers do the work; this file picks
// them, fills gaps when asked (prepare::fill_gaps, the one call from io into prepare) and
// lists what the target cannot hold.
#include "quadmotion/convert.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"

namespace quadmotion::io {

namespace {

std::string lower_ext(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

bool writable(Format f) {
  return f == Format::kC3d || f == Format::kTrc || f == Format::kCsv || f == Format::kDlc ||
         f == Format::kCsv2d;
}

std::string read_only_reason(Format f) {
  switch (f) {
    case Format::kBvh:
      return "BVH is read only: a BVH file is a skeleton with joint rotations and quadmotion keeps joint "
             "positions; write c3d, trc or csv";
    case Format::kDogJoints:
      return "the MANN dog joint text is read only; write c3d, trc or csv";
    case Format::kDlcH5:
      return "DeepLabCut .h5 is read only; write the DeepLabCut CSV (dlc), which DeepLabCut reads too";
    default:
      return format_name(f) + " cannot be written";
  }
}

std::string fmt_rate(double hz) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", hz);
  return buf;
}

void write_motion_as(const Motion& m, const std::filesystem::path& out, Format f) {
  if (f == Format::kC3d) return write_c3d(m, out);
  if (f == Format::kTrc) return write_trc(m, out);
  return write_marker_csv(m, out);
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
  Format f = requested;
  if (f == Format::kAuto) {
    const std::string e = lower_ext(out);
    if (e == ".c3d")
      f = Format::kC3d;
    else if (e == ".trc")
      f = Format::kTrc;
    else if (e == ".csv")
      f = !in2d ? Format::kCsv : input == Format::kCsv2d ? Format::kCsv2d : Format::kDlc;
    else if (e == ".bvh")
      f = Format::kBvh;
    else if (e == ".h5" || e == ".hdf5")
      f = Format::kDlcH5;
    else if (e == ".txt")
      f = Format::kDogJoints;
    else
      throw InvalidArgument("convert: cannot tell the output format of " + out.string() +
                            " from its extension (.c3d, .trc, .csv); pass --format c3d|trc|csv|dlc|csv2d");
  }
  if (!writable(f)) throw InvalidArgument("convert: " + out.string() + ": " + read_only_reason(f));
  if (in2d != is_2d_format(f))
    throw InvalidArgument("convert: " + format_name(input) + " holds " +
                          (in2d ? "2D keypoints" : "3D motion") + " and " + format_name(f) + " holds " +
                          (in2d ? "3D motion" : "2D keypoints") + "; choose a " +
                          (in2d ? "2D format (dlc or csv2d)" : "3D format (c3d, trc or csv)"));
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
    if (s.output_format == Format::kDlc)
      write_dlc_csv(t, out);
    else
      write_csv2d(t, out);
    s.frames = t.num_frames;
    s.names = t.num_points();
    s.fps = t.fps;
    s.length_unit = "px";
    s.missing_fraction = t.missing_fraction();
    if (s.output_format == Format::kCsv2d && t.individuals.size() > 1)
      s.dropped.push_back("individuals as a header level: the 2D CSV names points <individual>_<bodypart>");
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
  const bool c3d = s.output_format == Format::kC3d;
  const std::string target = format_name(s.output_format);
  if (!c3d) {
    if (!m.analog.empty())
      s.dropped.push_back(std::to_string(m.analog.num_channels()) + " analog channels (" +
                          std::to_string(m.analog.num_samples) + " samples at " + fmt_rate(m.analog.rate) +
                          " Hz): " + target + " holds no analog data");
    if (!m.analog.platforms.empty())
      s.dropped.push_back(std::to_string(m.analog.platforms.size()) + " force platforms: " + target +
                          " holds none");
    if (!m.events.empty())
      s.dropped.push_back(std::to_string(m.events.size()) + " events: " + target + " holds none");
    m.analog = {};
    m.events.clear();
  }
  if (s.output_format == Format::kCsv && !m.meta.length_unit.empty() && m.meta.length_unit != "mm")
    s.dropped.push_back("length unit " + m.meta.length_unit + ": marker CSV is written in mm");
  write_motion_as(m, out, s.output_format);
  s.frames = m.num_frames;
  s.names = m.num_markers();
  s.fps = m.fps;
  s.first_frame = m.first_frame;
  const std::string& lu = m.meta.length_unit;
  s.length_unit = s.output_format == Format::kCsv ? "mm" : (lu == "cm" || lu == "m" ? lu : "mm");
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
