// Text marker formats: TRC (OpenSim / Motion Analysis), marker CSV (the VHDC layout) and
// the MANN dog joint-position text; writers for TRC and marker CSV.
//
// All readers parse numbers with std::from_chars over the whole file in memory. A data row
// that is cut short is dropped with a warning when it is the last row of the file (a
// recording stopped mid-write) and is a FormatError naming the line anywhere else.
#include <array>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "io/formats_internal.hpp"
#include "io/text_util.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"

namespace quadmotion::io {

namespace {

using detail::Cell;
using detail::line_col_place;
using detail::line_place;
using detail::shown;

// The MANN capture's rate (data README); the joint text itself states none.
constexpr double kDogJointFps = 60.0;

// MANN joint order (data README): BVH traversal order with end sites, named as read_bvh
// names them so that the two readers can be compared joint by joint.
const std::array<const char*, 27> kDogJointNames = {
    "Hips",         "Spine",        "Spine1",      "Neck",          "Head",         "HeadSite",
    "LeftShoulder", "LeftArm",      "LeftForeArm", "LeftHand",      "LeftHandSite", "RightShoulder",
    "RightArm",     "RightForeArm", "RightHand",   "RightHandSite", "LeftUpLeg",    "LeftLeg",
    "LeftFoot",     "LeftFootSite", "RightUpLeg",  "RightLeg",      "RightFoot",    "RightFootSite",
    "Tail",         "Tail1",        "Tail1Site"};

// Stores x, y, z into a frame; one missing axis makes the whole marker missing.
inline void store(float* out, double x, double y, double z, double scale) {
  if (std::isnan(x) || std::isnan(y) || std::isnan(z)) {
    out[0] = out[1] = out[2] = kMissing;
  } else {
    out[0] = static_cast<float>(x * scale), out[1] = static_cast<float>(y * scale),
    out[2] = static_cast<float>(z * scale);
  }
}

Motion make_motion(std::vector<std::string> names, std::vector<float> data, double fps) {
  Motion m;
  m.fps = fps;
  m.num_frames = names.empty() ? 0 : static_cast<int64_t>(data.size() / (names.size() * 3));
  m.markers = std::move(names);
  m.xyz = std::move(data);
  return m;
}

char guess_delimiter(std::string_view header) {
  if (header.find(',') != std::string_view::npos) return ',';
  if (header.find(';') != std::string_view::npos) return ';';
  return '\t';
}

bool is_frame_column(std::string_view s) {
  return detail::iequals(s, "frame") || detail::iequals(s, "frame#") || detail::iequals(s, "frames") ||
         detail::iequals(s, "frame_number") || detail::iequals(s, "frame number");
}
bool is_time_column(std::string_view s) {
  return detail::iequals(s, "time") || detail::iequals(s, "time (s)") || detail::iequals(s, "time_s") ||
         detail::iequals(s, "time[s]") || detail::iequals(s, "t");
}

// Splits "<Name>X", "<Name>_x", "<Name>.x" or "<Name> X" into name and axis (0..2);
// false when the column does not end in an axis letter.
bool split_axis(std::string_view col, std::string_view* name, int* axis) {
  if (col.size() < 2) return false;
  const char c = col.back();
  int a = -1;
  if (c == 'X' || c == 'x') a = 0;
  if (c == 'Y' || c == 'y') a = 1;
  if (c == 'Z' || c == 'z') a = 2;
  if (a < 0) return false;
  std::string_view base = col.substr(0, col.size() - 1);
  const bool lower = (c >= 'a');
  bool separated = false;
  while (!base.empty() &&
         (base.back() == '_' || base.back() == '.' || base.back() == ' ' || base.back() == ':'))
    base.remove_suffix(1), separated = true;
  // A lower-case axis needs a separator ("Head_x"), or "Headx" would be read as a name.
  if (base.empty() || (lower && !separated)) return false;
  *name = base;
  *axis = a;
  return true;
}

// First frame number of a Frame column: the first row's value when it is a whole number.
int64_t first_frame_of(const std::vector<double>& frame_numbers) {
  if (frame_numbers.empty()) return 1;
  const double v = frame_numbers.front();
  if (std::isfinite(v) && v == std::floor(v) && v >= 0 && v < 1e12) return static_cast<int64_t>(v);
  return 1;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Marker CSV

Motion read_marker_csv(const std::filesystem::path& path, const ReadOptions& options, Warnings* warnings) {
  return read_marker_csv_text(detail::slurp(path), path.string(), options, warnings);
}

Motion read_marker_csv_text(std::string_view text, const std::string& name, const ReadOptions& options,
                            Warnings* warnings) {
  const std::string& file = name;
  const std::filesystem::path path(name);
  detail::Lines lines(text);
  std::string_view line;
  while (lines.next(&line) && detail::is_blank(line)) {
  }
  if (detail::is_blank(line)) throw FormatError(file, "", "empty file: expected a header row");
  const int64_t header_line = lines.number();
  const char delim = guess_delimiter(line);
  std::vector<std::string_view> cells;
  detail::split_cells(line, delim, &cells);

  // Column roles: -1 frame, -2 time, -3 ignored (empty trailing header), else 3 * marker + axis.
  std::vector<int> role(cells.size(), -3);
  std::vector<std::string> names;
  int frame_col = -1, time_col = -1;
  // Columns after the markers that are not markers (a reconstruction's azimuth, scale, ...)
  // are ignored together with everything after them, and named in a warning.
  std::vector<std::string> ignored;
  for (size_t c = 0; c < cells.size(); ++c) {
    const std::string_view h = cells[c];
    if (h.empty() && c + 1 == cells.size()) continue;  // trailing delimiter
    {
      std::string_view b;
      int ax = 0;
      if (!ignored.empty() ||
          (!names.empty() && !is_frame_column(h) && !is_time_column(h) && !split_axis(h, &b, &ax))) {
        ignored.emplace_back(h);
        continue;
      }
    }
    if (is_frame_column(h) && frame_col < 0) {
      role[c] = -1, frame_col = static_cast<int>(c);
      continue;
    }
    if (is_time_column(h) && time_col < 0) {
      role[c] = -2, time_col = static_cast<int>(c);
      continue;
    }
    std::string_view base;
    int axis = 0;
    if (!split_axis(h, &base, &axis) || axis != 0)
      throw FormatError(file, line_col_place(header_line, c),
                        "expected Frame, Time or a <Name>X column starting a marker, found " + shown(h));
    for (int a = 1; a < 3; ++a) {
      std::string_view b2;
      int a2 = 0;
      if (c + a >= cells.size() || !split_axis(cells[c + a], &b2, &a2) || b2 != base || a2 != a)
        throw FormatError(
            file, line_col_place(header_line, c + a),
            std::string("expected ") + shown(std::string(base) + (a == 1 ? "Y" : "Z")) + " after " +
                shown(h) + ", found " +
                (c + a < cells.size() ? shown(cells[c + a]) : std::string("the end of the row")));
    }
    const int m = static_cast<int>(names.size());
    for (const auto& n : names)
      if (n == base)
        throw FormatError(file, line_col_place(header_line, c), "marker " + shown(base) + " appears twice");
    names.emplace_back(base);
    for (int a = 0; a < 3; ++a) role[c + a] = m * 3 + a;
    c += 2;
  }
  if (names.empty())
    throw FormatError(file, line_place(header_line), "no <Name>X,<Name>Y,<Name>Z marker columns");
  if (!ignored.empty() && warnings) {
    std::string list;
    for (size_t i = 0; i < ignored.size() && i < 6; ++i) list += (i ? ", " : "") + ignored[i];
    if (ignored.size() > 6) list += ", ...";
    warnings->push_back(file + ": " + std::to_string(ignored.size()) +
                        " columns after the markers are not marker coordinates and were ignored: " + list);
  }
  const std::vector<std::string> header(cells.begin(), cells.end());
  size_t needed = cells.size();  // cells a complete row has (a trailing empty header cell may be absent)
  while (needed > 0 && role[needed - 1] == -3) --needed;

  const size_t stride = names.size() * 3;
  const double scale = options.unit_mm > 0 ? options.unit_mm : 1.0;
  std::vector<float> data;
  data.reserve(text.size() / (stride * 8 + 8) * stride + stride);
  std::vector<double> times, index;
  std::vector<double> row(stride);
  int64_t rows = 0, first_frame = 1;
  while (lines.next(&line)) {
    if (detail::is_blank(line)) continue;
    detail::split_cells(line, delim, &cells);
    if (cells.size() < needed) {
      if (lines.only_blank_left()) {
        if (warnings)
          warnings->push_back(file + ": " + line_place(lines.number()) + ": last row is cut short (" +
                              std::to_string(cells.size()) + " of " + std::to_string(needed) +
                              " cells), dropped it");
        break;
      }
      throw FormatError(
          file, line_place(lines.number()),
          "expected " + std::to_string(needed) + " cells, found " + std::to_string(cells.size()));
    }
    for (size_t c = ignored.empty() ? needed : header.size(); c < cells.size(); ++c)
      if (!cells[c].empty())
        throw FormatError(file, line_col_place(lines.number(), c),
                          "expected " + std::to_string(needed) + " cells, found more: " + shown(cells[c]));
    double frame_no = static_cast<double>(rows + 1), t = std::numeric_limits<double>::quiet_NaN();
    for (size_t c = 0; c < needed; ++c) {
      double v;
      const Cell k = detail::parse_cell(cells[c], &v);
      if (k == Cell::kBad)
        throw FormatError(file, line_col_place(lines.number(), c),
                          "column " + shown(header[c]) + ": expected a number, found " + shown(cells[c]));
      const int r = role[c];
      if (r >= 0)
        row[static_cast<size_t>(r)] = v;
      else if (r == -1 && k == Cell::kNumber)
        frame_no = v;
      else if (r == -2)
        t = v;
    }
    const size_t at = data.size();
    data.resize(at + stride);
    for (size_t m = 0; m < names.size(); ++m)
      store(data.data() + at + m * 3, row[m * 3], row[m * 3 + 1], row[m * 3 + 2], scale);
    if (time_col >= 0 && !std::isnan(t)) times.push_back(t), index.push_back(frame_no);
    if (rows == 0 && frame_col >= 0) first_frame = first_frame_of({frame_no});
    ++rows;
  }

  // The Time column's rate; a given rate wins over it, with a warning when they disagree.
  const double own = time_col >= 0 ? detail::estimate_rate(times, index) : 0.0;
  double fps = options.fps;
  if (fps > 0) {
    if (own > 0 && detail::rates_differ(own, fps) && warnings)
      warnings->push_back(detail::rate_override_warning(file, "Time column", own, fps));
  } else {
    if (time_col < 0)
      throw FormatError(file, "", "frame rate unknown: the file has no Time column; pass --input-fps");
    fps = own;
    if (!(fps > 0))
      throw FormatError(
          file, "",
          "frame rate unknown: the Time column does not increase over two or more rows; pass --input-fps");
  }
  Motion m = make_motion(std::move(names), std::move(data), fps);
  if (options.up) detail::rotate_to_z_up(&m, *options.up);
  detail::set_meta_from_path(&m.meta, path);
  m.first_frame = first_frame;
  // A unit given by option is the file's unit; CSV itself names none (mm by default).
  if (options.unit_mm == 10.0) m.meta.length_unit = "cm";
  if (options.unit_mm == 1000.0) m.meta.length_unit = "m";
  return m;
}

// ---------------------------------------------------------------------------------------
// Dog joint text

Motion read_dog_joints(const std::filesystem::path& path, const ReadOptions& options, Warnings* warnings) {
  const std::string file = path.string();
  const std::string text = detail::slurp(path);
  constexpr size_t kValues = kDogJointNames.size() * 3;
  const double scale = options.unit_mm > 0 ? options.unit_mm : 1000.0;
  const UpAxis up = options.up.value_or(UpAxis::kY);
  detail::Lines lines(text);
  std::string_view line;
  std::vector<std::string_view> cells;
  std::vector<float> data;
  data.reserve(text.size() / 9 + kValues);
  while (lines.next(&line)) {
    if (detail::is_blank(line)) continue;
    detail::split_runs(line, ", \t;", &cells);
    if (cells.size() != kValues) {
      if (cells.size() < kValues && lines.only_blank_left()) {
        if (warnings)
          warnings->push_back(file + ": " + line_place(lines.number()) + ": last row is cut short (" +
                              std::to_string(cells.size()) + " of 81 numbers), dropped it");
        break;
      }
      throw FormatError(file, line_place(lines.number()),
                        "expected 81 numbers (27 joints x 3), found " + std::to_string(cells.size()));
    }
    const size_t at = data.size();
    data.resize(at + kValues);
    for (size_t j = 0; j < kDogJointNames.size(); ++j) {
      double v[3];
      for (int a = 0; a < 3; ++a) {
        const size_t c = j * 3 + static_cast<size_t>(a);
        if (detail::parse_cell(cells[c], &v[a]) == Cell::kBad)
          throw FormatError(file, line_place(lines.number()) + ", value " + std::to_string(c + 1),
                            "expected a number, found " + shown(cells[c]));
      }
      const auto p = detail::to_z_up(up, v[0], v[1], v[2]);
      store(data.data() + at + j * 3, p[0], p[1], p[2], scale);
    }
  }
  std::vector<std::string> names(kDogJointNames.begin(), kDogJointNames.end());
  // The text holds no rate; the MANN capture's 60 fps is assumed, and said so.
  if (!(options.fps > 0) && warnings)
    warnings->push_back(file + ": dog joint text carries no frame rate; " + detail::fmt_rate(kDogJointFps) +
                        " fps assumed (the MANN capture's rate; set it with --input-fps)");
  Motion m = make_motion(std::move(names), std::move(data), options.fps > 0 ? options.fps : kDogJointFps);
  detail::set_meta_from_path(&m.meta, path);
  return m;
}

// ---------------------------------------------------------------------------------------
// TRC

namespace {

// TRC cells: tab separated (empty cells kept); a line without tabs is split at blanks.
void split_trc(std::string_view line, std::vector<std::string_view>* cells) {
  if (line.find('\t') != std::string_view::npos) {
    detail::split_cells(line, '\t', cells);
  } else {
    detail::split_runs(line, " ", cells);
  }
}

void non_empty(std::vector<std::string_view>* cells) {
  std::erase_if(*cells, [](std::string_view s) { return s.empty(); });
}

double trc_unit_mm(std::string_view u) {
  if (detail::iequals(u, "mm") || detail::iequals(u, "millimeters") || detail::iequals(u, "millimetres"))
    return 1.0;
  if (detail::iequals(u, "cm") || detail::iequals(u, "centimeters") || detail::iequals(u, "centimetres"))
    return 10.0;
  if (detail::iequals(u, "m") || detail::iequals(u, "meters") || detail::iequals(u, "metres")) return 1000.0;
  return 0.0;
}

}  // namespace

Motion read_trc(const std::filesystem::path& path, Warnings* warnings) {
  return read_trc_text(detail::slurp(path), path.string(), warnings);
}

// Over 80 lines: the five TRC header rows and the data rows are read in file order, each row
// checked against the counts of the rows before it.
Motion read_trc_text(std::string_view text, const std::string& name, Warnings* warnings) {
  const std::string& file = name;
  const std::filesystem::path path(name);
  detail::Lines lines(text);
  std::string_view line;
  std::vector<std::string_view> cells, keys;
  auto header_line = [&](const char* what) {
    if (!lines.next(&line))
      throw FormatError(file, line_place(lines.number() + 1),
                        std::string("expected ") + what + ", found end of file");
  };
  header_line("the PathFileType line");
  detail::split_runs(line, " \t", &cells);
  if (cells.empty() || cells[0] != "PathFileType")
    throw FormatError(file, line_place(1),
                      "expected 'PathFileType' (TRC header), found " +
                          shown(cells.empty() ? std::string_view{} : cells[0]));
  header_line("the header keys (DataRate, CameraRate, NumFrames, NumMarkers, Units, ...)");
  split_trc(line, &keys);
  non_empty(&keys);
  header_line("the header values");
  split_trc(line, &cells);
  non_empty(&cells);
  if (cells.size() != keys.size())
    throw FormatError(file, line_place(3),
                      std::to_string(keys.size()) + " header keys on line 2 but " +
                          std::to_string(cells.size()) + " values");
  double data_rate = 0, camera_rate = 0, unit_mm = 1.0;
  int64_t num_frames = -1, num_markers = -1;
  bool have_units = false;
  for (size_t i = 0; i < keys.size(); ++i) {
    double v = 0;
    if (keys[i] == "DataRate" || keys[i] == "CameraRate" || keys[i] == "NumFrames" ||
        keys[i] == "NumMarkers") {
      if (!detail::parse_double(cells[i], &v))
        throw FormatError(file, line_col_place(3, i),
                          "expected a number for " + std::string(keys[i]) + ", found " + shown(cells[i]));
    }
    if (keys[i] == "DataRate") data_rate = v;
    if (keys[i] == "CameraRate") camera_rate = v;
    if (keys[i] == "NumFrames") {
      if (v < 0 || v > 1e12 || v != std::floor(v))
        throw FormatError(file, line_col_place(3, i), "expected a frame count, found " + shown(cells[i]));
      num_frames = static_cast<int64_t>(v);
    }
    if (keys[i] == "NumMarkers") {
      if (v < 0 || v > 1e6 || v != std::floor(v))
        throw FormatError(file, line_col_place(3, i), "expected a marker count, found " + shown(cells[i]));
      num_markers = static_cast<int64_t>(v);
    }
    if (keys[i] == "Units") {
      unit_mm = trc_unit_mm(cells[i]), have_units = true;
      if (unit_mm == 0)
        throw FormatError(file, line_col_place(3, i), "expected Units mm, cm or m, found " + shown(cells[i]));
    }
  }
  if (num_markers < 0) throw FormatError(file, line_place(2), "the header has no NumMarkers key");
  if (!have_units && warnings) warnings->push_back(file + ": TRC header has no Units, assuming mm");

  header_line("the Frame#/Time/marker names row");
  const int64_t names_line = lines.number();
  split_trc(line, &cells);
  non_empty(&cells);
  if (cells.size() < 2 || !detail::iequals(cells[0], "Frame#") || !detail::iequals(cells[1], "Time"))
    throw FormatError(file, line_place(names_line),
                      "expected 'Frame#', 'Time' and the marker names, found " + shown(line));
  std::vector<std::string> names;
  for (size_t i = 2; i < cells.size(); ++i) {
    for (const auto& n : names)
      if (n == cells[i])
        throw FormatError(file, line_place(names_line), "marker " + shown(cells[i]) + " appears twice");
    names.emplace_back(cells[i]);
  }
  if (static_cast<int64_t>(names.size()) != num_markers)
    throw FormatError(file, line_place(names_line),
                      "NumMarkers is " + std::to_string(num_markers) + " but " +
                          std::to_string(names.size()) + " marker names follow");
  header_line("the X1 Y1 Z1 row");

  const size_t stride = names.size() * 3, needed = stride + 2;
  std::vector<float> data;
  data.reserve(text.size() / (stride * 8 + 8) * stride + stride);
  std::vector<double> times, index;
  int64_t rows = 0;
  while (lines.next(&line)) {
    if (detail::is_blank(line)) continue;
    split_trc(line, &cells);
    // Trailing empty cells may be left out when the line ends with a tab (missing markers).
    if (cells.size() < needed && !line.empty() && line.back() == '\t') cells.resize(needed);
    if (cells.size() < needed) {
      if (lines.only_blank_left()) {
        if (warnings)
          warnings->push_back(file + ": " + line_place(lines.number()) + ": last row is cut short (" +
                              std::to_string(cells.size()) + " of " + std::to_string(needed) +
                              " cells), dropped it");
        break;
      }
      throw FormatError(file, line_place(lines.number()),
                        "expected " + std::to_string(needed) + " cells (Frame#, Time, " +
                            std::to_string(stride) + " coordinates), found " + std::to_string(cells.size()));
    }
    for (size_t c = needed; c < cells.size(); ++c)
      if (!cells[c].empty())
        throw FormatError(file, line_col_place(lines.number(), c),
                          "expected " + std::to_string(needed) + " cells, found more: " + shown(cells[c]));
    double v[3];
    for (size_t c = 0; c < 2; ++c)
      if (detail::parse_cell(cells[c], &v[c]) == Cell::kBad)
        throw FormatError(file, line_col_place(lines.number(), c),
                          "expected a number, found " + shown(cells[c]));
    if (!std::isnan(v[1])) times.push_back(v[1]), index.push_back(std::isnan(v[0]) ? rows + 1.0 : v[0]);
    const size_t at = data.size();
    data.resize(at + stride);
    for (size_t m = 0; m < names.size(); ++m) {
      for (int a = 0; a < 3; ++a) {
        const size_t c = 2 + m * 3 + static_cast<size_t>(a);
        if (detail::parse_cell(cells[c], &v[a]) == Cell::kBad)
          throw FormatError(file, line_col_place(lines.number(), c),
                            "marker " + shown(names[m]) + ": expected a number, found " + shown(cells[c]));
      }
      store(data.data() + at + m * 3, v[0], v[1], v[2], unit_mm);
    }
    ++rows;
  }
  if (num_frames >= 0 && num_frames != rows && warnings)
    warnings->push_back(file + ": header says NumFrames " + std::to_string(num_frames) + ", the file holds " +
                        std::to_string(rows) + " rows");
  double fps = data_rate > 0 ? data_rate : camera_rate;
  if (!(fps > 0)) fps = detail::estimate_rate(times, index);
  if (!(fps > 0))
    throw FormatError(file, line_place(3),
                      "frame rate unknown: DataRate is not positive and no Time column helps");
  Motion m = make_motion(std::move(names), std::move(data), fps);
  detail::set_meta_from_path(&m.meta, path);
  m.first_frame = first_frame_of(index);
  m.meta.length_unit = unit_mm == 1.0 ? "mm" : unit_mm == 10.0 ? "cm" : "m";
  return m;
}

// ---------------------------------------------------------------------------------------
// Writers

namespace {

// CSV cell text for a name: quoted when it holds a delimiter or a quote.
void append_csv_name(std::string* out, const std::string& name) {
  if (name.find_first_of(",\"\n\r") == std::string::npos) {
    out->append(name);
    return;
  }
  out->push_back('"');
  for (char c : name) {
    if (c == '"') out->push_back('"');
    out->push_back(c);
  }
  out->push_back('"');
}

// Data rows shared by the CSV and TRC writers: the file's frame number (first_frame + f),
// time in seconds (Motion::time_of), then x, y, z per marker in units of `unit_mm`; a missing
// marker writes `missing` in its three cells.
void append_data_rows(std::string* out, const Motion& motion, char sep, const char* missing,
                      double unit_mm = 1.0) {
  const float inv = static_cast<float>(1.0 / unit_mm);
  for (int64_t f = 0; f < motion.num_frames; ++f) {
    *out += std::to_string(motion.first_frame + f);
    out->push_back(sep);
    detail::append_double(out, motion.time_of(f));
    for (int m = 0; m < motion.num_markers(); ++m) {
      const float* p = motion.at(f, m);
      for (int a = 0; a < 3; ++a) {
        out->push_back(sep);
        if (std::isnan(p[0]))
          *out += missing;
        else
          detail::append_float(out, unit_mm == 1.0 ? p[a] : p[a] * inv);
      }
    }
    out->push_back('\n');
  }
}

}  // namespace

void write_marker_csv(const Motion& motion, const std::filesystem::path& path) {
  motion.validate();
  std::string out;
  out.reserve(static_cast<size_t>(motion.num_frames) * (static_cast<size_t>(motion.stride()) * 11 + 16) +
              256);
  out += "Frame,Time";
  for (const auto& n : motion.markers) {
    for (const char* axis : {"X", "Y", "Z"}) {
      out.push_back(',');
      append_csv_name(&out, n + axis);
    }
  }
  out.push_back('\n');
  append_data_rows(&out, motion, ',', "");  // missing = empty cells
  detail::write_atomically(path, out);
}

// Layout of OpenSim's TRCFileAdapter: the eight header keys in its order, tab separated,
// marker names each followed by three tabs, X1 Y1 Z1 labels, one blank line, then rows.
// Missing samples are written as NaN: every OpenSim version reads that back as NaN, while
// empty cells are dropped by some of its tokenisers (our reader accepts both).
void write_trc(const Motion& motion, const std::filesystem::path& path) {
  motion.validate();
  for (const auto& n : motion.markers)
    if (n.find_first_of("\t\r\n") != std::string::npos || detail::is_blank(n))
      throw InvalidArgument("marker name " + shown(n) + " cannot be written to TRC (blank or holds a tab)");
  std::string out;
  out.reserve(static_cast<size_t>(motion.num_frames) * (static_cast<size_t>(motion.stride()) * 11 + 16) +
              512);
  std::string rate;
  detail::append_double(&rate, motion.fps);
  const std::string frames = std::to_string(motion.num_frames),
                    markers = std::to_string(motion.num_markers());
  const std::string& lu = motion.meta.length_unit;
  const std::string unit = lu == "cm" || lu == "m" ? lu : "mm";
  const double unit_mm = unit == "cm" ? 10.0 : unit == "m" ? 1000.0 : 1.0;
  out += "PathFileType\t4\t(X/Y/Z)\t" + path.filename().string() + "\n";
  out +=
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
  out += rate + "\t" + rate + "\t" + frames + "\t" + markers + "\t" + unit + "\t" + rate + "\t" +
         std::to_string(motion.first_frame) + "\t" + frames + "\n";
  out += "Frame#\tTime";
  for (const auto& n : motion.markers) out += "\t" + n + "\t\t";
  out += "\n\t";
  for (int m = 1; m <= motion.num_markers(); ++m) {
    const std::string k = std::to_string(m);
    out += "\tX" + k + "\tY" + k + "\tZ" + k;
  }
  out += "\n\n";
  append_data_rows(&out, motion, '\t', "NaN", unit_mm);
  detail::write_atomically(path, out);
}

}  // namespace quadmotion::io

namespace quadmotion::io::detail {

namespace {
bool sniff_trc(std::string_view head) { return trim(first_line(head)).substr(0, 12) == "PathFileType"; }

bool sniff_dog_joints(std::string_view head) {
  const std::string_view line = first_line(head);
  std::vector<std::string_view> cells;
  split_runs(line, ", \t;", &cells);
  if (cells.size() != kDogJointNames.size() * 3) return false;
  double v;
  for (auto c : cells)
    if (!parse_double(c, &v)) return false;
  return true;
}

Motion read_trc_row(const std::filesystem::path& path, const ReadOptions& options, Warnings* warnings) {
  Motion m = read_trc(path, warnings);
  apply_read_options(&m, options, path, "trc", warnings);
  return m;
}

Motion read_trc_memory(std::span<const std::byte> bytes, const std::string& name, const ReadOptions& options,
                       Warnings* warnings) {
  Motion m = read_trc_text(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), name,
                           warnings);
  apply_memory_options(&m, options, false);
  return m;
}

// The marker CSV reader takes the options itself (up axis, rate, unit).
Motion read_marker_csv_memory(std::span<const std::byte> bytes, const std::string& name,
                              const ReadOptions& options, Warnings* warnings) {
  return read_marker_csv_text(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
                              name, options, warnings);
}
}  // namespace

const FormatSpec& trc_format() {
  static const FormatSpec spec{
      .format = Format::kTrc,
      .name = "trc",
      .title = "TRC",
      .extensions = {".trc"},
      .extension_decides = true,
      .sniff_scope = SniffScope::kAnyExtension,
      .sniff = sniff_trc,
      .z_up_by_default = true,
      .holds = kHoldsLengthUnit,
      .read = read_trc_row,
      .read_memory = read_trc_memory,
      .write = write_trc,
  };
  return spec;
}

// The fallback of .csv: a CSV that is neither DeepLabCut nor 2D (keypoints2d.cpp's sniffs).
const FormatSpec& marker_csv_format() {
  static const FormatSpec spec{
      .format = Format::kCsv,
      .name = "csv",
      .title = "marker CSV",
      .extensions = {".csv"},
      .z_up_by_default = true,
      .read = read_marker_csv,
      .read_memory = read_marker_csv_memory,
      .write = write_marker_csv,
  };
  return spec;
}

const FormatSpec& dog_joints_format() {
  static const FormatSpec spec{
      .format = Format::kDogJoints,
      .name = "dog-joints",
      .title = "MANN dog joint text",
      .extensions = {".txt"},
      .sniff_scope = SniffScope::kAnyExtension,
      .sniff = sniff_dog_joints,
      .sniff_failure = "a .txt file must hold 81 numbers per line (MANN dog joints); pass --format",
      .read = read_dog_joints,
      .read_only_reason = "the MANN dog joint text is read only; write c3d, trc or csv",
  };
  return spec;
}

}  // namespace quadmotion::io::detail
