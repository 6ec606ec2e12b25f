// Internal helpers shared by the text readers and writers (BVH, TRC, marker CSV, dog joint
// text, DeepLabCut CSV): whole-file reads, line iteration with line numbers, CSV cells,
// std::from_chars numbers, frame-rate estimation from a time column, the up-axis rotation
// and atomic file writes. Not part of the public API; everything is inline so that each
// reader stays one translation unit.
#pragma once

#include <unistd.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/motion.hpp"

namespace quadmotion::io::detail {

// Whole file as bytes; throws FormatError when it cannot be opened or read.
inline std::string slurp(const std::filesystem::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw FormatError(path.string(), "", "cannot open the file for reading");
  std::string s;
  char buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw FormatError(path.string(), "", "read error");
  return s;
}

// Iterates the lines of a buffer ("\n", "\r\n" or "\r" endings; a UTF-8 byte-order mark
// at the start is skipped). number() is the 1-based number of the line last returned.
class Lines {
 public:
  explicit Lines(std::string_view text) : text_(text) {
    if (text_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = 3;
  }
  bool next(std::string_view* line) {
    if (pos_ >= text_.size()) return false;
    size_t end = pos_;
    while (end < text_.size() && text_[end] != '\n' && text_[end] != '\r') ++end;
    *line = text_.substr(pos_, end - pos_);
    if (end < text_.size() && text_[end] == '\r') {
      ++end;
      if (end < text_.size() && text_[end] == '\n') ++end;
    } else if (end < text_.size()) {
      ++end;  // '\n'
    }
    pos_ = end;
    ++number_;
    return true;
  }
  int64_t number() const { return number_; }
  // True when no non-blank line follows the one last returned.
  bool only_blank_left() const {
    for (size_t i = pos_; i < text_.size(); ++i)
      if (text_[i] != ' ' && text_[i] != '\t' && text_[i] != '\r' && text_[i] != '\n') return false;
    return true;
  }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  int64_t number_ = 0;
};

inline bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}

inline std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

inline bool is_blank(std::string_view s) { return trim(s).empty(); }

// Trims and removes one pair of surrounding double quotes.
inline std::string_view unquote(std::string_view s) {
  s = trim(s);
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = trim(s.substr(1, s.size() - 2));
  return s;
}

// Splits a line at `delim`, honouring double quotes (a quoted cell may hold the delimiter).
// Cells come back trimmed and unquoted, as views into `line`. An empty line gives one cell.
inline void split_cells(std::string_view line, char delim, std::vector<std::string_view>* cells) {
  cells->clear();
  size_t start = 0;
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == '"') {
      quoted = !quoted;
    } else if (c == delim && !quoted) {
      cells->push_back(unquote(line.substr(start, i - start)));
      start = i + 1;
    }
  }
  cells->push_back(unquote(line.substr(start)));
}

// Splits at runs of any character in `seps` (no empty cells): for whitespace/comma text.
inline void split_runs(std::string_view line, std::string_view seps, std::vector<std::string_view>* cells) {
  cells->clear();
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && seps.find(line[i]) != std::string_view::npos) ++i;
    const size_t start = i;
    while (i < line.size() && seps.find(line[i]) == std::string_view::npos) ++i;
    if (i > start) cells->push_back(line.substr(start, i - start));
  }
}

// Parses the whole token as a finite number (a leading '+' is allowed). NaN and infinities
// are rejected here; callers that accept "NaN" as missing use parse_cell.
inline bool parse_double(std::string_view s, double* v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const char c = s.front();
  if (!(c == '-' || c == '.' || (c >= '0' && c <= '9'))) return false;  // no "inf"/"nan" words
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return false;
  return std::isfinite(*v);
}

inline bool parse_int(std::string_view s, int64_t* v) {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  return !s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size();
}

inline bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    char x = a[i], y = b[i];
    if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
    if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
    if (x != y) return false;
  }
  return true;
}

enum class Cell { kNumber, kMissing, kBad };

// A data cell: a number, or missing (empty, "NaN", "nan", "NA"), or not a number.
inline Cell parse_cell(std::string_view s, double* v) {
  if (s.empty() || iequals(s, "nan") || iequals(s, "-nan") || iequals(s, "na")) {
    *v = std::numeric_limits<double>::quiet_NaN();
    return Cell::kMissing;
  }
  return parse_double(s, v) ? Cell::kNumber : Cell::kBad;
}

// Quotes a piece of input for an error message: printable ASCII only, at most 40 chars.
inline std::string shown(std::string_view s) {
  std::string r = "'";
  for (size_t i = 0; i < s.size() && i < 40; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    r += (c >= 32 && c < 127) ? static_cast<char>(c) : '?';
  }
  if (s.size() > 40) r += "...";
  return r + "'";
}

inline std::string line_place(int64_t line) { return "line " + std::to_string(line); }
inline std::string line_col_place(int64_t line, size_t col) {
  return "line " + std::to_string(line) + ", column " + std::to_string(col + 1);
}

