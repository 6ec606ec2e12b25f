// Format names, detection and dispatch of the readers and writers.
//
// Detection goes by extension first; a .csv is sniffed (a DeepLabCut "scorer" row, 2D
// point columns, or 3D marker columns), a .txt must hold 81 numbers per line (MANN dog
// joints), and a file with another extension is recognised by its first bytes when possible.
#include "quadmotion/io.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "io/text_util.hpp"
#include "quadmotion/error.hpp"

namespace quadmotion::io {

namespace {

std::string lower_extension(const std::filesystem::path& path) {
  std::string e = path.extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

// The first `n` bytes of a file (fewer when it is shorter); throws when it cannot be opened.
std::string head(const std::filesystem::path& path, size_t n) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw FormatError(path.string(), "", "cannot open the file for reading");
  std::string s(n, '\0');
  s.resize(std::fread(s.data(), 1, n, f));
  std::fclose(f);
  return s;
}

// First non-blank line of a text head.
std::string_view first_line(std::string_view text) {
  detail::Lines lines(text);
  std::string_view line;
  while (lines.next(&line))
    if (!detail::is_blank(line)) return line;
  return {};
}

// A .csv is DeepLabCut when its first cell is "scorer"; 2D when its point columns are
// x/y pairs without any Z column; 3D marker CSV otherwise.
Format sniff_csv(std::string_view text) {
  const std::string_view line = first_line(text);
  std::vector<std::string_view> cells;
  detail::split_cells(line, line.find(',') != std::string_view::npos ? ',' : ';', &cells);
  if (!cells.empty() && cells[0] == "scorer") return Format::kDlc;
  // Axis columns: "<Name>X" (upper case) or "<name>_x" / ".x" / " x" (any case).
  auto axis_of = [](std::string_view c) -> char {
    if (c.size() < 2) return 0;
    const char b = c.back(), sep = c[c.size() - 2];
    if (b == 'X' || b == 'Y' || b == 'Z') return static_cast<char>(b - 'A' + 'a');
    if ((b == 'x' || b == 'y' || b == 'z') && (sep == '_' || sep == '.' || sep == ' ')) return b;
    return 0;
  };
  bool has_z = false, has_x = false;
  for (auto c : cells) {
    const char a = axis_of(c);
    has_z |= a == 'z';
    has_x |= a == 'x';
  }
  if (has_x && !has_z) return Format::kCsv2d;
  return Format::kCsv;
}

bool looks_like_dog_joints(std::string_view text) {
  const std::string_view line = first_line(text);
  std::vector<std::string_view> cells;
  detail::split_runs(line, ", \t;", &cells);
  if (cells.size() != 81) return false;
  double v;
  for (auto c : cells)
    if (!detail::parse_double(c, &v)) return false;
  return true;
}

}  // namespace

std::string format_name(Format f) {
  switch (f) {
    case Format::kAuto:
      return "auto";
    case Format::kC3d:
      return "c3d";
    case Format::kBvh:
      return "bvh";
    case Format::kTrc:
      return "trc";
    case Format::kCsv:
      return "csv";
    case Format::kDogJoints:
      return "dog-joints";
    case Format::kDlc:
      return "dlc";
    case Format::kCsv2d:
      return "csv2d";
    case Format::kDlcH5:
      return "dlc-h5";
  }
  return "unknown";
}

bool is_2d_format(Format f) { return f == Format::kDlc || f == Format::kDlcH5 || f == Format::kCsv2d; }

double parse_length_unit(const std::string& name) {
  if (detail::iequals(name, "mm")) return 1.0;
  if (detail::iequals(name, "cm")) return 10.0;
  if (detail::iequals(name, "m")) return 1000.0;
  if (detail::iequals(name, "in")) return 25.4;
  throw InvalidArgument("unknown length unit '" + name + "'; expected mm, cm, m or in");
}

Format parse_format(const std::string& name) {
  for (Format f : {Format::kAuto, Format::kC3d, Format::kBvh, Format::kTrc, Format::kCsv, Format::kDogJoints,
                   Format::kDlc, Format::kCsv2d, Format::kDlcH5})
    if (detail::iequals(name, format_name(f))) return f;
  throw InvalidArgument("unknown format '" + name +
                        "'; expected auto, c3d, bvh, trc, csv, dog-joints, dlc, dlc-h5 or csv2d");
}

Format detect_format(const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".c3d") return Format::kC3d;
  if (ext == ".bvh") return Format::kBvh;
  if (ext == ".trc") return Format::kTrc;
  if (ext == ".h5" || ext == ".hdf5" || ext == ".hdf") return Format::kDlcH5;
  const std::string text = head(path, 8192);
  if (text.rfind("\x89HDF\r\n\x1a\n", 0) == 0) return Format::kDlcH5;  // the HDF5 signature
  if (ext == ".csv") return sniff_csv(text);
  if (ext == ".txt") {
    if (looks_like_dog_joints(text)) return Format::kDogJoints;
    throw FormatError(path.string(), "",
                      "a .txt file must hold 81 numbers per line (MANN dog joints); pass --format");
  }
  // Unknown extension: recognise the content.
  const std::string_view line = detail::trim(first_line(text));
  if (line.substr(0, 9) == "HIERARCHY") return Format::kBvh;
  if (line.substr(0, 12) == "PathFileType") return Format::kTrc;
  if (text.size() >= 512 && text[1] == 'P') return Format::kC3d;  // C3D header word 1: 0x50 in byte 2
  if (looks_like_dog_joints(text)) return Format::kDogJoints;
  throw InvalidArgument(
      "cannot tell the format of " + path.string() +
      " from its extension or content; pass --format (c3d, bvh, trc, csv, dog-joints, dlc, dlc-h5, csv2d)");
}

