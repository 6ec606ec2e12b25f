// 2D keypoint input: DeepLabCut CSV (labelled-data and prediction layouts, single or multi
// animal) and a generic 2D CSV, into a Track2D (frames x points x 2, NaN = missing); and a
// writer of DeepLabCut's prediction layout.
//
// DeepLabCut CSVs carry three header rows (scorer, bodyparts, coords; multi-animal files add
// "individuals" after scorer), then one row per frame. The leading index columns are those
// whose "coords" cell is empty: three in labelled data (labeled-data, video, image), one in
// predictions (the frame number). Coordinates come as x, y or x, y, likelihood per part.
#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "io/dlc_columns.hpp"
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

// What a column holds: an index cell, or coordinate `axis` (0 x, 1 y, 2 likelihood) of a point.
struct Column {
  int point = -1;  // -1: index (DLC) or frame, -2: time, -3: ignored
  int axis = 0;
};

struct Table {
  std::vector<std::string> points;
  std::vector<Column> columns;
  bool has_likelihood = false;
  int time_col = -1, frame_col = -1;
  size_t index_cols = 0;  // DLC: leading index columns joined into the frame name
};

Track2D read_rows(const std::string& file, detail::Lines* lines, char delim, const Table& t,
                  const Read2DOptions& options, Warnings* warnings) {
  const size_t np = t.points.size(), needed = t.columns.size();
  std::vector<float> xy, lk;
  std::vector<std::string> frame_names;
  std::vector<double> times, index;
  std::vector<std::string_view> cells;
  std::vector<double> row(np * 3);
  std::string_view line;
  int64_t rows = 0;
  while (lines->next(&line)) {
    if (detail::is_blank(line)) continue;
    detail::split_cells(line, delim, &cells);
    if (cells.size() < needed) {
      if (lines->only_blank_left()) {
        if (warnings)
          warnings->push_back(file + ": " + line_place(lines->number()) + ": last row is cut short (" +
                              std::to_string(cells.size()) + " of " + std::to_string(needed) +
                              " cells), dropped it");
        break;
      }
      throw FormatError(
          file, line_place(lines->number()),
          "expected " + std::to_string(needed) + " cells, found " + std::to_string(cells.size()));
    }
    for (size_t c = needed; c < cells.size(); ++c)
      if (!cells[c].empty())
        throw FormatError(file, line_col_place(lines->number(), c),
                          "expected " + std::to_string(needed) + " cells, found more: " + shown(cells[c]));
    std::string name;
    for (size_t c = 0; c < t.index_cols; ++c) {
      if (cells[c].empty()) continue;
      if (!name.empty()) name.push_back('/');
      name.append(cells[c]);
    }
    std::fill(row.begin(), row.end(), std::numeric_limits<double>::quiet_NaN());
    double frame_no = static_cast<double>(rows + 1), time = std::numeric_limits<double>::quiet_NaN();
    for (size_t c = t.index_cols; c < needed; ++c) {
      const Column& col = t.columns[c];
      if (col.point == -3) continue;
      double v;
      const Cell k = detail::parse_cell(cells[c], &v);
      if (k == Cell::kBad) {
        if (col.point == -1) {  // a non-numeric frame id (image name) in a generic CSV
          name = std::string(cells[c]);
          continue;
        }
        throw FormatError(file, line_col_place(lines->number(), c),
                          "expected a number, found " + shown(cells[c]));
      }
      if (col.point >= 0)
        row[static_cast<size_t>(col.point) * 3 + static_cast<size_t>(col.axis)] = v;
      else if (col.point == -1 && k == Cell::kNumber)
        frame_no = v, name = std::string(cells[c]);
      else if (col.point == -2)
        time = v;
    }
    const size_t at = xy.size();
    xy.resize(at + np * 2);
    if (t.has_likelihood) lk.resize(rows * np + np);
    for (size_t p = 0; p < np; ++p) {
      double x = row[p * 3], y = row[p * 3 + 1];
      const double l = row[p * 3 + 2];
      if (t.has_likelihood) lk[static_cast<size_t>(rows) * np + p] = static_cast<float>(l);
      // Below-threshold predictions are missing; NaN likelihood never passes a positive threshold.
      if (t.has_likelihood && options.likelihood_threshold > 0 && !(l >= options.likelihood_threshold))
        x = y = std::numeric_limits<double>::quiet_NaN();
      if (std::isnan(x) || std::isnan(y)) {
        xy[at + p * 2] = xy[at + p * 2 + 1] = kMissing;
      } else {
        xy[at + p * 2] = static_cast<float>(x), xy[at + p * 2 + 1] = static_cast<float>(y);
      }
    }
    frame_names.push_back(std::move(name));
    if (t.time_col >= 0 && !std::isnan(time)) times.push_back(time), index.push_back(frame_no);
    ++rows;
  }
  Track2D track;
  track.points = t.points;
  track.num_frames = rows;
  track.xy = std::move(xy);
  track.likelihood = std::move(lk);
  bool any_name = false;
  for (const auto& n : frame_names) any_name |= !n.empty();
  if (any_name) track.frame_names = std::move(frame_names);
  track.fps = detail::estimate_rate(times, index);  // the file's own; read_track2d resolves the rest
  return track;
}

