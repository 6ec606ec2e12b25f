// The format table: one row per format, each defined beside its reader. Adding a format is
// its source file (reader, writer, row) plus one line here; see docs/extending.md.
#include <algorithm>
#include <cassert>
#include <cctype>

#include "io/formats_internal.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io_formats.hpp"

namespace quadmotion::io {

const std::vector<FormatSpec>& formats() {
  // The order is the one messages and --format help list the formats in.
  static const std::vector<FormatSpec> table = {
      detail::c3d_format(),        detail::bvh_format(), detail::trc_format(),    detail::marker_csv_format(),
      detail::dog_joints_format(), detail::dlc_format(), detail::dlc_h5_format(), detail::csv2d_format(),
  };
  return table;
}

const FormatSpec& format_spec(Format f) {
  for (const FormatSpec& s : formats())
    if (s.format == f) {
      assert(s.readable());  // every row has a reader
      return s;
    }
  throw InvalidArgument("no format table row for format " + format_name(f));
}

bool FormatSpec::has_extension(std::string_view lower_ext) const {
  return std::find(extensions.begin(), extensions.end(), lower_ext) != extensions.end();
}

std::string format_list(const std::function<bool(const FormatSpec&)>& keep, std::string_view sep,
                        std::string_view last_sep, bool extensions) {
  std::vector<std::string_view> items;
  for (const FormatSpec& s : formats()) {
    if (!keep(s)) continue;
    const std::string_view item = extensions ? s.extensions.front() : s.name;
    if (std::find(items.begin(), items.end(), item) == items.end()) items.push_back(item);
  }
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += i + 1 == items.size() ? last_sep : sep;
    out += items[i];
  }
  return out;
}

std::string lower_extension(const std::filesystem::path& path) {
  std::string e = path.extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

}  // namespace quadmotion::io
