// The rows of the format table (io_formats.hpp), each defined in its reader's source file,
// and the helpers the rows' adapters share. Not part of the public API.
#pragma once

#include <cassert>
#include <filesystem>
#include <string>
#include <string_view>

#include "io/text_util.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/io_formats.hpp"

namespace quadmotion::io::detail {

const FormatSpec& c3d_format();         // c3d.cpp
const FormatSpec& bvh_format();         // bvh.cpp
const FormatSpec& trc_format();         // text.cpp
const FormatSpec& marker_csv_format();  // text.cpp
const FormatSpec& dog_joints_format();  // text.cpp
const FormatSpec& dlc_format();         // keypoints2d.cpp
const FormatSpec& dlc_h5_format();      // dlc_h5.cpp
const FormatSpec& csv2d_format();       // keypoints2d.cpp

// First non-blank line of a text head.
inline std::string_view first_line(std::string_view text) {
  Lines lines(text);
  std::string_view line;
  while (lines.next(&line))
    if (!is_blank(line)) return line;
  return {};
}

// A given rate wins over the file's own; a disagreement is reported, never silent.
inline void override_rate(Motion* m, double fps, const std::string& file, Warnings* warnings) {
  if (!(fps > 0)) return;
  if (m->fps > 0 && rates_differ(m->fps, fps) && warnings)
    warnings->push_back(rate_override_warning(file, "file", m->fps, fps));
  m->fps = fps;
}

// For the readers that take no options (C3D, TRC: the file states rate and units): the up
// axis and a forced rate are applied here, and a --unit is said to be ignored.
inline void apply_read_options(Motion* m, const ReadOptions& options, const std::filesystem::path& path,
                               std::string_view format, Warnings* warnings) {
  assert(m != nullptr);
  if (options.up) rotate_to_z_up(m, *options.up);
  override_rate(m, options.fps, path.string(), warnings);
  if (options.unit_mm > 0 && warnings)
    warnings->push_back(path.string() + ": --unit is ignored for " + std::string(format) +
                        " (the file states its units)");
}

// The same for the readers from memory: the up axis (unless the reader took it) and a given
// rate, which wins without a warning.
inline void apply_memory_options(Motion* m, const ReadOptions& options, bool reader_took_up) {
  assert(m != nullptr);
  if (options.up && !reader_took_up) rotate_to_z_up(m, *options.up);
  if (options.fps > 0) m->fps = options.fps;
}

}  // namespace quadmotion::io::detail