Track2D read_dlc(const std::string& file, std::string_view text, const Read2DOptions& options,
                 Warnings* warnings) {
  detail::Lines lines(text);
  std::string_view line;
  std::vector<std::string_view> cells;
  // Header rows, keyed by their first cell.
  std::vector<std::string> scorer, individuals, bodyparts, coords;
  int64_t coords_line = 0;
  while (coords.empty()) {
    if (!lines.next(&line))
      throw FormatError(file, line_place(lines.number() + 1),
                        "expected the DeepLabCut 'coords' header row, found end of file");
    if (detail::is_blank(line)) continue;
    detail::split_cells(line, ',', &cells);
    std::vector<std::string> v(cells.begin(), cells.end());
    const std::string_view key = cells[0];
    if (key == "scorer" && scorer.empty())
      scorer = std::move(v);
    else if (key == "individuals" && individuals.empty() && !scorer.empty())
      individuals = std::move(v);
    else if (key == "bodyparts" && bodyparts.empty() && !scorer.empty())
      bodyparts = std::move(v);
    else if (key == "coords" && !bodyparts.empty())
      coords = std::move(v), coords_line = lines.number();
    else
      throw FormatError(file, line_place(lines.number()),
                        std::string("expected the DeepLabCut header row '") +
                            (scorer.empty()      ? "scorer"
                             : bodyparts.empty() ? "bodyparts"
                                                 : "coords") +
                            "', found " + shown(key));
  }
  const size_t n = coords.size();
  if (bodyparts.size() != n || (!individuals.empty() && individuals.size() != n))
    throw FormatError(file, line_place(coords_line),
                      "the header rows have different lengths (" + std::to_string(bodyparts.size()) +
                          " bodyparts cells, " + std::to_string(n) + " coords cells)");
  Table t;
  t.index_cols = 1;
  while (t.index_cols < n && coords[t.index_cols].empty()) ++t.index_cols;
  t.columns.assign(n, Column{});
  while (n > t.index_cols && coords[n - 1].empty() && bodyparts[n - 1].empty())
    t.columns.pop_back(), coords.pop_back();
  for (size_t c = t.index_cols; c < coords.size();) {
    if (coords[c] != "x")
      throw FormatError(file, line_col_place(coords_line, c),
                        "expected coordinate 'x' starting a body part, found " + shown(coords[c]));
    if (c + 1 >= coords.size() || coords[c + 1] != "y" || bodyparts[c + 1] != bodyparts[c])
      throw FormatError(
          file, line_col_place(coords_line, c + 1),
          "expected 'y' of body part " + shown(bodyparts[c]) + ", found " +
              (c + 1 < coords.size() ? shown(coords[c + 1]) : std::string("the end of the row")));
    if (!individuals.empty() && !options.individual.empty() && individuals[c] != options.individual) {
      t.columns[c] = t.columns[c + 1] = {-3, 0};  // another animal's columns
      c += 2;
      if (c < coords.size() && coords[c] == "likelihood") t.columns[c++] = {-3, 0};
      continue;
    }
    std::string name = individuals.empty() || individuals[c].empty() || !options.individual.empty()
                           ? bodyparts[c]
                           : individuals[c] + "_" + bodyparts[c];
    if (name.empty()) throw FormatError(file, line_col_place(coords_line, c), "body part without a name");
    for (const auto& p : t.points)
      if (p == name)
        throw FormatError(file, line_col_place(coords_line, c),
                          "body part " + shown(name) + " appears twice");
    const int p = static_cast<int>(t.points.size());
    t.points.push_back(name);
    t.columns[c] = {p, 0};
    t.columns[c + 1] = {p, 1};
    c += 2;
    if (c < coords.size() && coords[c] == "likelihood") t.columns[c++] = {p, 2}, t.has_likelihood = true;
  }
  std::vector<std::string> animals;
  for (size_t c = t.index_cols; c < individuals.size() && c < coords.size(); ++c)
    if (!individuals[c].empty() && std::find(animals.begin(), animals.end(), individuals[c]) == animals.end())
      animals.push_back(individuals[c]);
  if (!options.individual.empty()) {
    if (individuals.empty())
      throw InvalidArgument(file + ": --individual " + options.individual +
                            ": the file holds one animal (no 'individuals' header row)");
    if (std::find(animals.begin(), animals.end(), options.individual) == animals.end())
      detail::unknown_individual(file, options.individual, animals);
  }
  if (t.points.empty()) throw FormatError(file, line_place(coords_line), "no body parts in the header");
  t.columns.resize(coords.size());
  Track2D track = read_rows(file, &lines, ',', t, options, warnings);
  track.individuals = std::move(animals);
  return track;
}