namespace {
// A given rate wins over the file's own; a disagreement is reported, never silent.
void override_rate(Motion* m, double fps, const std::filesystem::path& path, Warnings* warnings) {
  if (!(fps > 0)) return;
  if (m->fps > 0 && detail::rates_differ(m->fps, fps) && warnings)
    warnings->push_back(detail::rate_override_warning(path.string(), "file", m->fps, fps));
  m->fps = fps;
}
}  // namespace

Motion read_motion(const std::filesystem::path& path, const ReadOptions& options, Warnings* warnings) {
  if (!(options.fps >= 0) || !std::isfinite(options.fps))
    throw InvalidArgument("fps must be positive (or 0 for the file's own), found " +
                          std::to_string(options.fps));
  if (!(options.unit_mm >= 0) || !std::isfinite(options.unit_mm))
    throw InvalidArgument(
        "unit must be a positive number of millimetres (or 0 for the format's default), found " +
        std::to_string(options.unit_mm));
  if (!std::filesystem::exists(path)) throw InvalidArgument("no such file: " + path.string());
  const Format f = options.format == Format::kAuto ? detect_format(path) : options.format;
  Motion m;
  switch (f) {
    case Format::kC3d:
    case Format::kTrc:
      // These readers take no options: the up axis and a forced rate are applied here.
      m = f == Format::kC3d ? read_c3d(path, warnings) : read_trc(path, warnings);
      if (options.up) detail::rotate_to_z_up(&m, *options.up);
      override_rate(&m, options.fps, path, warnings);
      if (options.unit_mm > 0 && warnings)
        warnings->push_back(path.string() + ": --unit is ignored for " + format_name(f) +
                            " (the file states its units)");
      break;
    case Format::kBvh:
      m = read_bvh(path, options, warnings);
      override_rate(&m, options.fps, path, warnings);
      break;
    case Format::kCsv:
      m = read_marker_csv(path, options, warnings);
      break;
    case Format::kDogJoints:
      m = read_dog_joints(path, options, warnings);
      break;
    case Format::kDlc:
    case Format::kCsv2d:
    case Format::kDlcH5:
      throw InvalidArgument(path.string() + " is a 2D keypoint file (" + format_name(f) +
                            "), not 3D motion: give it as 2D input (--input2d of recognize and reconstruct; "
                            "read_track2d in the library)");
    case Format::kAuto:
      break;
  }
  if (m.meta.name.empty()) m.meta.name = path.stem().string();
  if (m.meta.source.empty()) m.meta.source = path.string();
  return m;
}