// Snaps an estimated rate to a round one (an integer, or an NTSC rate n*1000/1001) when it
// is within 0.1% of it; otherwise returns it unchanged.
inline double snap_rate(double fps) {
  if (!(fps > 0) || !std::isfinite(fps)) return fps;
  double best = fps, best_rel = 1e-3;
  const double candidates[] = {std::round(fps), 24000.0 / 1001.0, 30000.0 / 1001.0, 60000.0 / 1001.0,
                               120000.0 / 1001.0};
  for (double c : candidates) {
    if (c <= 0) continue;
    const double rel = std::abs(fps - c) / c;
    if (rel < best_rel) best = c, best_rel = rel;
  }
  return best;
}

// Frame rate from a time column. The median of long-baseline steps (t[i+h] - t[i]) /
// (k[i+h] - k[i]) with h = n/2 is robust to a few bad rows and precise even when the times
// are rounded to milliseconds (VHDC stores 0.008, 0.017, ... at 120 Hz, whose one-row
// steps alternate 8 and 9 ms). `index` holds frame numbers (or row numbers) parallel to
// `times`. Returns 0 when fewer than two usable rows exist. The result is snapped.
inline double estimate_rate(std::span<const double> times, std::span<const double> index) {
  const size_t n = std::min(times.size(), index.size());
  if (n < 2) return 0.0;
  const size_t h = std::max<size_t>(1, n / 2);
  std::vector<double> periods;
  periods.reserve(n - h);
  for (size_t i = 0; i + h < n; ++i) {
    const double dt = times[i + h] - times[i], dk = index[i + h] - index[i];
    if (dt > 0 && dk > 0 && std::isfinite(dt)) periods.push_back(dt / dk);
  }
  if (periods.empty()) return 0.0;
  std::nth_element(periods.begin(), periods.begin() + periods.size() / 2, periods.end());
  const double period = periods[periods.size() / 2];
  return period > 0 ? snap_rate(1.0 / period) : 0.0;
}

// Two frame rates disagree when they differ by more than 0.5% (estimated rates are snapped
// to round ones, so a real file's Time column matches its nominal rate well within that).
inline bool rates_differ(double a, double b) { return std::abs(a - b) > 5e-3 * std::max(a, b); }

// A rate as people read it: "60", "29.97".
inline std::string fmt_rate(double fps) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", fps);
  return buf;
}

// The one warning for a rate option that overrides the file's own (the option wins).
inline std::string rate_override_warning(const std::string& file, const std::string& where, double own,
                                         double given) {
  return file + ": the " + where + " gives " + fmt_rate(own) + " fps, the given rate is " + fmt_rate(given) +
         " fps; the given rate (--input-fps) wins";
}

// Rotates a point given with `up` as the vertical axis into the library's Z-up frame. Both
// are proper rotations (right-handed frames stay right-handed):
//   Y up: (x, y, z) -> (x, -z, y)  (+90 degrees about X)
//   X up: (x, y, z) -> (-z, y, x)  (-90 degrees about Y)
inline std::array<double, 3> to_z_up(UpAxis up, double x, double y, double z) {
  switch (up) {
    case UpAxis::kY:
      return {x, -z, y};
    case UpAxis::kX:
      return {-z, y, x};
    case UpAxis::kZ:
      break;
  }
  return {x, y, z};
}

inline void rotate_to_z_up(Motion* motion, UpAxis up) {
  if (up == UpAxis::kZ) return;
  for (size_t i = 0; i + 2 < motion->xyz.size(); i += 3) {
    float* p = motion->xyz.data() + i;
    const auto q = to_z_up(up, p[0], p[1], p[2]);
    p[0] = static_cast<float>(q[0]), p[1] = static_cast<float>(q[1]), p[2] = static_cast<float>(q[2]);
  }
}

// Shortest text that reads back as the same float (std::to_chars).
inline void append_float(std::string* out, float v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out->append(buf, r.ptr);
}
inline void append_double(std::string* out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out->append(buf, r.ptr);
}

// Writes `content` to a temporary file beside `path` and renames it into place, so a failed
// write never leaves a half-written file under the final name.
inline void write_atomically(const std::filesystem::path& path, std::string_view content) {
  std::filesystem::path tmp = path;
  tmp += ".tmp-" + std::to_string(::getpid());
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) {
    const auto parent = path.parent_path();
    if (!parent.empty() && !std::filesystem::is_directory(parent))
      throw Error(path.string() + ": cannot write: the folder " + parent.string() + " does not exist");
    throw Error(path.string() + ": cannot open the file for writing");
  }
  const bool ok = std::fwrite(content.data(), 1, content.size(), f) == content.size();
  const bool closed = std::fclose(f) == 0;
  std::error_code ec;
  if (!ok || !closed) {
    std::filesystem::remove(tmp, ec);
    throw Error(path.string() + ": write failed (disk full?)");
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw Error(path.string() + ": cannot move the written file into place");
  }
}

inline void set_meta_from_path(MotionMeta* meta, const std::filesystem::path& path) {
  if (meta->name.empty()) meta->name = path.stem().string();
  meta->source = path.string();
}

}  // namespace quadmotion::io::detail