Track2D read_csv2d(const std::string& file, std::string_view text, const Read2DOptions& options,
                   Warnings* warnings) {
  detail::Lines lines(text);
  std::string_view line;
  while (lines.next(&line) && detail::is_blank(line)) {
  }
  if (detail::is_blank(line)) throw FormatError(file, "", "empty file: expected a header row");
  const int64_t header_line = lines.number();
  const char delim = line.find(',') != std::string_view::npos
                         ? ','
                         : (line.find(';') != std::string_view::npos ? ';' : '\t');
  std::vector<std::string_view> cells;
  detail::split_cells(line, delim, &cells);
  Table t;
  t.index_cols = 0;
  t.columns.assign(cells.size(), Column{-3, 0});
  // Suffix of a 2D coordinate column: "_x"/"_y"/"_likelihood" (any case) or "X"/"Y".
  auto split = [](std::string_view h, std::string_view* base, int* axis) {
    static constexpr std::pair<std::string_view, int> kSuffixes[] = {
        {"_x", 0}, {"_y", 1}, {"_likelihood", 2}, {".x", 0}, {".y", 1}, {" x", 0}, {" y", 1}};
    for (auto [suf, a] : kSuffixes)
      if (h.size() > suf.size() && detail::iequals(h.substr(h.size() - suf.size()), suf))
        return *base = h.substr(0, h.size() - suf.size()), *axis = a, true;
    if (h.size() > 1 && (h.back() == 'X' || h.back() == 'Y'))
      return *base = h.substr(0, h.size() - 1), *axis = h.back() == 'X' ? 0 : 1, true;
    return false;
  };
  for (size_t c = 0; c < cells.size(); ++c) {
    const std::string_view h = cells[c];
    if (h.empty() && c + 1 == cells.size()) continue;
    if (t.frame_col < 0 &&
        (detail::iequals(h, "frame") || detail::iequals(h, "frame#") || detail::iequals(h, "image"))) {
      t.columns[c] = {-1, 0}, t.frame_col = static_cast<int>(c);
      continue;
    }
    if (t.time_col < 0 && (detail::iequals(h, "time") || detail::iequals(h, "t"))) {
      t.columns[c] = {-2, 0}, t.time_col = static_cast<int>(c);
      continue;
    }
    std::string_view base, b2;
    int axis = 0, a2 = 0;
    if (!split(h, &base, &axis) || axis != 0)
      throw FormatError(
          file, line_col_place(header_line, c),
          "expected frame, time or a <name>_x / <Name>X column starting a point, found " + shown(h));
    if (c + 1 >= cells.size() || !split(cells[c + 1], &b2, &a2) || b2 != base || a2 != 1)
      throw FormatError(file, line_col_place(header_line, c + 1),
                        "expected the y column of " + shown(base) + ", found " +
                            (c + 1 < cells.size() ? shown(cells[c + 1]) : std::string("the end of the row")));
    const int p = static_cast<int>(t.points.size());
    for (const auto& q : t.points)
      if (q == base)
        throw FormatError(file, line_col_place(header_line, c), "point " + shown(base) + " appears twice");
    t.points.emplace_back(base);
    t.columns[c] = {p, 0};
    t.columns[c + 1] = {p, 1};
    ++c;
    if (c + 1 < cells.size() && split(cells[c + 1], &b2, &a2) && b2 == base && a2 == 2)
      t.columns[++c] = {p, 2}, t.has_likelihood = true;
  }
  if (t.points.empty())
    throw FormatError(file, line_place(header_line), "no <name>_x,<name>_y point columns");
  while (!t.columns.empty() && t.columns.back().point == -3) t.columns.pop_back();
  return read_rows(file, &lines, delim, t, options, warnings);
}