Motion read_motion_bytes(std::span<const std::byte> bytes, const std::string& name,
                         const ReadOptions& options, Warnings* warnings) {
  if (!(options.fps >= 0) || !std::isfinite(options.fps))
    throw InvalidArgument("fps must be positive (or 0 for the file's own), found " +
                          std::to_string(options.fps));
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  Format f = options.format;
  if (f == Format::kAuto) {
    const std::string ext = lower_extension(name);
    if (ext == ".c3d")
      f = Format::kC3d;
    else if (ext == ".bvh")
      f = Format::kBvh;
    else if (ext == ".trc")
      f = Format::kTrc;
    else if (ext == ".csv")
      f = sniff_csv(text.substr(0, 8192));
    else
      throw InvalidArgument("cannot tell the format of " + name +
                            " from its extension: expected .c3d, .bvh, .trc or .csv");
  }
  Motion m;
  switch (f) {
    case Format::kC3d:
      m = read_c3d_bytes(bytes, name, warnings);
      break;
    case Format::kTrc:
      m = read_trc_text(text, name, warnings);
      break;
    case Format::kBvh:
      m = read_bvh_text(text, name, options, warnings);
      break;
    case Format::kCsv:
      m = read_marker_csv_text(text, name, options, warnings);
      break;
    default:
      throw InvalidArgument(
          name + " is " + format_name(f) +
          ", which is not read from memory: expected C3D, BVH, TRC or marker CSV 3D motion");
  }
  if (f != Format::kCsv) {
    if (options.up && f != Format::kBvh) detail::rotate_to_z_up(&m, *options.up);
    if (options.fps > 0) m.fps = options.fps;
  }
  if (m.meta.name.empty()) m.meta.name = std::filesystem::path(name).stem().string();
  if (m.meta.source.empty()) m.meta.source = name;
  return m;
}

void write_motion(const Motion& motion, const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".c3d") return write_c3d(motion, path);
  if (ext == ".trc") return write_trc(motion, path);
  if (ext == ".csv") return write_marker_csv(motion, path);
  throw InvalidArgument("cannot write " + path.string() + ": the extension must be .c3d, .trc or .csv");
}

std::filesystem::path prepare_output_path(const std::filesystem::path& path, bool create_dirs) {
  const std::filesystem::path parent = path.parent_path();
  if (parent.empty() || std::filesystem::is_directory(parent)) return path;
  std::error_code ec;
  if (std::filesystem::exists(parent, ec))
    throw InvalidArgument(path.string() + ": " + parent.string() + " exists and is not a folder");
  // Only folders under the current directory are made; elsewhere a missing folder is more
  // likely a typo than a wish.
  const auto cwd = std::filesystem::current_path(ec);
  const auto abs = std::filesystem::weakly_canonical(std::filesystem::absolute(parent, ec), ec);
  const auto rel = abs.lexically_relative(cwd);
  const bool inside = !rel.empty() && *rel.begin() != "..";
  if (!create_dirs || !inside)
    throw InvalidArgument(
        path.string() + ": the folder " + parent.string() + " does not exist" +
        (inside ? "" : " (folders are created only under the current directory; create it first)"));
  std::filesystem::create_directories(parent, ec);
  if (ec) throw Error(path.string() + ": cannot create the folder " + parent.string() + ": " + ec.message());
  return path;
}

}  // namespace quadmotion::io