bool looks_like_dlc(std::string_view text) {
  detail::Lines lines(text);
  std::string_view line;
  while (lines.next(&line))
    if (!detail::is_blank(line)) return detail::unquote(line.substr(0, line.find(','))) == "scorer";
  return false;
}

}  // namespace

bool Read2DOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (format != Format::kAuto && !is_2d_format(format))
    return fail("2D input format must be " +
                format_list([](const FormatSpec& s) { return s.two_d; }, ", ", " or ") + ", found " +
                format_name(format));
  if (likelihood_threshold < 0 || likelihood_threshold > 1)
    return fail("likelihood threshold must lie in [0, 1], found " + std::to_string(likelihood_threshold));
  if (!(fps >= 0) || !std::isfinite(fps))
    return fail("2D input: the frame rate must be > 0 (or 0 for the file's own), found " +
                detail::fmt_rate(fps));
  return true;
}

namespace {
void check_read2d_options(const Read2DOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument(error);
}

// The text rows' reader (DeepLabCut CSV and 2D CSV; read_track2d_text tells them apart).
Track2D read_text_track(const std::filesystem::path& path, const Read2DOptions& options, Warnings* warnings) {
  const std::string file = path.string();
  // The text's own rate first (its Time column); the sidecar and the option are settled here.
  Read2DOptions own = options;
  own.fps = 0;
  Track2D track = read_track2d_text(detail::slurp(path), file, own, warnings);
  detail::set_meta_from_path(&track.meta, path);
  // The rate: the option, else the Time column, else the sidecar; disagreements are warned.
  const std::optional<TrackSidecar> sidecar = read_track_sidecar(path);
  std::string own_from = track.fps > 0 ? "Time column" : "";
  if (sidecar) {
    const std::string side = sidecar_path(path).string();
    if (track.fps > 0 && detail::rates_differ(track.fps, sidecar->fps) && warnings)
      warnings->push_back(file + ": the Time column gives " + detail::fmt_rate(track.fps) +
                          " fps, the sidecar " + side + " " + detail::fmt_rate(sidecar->fps) +
                          " fps; the Time column wins");
    if (!(track.fps > 0)) track.fps = sidecar->fps, own_from = "sidecar " + side;
    if (sidecar->frames >= 0 && sidecar->frames != track.num_frames && warnings)
      warnings->push_back(side + ": states " + std::to_string(sidecar->frames) + " frames, " + file +
                          " has " + std::to_string(track.num_frames));
  }
  if (options.fps > 0) {
    if (track.fps > 0 && detail::rates_differ(track.fps, options.fps) && warnings)
      warnings->push_back(detail::rate_override_warning(file, own_from, track.fps, options.fps));
    track.fps = options.fps;
  }
  return track;
}
}  // namespace

Track2D read_track2d(const std::filesystem::path& path, const Read2DOptions& options, Warnings* warnings) {
  check_read2d_options(options);
  // The format table's 2D reader; a file detected as another format goes to the text reader,
  // whose message names what it expected.
  const Format f = options.format == Format::kAuto ? detect_format(path) : options.format;
  const FormatSpec& spec = format_spec(f);
  if (spec.read_track) return spec.read_track(path, options, warnings);
  return read_text_track(path, options, warnings);
}

Track2D read_track2d_text(std::string_view text, const std::string& name, const Read2DOptions& options,
                          Warnings* warnings) {
  if (options.format != Format::kAuto && options.format != Format::kDlc && options.format != Format::kCsv2d)
    throw InvalidArgument("2D input format must be dlc or csv2d, found " + format_name(options.format));
  check_read2d_options(options);
  const std::string& file = name;
  const std::string body(text);
  Format f = options.format;
  if (f == Format::kAuto) f = looks_like_dlc(body) ? Format::kDlc : Format::kCsv2d;
  if (f == Format::kCsv2d && !options.individual.empty())
    throw InvalidArgument(file +
                          ": --individual applies to multi-animal DeepLabCut files, not a generic 2D CSV");
  Track2D track =
      f == Format::kDlc ? read_dlc(file, body, options, warnings) : read_csv2d(file, body, options, warnings);
  detail::set_meta_from_path(&track.meta, std::filesystem::path(name));
  if (options.fps > 0) {
    if (track.fps > 0 && detail::rates_differ(track.fps, options.fps) && warnings)
      warnings->push_back(detail::rate_override_warning(file, "Time column", track.fps, options.fps));
    track.fps = options.fps;
  }
  return track;
}

namespace detail {

void unknown_individual(const std::string& file, const std::string& name,
                        const std::vector<std::string>& individuals) {
  std::string list;
  for (const auto& i : individuals) list += (list.empty() ? "" : ", ") + i;
  throw InvalidArgument(file + ": --individual " + name +
                        " is not in the file; it holds: " + (list.empty() ? std::string("none") : list));
}

DlcLevels dlc_levels(const std::string& file, const std::string& where, const DlcTable& t) {
  DlcLevels L;
  size_t n = t.columns.empty() ? 0 : t.columns.front().size();
  for (const auto& c : t.columns)
    if (c.size() != n) throw FormatError(file, where, "column labels have different numbers of levels");
  auto level = [&](const char* name) {
    for (size_t k = 0; k < t.level_names.size(); ++k)
      if (t.level_names[k] == name) return static_cast<int>(k);
    return -1;
  };
  if (level("bodyparts") >= 0 && level("coords") >= 0) {
    L.bodypart = level("bodyparts"), L.coord = level("coords"), L.individual = level("individuals");
  } else if (n == 3) {
    L = {-1, 1, 2};
  } else if (n == 4) {
    L = {1, 2, 3};
  } else {
    throw FormatError(
        file, where,
        "expected column labels (scorer, bodyparts, coords) or (scorer, individuals, bodyparts, "
        "coords), found " +
            std::to_string(n) + " levels");
  }
  if (static_cast<size_t>(std::max({L.individual, L.bodypart, L.coord})) >= n)
    throw FormatError(file, where, "the column level names do not match the labels");
  return L;
}

std::vector<std::string> dlc_individuals(const DlcTable& t, const DlcLevels& L) {
  std::vector<std::string> out;
  if (L.individual < 0) return out;
  for (const auto& c : t.columns) {
    const auto& i = c[static_cast<size_t>(L.individual)];
    if (!i.empty() && std::find(out.begin(), out.end(), i) == out.end()) out.push_back(i);
  }
  return out;
}

Track2D dlc_columns_to_track(const std::string& file, const std::string& where, const DlcTable& t,
                             const Read2DOptions& options, Warnings*) {
  const DlcLevels L = dlc_levels(file, where, t);
  const auto animals = dlc_individuals(t, L);
  if (!options.individual.empty()) {
    if (L.individual < 0)
      throw InvalidArgument(file + ": --individual " + options.individual +
                            ": the file holds one animal (no 'individuals' column level)");
    if (std::find(animals.begin(), animals.end(), options.individual) == animals.end())
      unknown_individual(file, options.individual, animals);
  }
  // Point of each column and its coordinate (0 x, 1 y, 2 likelihood), -1 = not used.
  std::vector<std::string> points;
  std::vector<int> point_of(t.columns.size(), -1), axis_of(t.columns.size(), -1);
  bool has_likelihood = false;
  for (size_t c = 0; c < t.columns.size(); ++c) {
    const auto& lab = t.columns[c];
    const std::string ind = L.individual >= 0 ? lab[static_cast<size_t>(L.individual)] : "";
    if (!options.individual.empty() && ind != options.individual) continue;
    const std::string& part = lab[static_cast<size_t>(L.bodypart)];
    const std::string& coord = lab[static_cast<size_t>(L.coord)];
    const int axis = coord == "x" ? 0 : coord == "y" ? 1 : coord == "likelihood" ? 2 : -1;
    if (axis < 0)
      throw FormatError(
          file, where,
          "body part '" + part + "': expected coordinate x, y or likelihood, found '" + coord + "'");
    const std::string name = ind.empty() || !options.individual.empty() ? part : ind + "_" + part;
    int p = -1;
    for (size_t k = 0; k < points.size(); ++k)
      if (points[k] == name) p = static_cast<int>(k);
    if (p < 0) p = static_cast<int>(points.size()), points.push_back(name);
    point_of[c] = p, axis_of[c] = axis;
    has_likelihood |= axis == 2;
  }
  if (points.empty()) throw FormatError(file, where, "no body parts in the column labels");
  const size_t np = points.size();
  Track2D track(t.rows, points, options.fps > 0 ? options.fps : 0.0);
  std::vector<double> row(np * 3);
  if (has_likelihood) track.likelihood.assign(static_cast<size_t>(t.rows) * np, kMissing);
  for (int64_t r = 0; r < t.rows; ++r) {
    std::fill(row.begin(), row.end(), std::numeric_limits<double>::quiet_NaN());
    for (size_t c = 0; c < t.columns.size(); ++c)
      if (point_of[c] >= 0)
        row[static_cast<size_t>(point_of[c]) * 3 + static_cast<size_t>(axis_of[c])] =
            t.values[static_cast<size_t>(r) * t.columns.size() + c];
    for (size_t p = 0; p < np; ++p) {
      double x = row[p * 3], y = row[p * 3 + 1];
      const double l = row[p * 3 + 2];
      if (has_likelihood) track.likelihood[static_cast<size_t>(r) * np + p] = static_cast<float>(l);
      if (has_likelihood && options.likelihood_threshold > 0 && !(l >= options.likelihood_threshold))
        x = y = std::numeric_limits<double>::quiet_NaN();
      float* q = track.at(r, static_cast<int>(p));
      if (std::isnan(x) || std::isnan(y)) {
        q[0] = q[1] = kMissing;
      } else {
        q[0] = static_cast<float>(x), q[1] = static_cast<float>(y);
      }
    }
  }
  bool any_name = false;
  for (const auto& n : t.frame_names) any_name |= !n.empty();
  if (any_name && t.frame_names.size() == static_cast<size_t>(t.rows)) track.frame_names = t.frame_names;
  track.individuals = animals;
  return track;
}

}  // namespace detail

void write_csv2d(const Track2D& track, const std::filesystem::path& path) {
  track.validate();
  const bool names = track.frame_names.size() == static_cast<size_t>(track.num_frames);
  const bool have_lk = track.likelihood.size() == static_cast<size_t>(track.num_frames) * track.points.size();
  for (const auto& p : track.points)
    if (p.find_first_of(",\"\r\n") != std::string::npos)
      throw InvalidArgument("point name " + shown(p) +
                            " cannot be written to a 2D CSV (holds a comma or quote)");
  std::string out = "frame";
  if (track.fps > 0) out += ",time";
  for (const auto& p : track.points) {
    out += "," + p + "_x," + p + "_y";
    if (have_lk) out += "," + p + "_likelihood";
  }
  out.push_back('\n');
  for (int64_t f = 0; f < track.num_frames; ++f) {
    const std::string& n = names ? track.frame_names[static_cast<size_t>(f)] : std::string();
    if (!n.empty() && n.find_first_of(",\"\r\n") == std::string::npos)
      out += n;
    else
      out += std::to_string(f);
    if (track.fps > 0) out.push_back(','), detail::append_double(&out, static_cast<double>(f) / track.fps);
    for (int p = 0; p < track.num_points(); ++p) {
      const float* q = track.at(f, p);
      const bool present = !std::isnan(q[0]) && !std::isnan(q[1]);
      out.push_back(',');
      if (present) detail::append_float(&out, q[0]);
      out.push_back(',');
      if (present) detail::append_float(&out, q[1]);
      if (have_lk) {
        out.push_back(',');
        const float l =
            track.likelihood[static_cast<size_t>(f) * track.points.size() + static_cast<size_t>(p)];
        if (!std::isnan(l)) detail::append_float(&out, l);
      }
    }
    out.push_back('\n');
  }
  detail::write_atomically(path, out);
}

void write_dlc_csv(const Track2D& track, const std::filesystem::path& path, const TrackSidecar& info) {
  track.validate();
  const bool names = track.frame_names.size() == static_cast<size_t>(track.num_frames);
  const bool have_lk = track.likelihood.size() == static_cast<size_t>(track.num_frames) * track.points.size();
  auto cell_text = [](std::string* out, const std::string& s) {
    if (s.find_first_of(",\"\r\n") == std::string::npos) return void(out->append(s));
    out->push_back('"');
    for (char c : s) {
      if (c == '"') out->push_back('"');
      out->push_back(c);
    }
    out->push_back('"');
  };
  // Multi-animal: points named <individual>_<bodypart> go back to the two header levels.
  std::vector<std::string> ind(track.points.size()), part = track.points;
  bool multi = false;
  for (size_t p = 0; p < track.points.size(); ++p)
    for (const auto& i : track.individuals)
      if (track.points[p].size() > i.size() + 1 && track.points[p].compare(0, i.size() + 1, i + "_") == 0 &&
          i.size() >= ind[p].size())
        ind[p] = i, part[p] = track.points[p].substr(i.size() + 1), multi = true;
  std::string out = "scorer";
  for (size_t p = 0; p < track.points.size(); ++p) out += ",quadmotion,quadmotion,quadmotion";
  if (multi) {
    out += "\nindividuals";
    for (const auto& i : ind)
      for (int k = 0; k < 3; ++k) out.push_back(','), cell_text(&out, i);
  }
  out += "\nbodyparts";
  for (const auto& p : part)
    for (int k = 0; k < 3; ++k) out.push_back(','), cell_text(&out, p);
  out += "\ncoords";
  for (size_t p = 0; p < track.points.size(); ++p) out += ",x,y,likelihood";
  out.push_back('\n');
  for (int64_t f = 0; f < track.num_frames; ++f) {
    if (names && !track.frame_names[static_cast<size_t>(f)].empty())
      cell_text(&out, track.frame_names[static_cast<size_t>(f)]);
    else
      out += std::to_string(f);
    for (int p = 0; p < track.num_points(); ++p) {
      const float* q = track.at(f, p);
      const bool present = !std::isnan(q[0]) && !std::isnan(q[1]);
      out.push_back(',');
      if (present) detail::append_float(&out, q[0]);
      out.push_back(',');
      if (present) detail::append_float(&out, q[1]);
      out.push_back(',');
      const float l =
          have_lk ? track.likelihood[static_cast<size_t>(f) * track.points.size() + static_cast<size_t>(p)]
                  : (present ? 1.0f : 0.0f);
      if (!std::isnan(l)) detail::append_float(&out, l);
    }
    out.push_back('\n');
  }
  detail::write_atomically(path, out);
  if (track.fps > 0) {
    TrackSidecar side = info;
    side.fps = track.fps;
    side.frames = track.num_frames;
    write_track_sidecar(side, path);
  } else {
    std::error_code ec;
    std::filesystem::remove(sidecar_path(path), ec);
  }
}

}  // namespace quadmotion::io

namespace quadmotion::io::detail {

namespace {
// Cells of the first non-blank line of a CSV head (',' when the line has one, else ';').
std::vector<std::string_view> header_cells(std::string_view head) {
  const std::string_view line = first_line(head);
  std::vector<std::string_view> cells;
  split_cells(line, line.find(',') != std::string_view::npos ? ',' : ';', &cells);
  return cells;
}

// DeepLabCut CSV: the first cell is "scorer".
bool sniff_dlc(std::string_view head) {
  const auto cells = header_cells(head);
  return !cells.empty() && cells[0] == "scorer";
}

// 2D CSV: point columns that are x/y pairs without any Z column. Axis columns: "<Name>X"
// (upper case) or "<name>_x" / ".x" / " x" (any case).
bool sniff_csv2d(std::string_view head) {
  const auto cells = header_cells(head);
  if (!cells.empty() && cells[0] == "scorer") return false;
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
  return has_x && !has_z;
}

void write_dlc_row(const Track2D& track, const std::filesystem::path& path) { write_dlc_csv(track, path); }
}  // namespace

const FormatSpec& dlc_format() {
  static const FormatSpec spec{
      .format = Format::kDlc,
      .name = "dlc",
      .title = "DeepLabCut CSV",
      .extensions = {".csv"},
      .sniff_scope = SniffScope::kWithExtension,
      .sniff = sniff_dlc,
      .two_d = true,
      .holds = kHoldsIndividuals,
      .read_track = read_text_track,
      .write_track = write_dlc_row,
  };
  return spec;
}

const FormatSpec& csv2d_format() {
  static const FormatSpec spec{
      .format = Format::kCsv2d,
      .name = "csv2d",
      .title = "2D CSV",
      .extensions = {".csv"},
      .sniff_scope = SniffScope::kWithExtension,
      .sniff = sniff_csv2d,
      .two_d = true,
      .read_track = read_text_track,
      .write_track = write_csv2d,
  };
  return spec;
}

}  // namespace quadmotion::io::detail
