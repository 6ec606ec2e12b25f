// Format names, detection and dispatch of the readers and writers, all by the format table
// (io_formats.hpp).
//
// Detection goes by extension first where the extension decides; a signature that overrides
// extensions (HDF5) is tested next; a shared extension (.csv, .txt) is settled by its
// formats' content tests (sniffs) or its fallback format; a file with another extension is
// recognised by the text signatures, then the binary ones.
#include "quadmotion/io.hpp"

#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "io/formats_internal.hpp"
#include "io/text_util.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io_formats.hpp"

namespace quadmotion::io {

namespace {

// The first `n` bytes of a file (fewer when it is shorter); throws when it cannot be opened.
std::string head(const std::filesystem::path& path, size_t n) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw FormatError(path.string(), "", "cannot open the file for reading");
  std::string s(n, '\0');
  s.resize(std::fread(s.data(), 1, n, f));
  std::fclose(f);
  return s;
}

// The format of a file with extension `ext`: the row whose extension decides; else among
// the rows sharing the extension, the first whose sniff accepts `text`, else the one without
// a sniff (the fallback). nullopt when no row has the extension; FormatError (naming `file`)
// when rows have it and none accepts the content.
std::optional<Format> by_extension(const std::string& ext, std::string_view text, const std::string& file) {
  std::vector<const FormatSpec*> shared;
  for (const FormatSpec& s : formats()) {
    if (!s.has_extension(ext)) continue;
    if (s.extension_decides) return s.format;
    shared.push_back(&s);
  }
  if (shared.empty()) return std::nullopt;
  for (const FormatSpec* s : shared)
    if (s->sniff && s->sniff_scope != SniffScope::kNone && s->sniff(text)) return s->format;
  for (const FormatSpec* s : shared)
    if (!s->sniff) return s->format;
  throw FormatError(file, "", std::string(shared.front()->sniff_failure));
}

}  // namespace

std::string format_name(Format f) {
  if (f == Format::kAuto) return "auto";
  for (const FormatSpec& s : formats())
    if (s.format == f) return std::string(s.name);
  return "unknown";
}

bool is_2d_format(Format f) { return f != Format::kAuto && format_spec(f).two_d; }

double parse_length_unit(const std::string& name) {
  if (detail::iequals(name, "mm")) return 1.0;
  if (detail::iequals(name, "cm")) return 10.0;
  if (detail::iequals(name, "m")) return 1000.0;
  if (detail::iequals(name, "in")) return 25.4;
  throw InvalidArgument("unknown length unit '" + name + "'; expected mm, cm, m or in");
}

Format parse_format(const std::string& name) {
  if (detail::iequals(name, "auto")) return Format::kAuto;
  for (const FormatSpec& s : formats())
    if (detail::iequals(name, s.name)) return s.format;
  const auto all = [](const FormatSpec&) { return true; };
  throw InvalidArgument("unknown format '" + name + "'; expected auto, " + format_list(all, ", ", " or "));
}

Format detect_format(const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  for (const FormatSpec& s : formats())
    if (s.extension_decides && s.has_extension(ext)) return s.format;
  const std::string text = head(path, 8192);
  for (const FormatSpec& s : formats())
    if (s.sniff_scope == SniffScope::kOverExtension && s.sniff(text)) return s.format;
  if (const auto f = by_extension(ext, text, path.string())) return *f;
  // Unknown extension: recognise the content, text signatures before binary ones (a binary
  // test of one byte could match text).
  for (const bool binary : {false, true})
    for (const FormatSpec& s : formats())
      if (s.sniff_scope == SniffScope::kAnyExtension && s.binary == binary && s.sniff(text)) return s.format;
  const auto all = [](const FormatSpec&) { return true; };
  throw InvalidArgument("cannot tell the format of " + path.string() +
                        " from its extension or content; pass --format (" + format_list(all, ", ", ", ") +
                        ")");
}

bool ReadOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (!(fps >= 0) || !std::isfinite(fps))
    return fail("fps must be positive (or 0 for the file's own), found " + std::to_string(fps));
  if (!(unit_mm >= 0) || !std::isfinite(unit_mm))
    return fail("unit must be a positive number of millimetres (or 0 for the format's default), found " +
                std::to_string(unit_mm));
  return true;
}

Motion read_motion(const std::filesystem::path& path, const ReadOptions& options, Warnings* warnings) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument(error);
  if (!std::filesystem::exists(path)) throw InvalidArgument("no such file: " + path.string());
  const Format f = options.format == Format::kAuto ? detect_format(path) : options.format;
  const FormatSpec& spec = format_spec(f);
  if (spec.two_d || !spec.read)
    throw InvalidArgument(path.string() + " is a 2D keypoint file (" + std::string(spec.name) +
                          "), not 3D motion: give it as 2D input (--input2d of recognize and reconstruct; "
                          "read_track2d in the library)");
  Motion m = spec.read(path, options, warnings);
  if (m.meta.name.empty()) m.meta.name = path.stem().string();
  if (m.meta.source.empty()) m.meta.source = path.string();
  return m;
}

Motion read_motion_bytes(std::span<const std::byte> bytes, const std::string& name,
                         const ReadOptions& options, Warnings* warnings) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument(error);
  const auto in_memory = [](const FormatSpec& s) { return s.read_memory != nullptr; };
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  Format f = options.format;
  if (f == Format::kAuto) {
    const std::string ext = lower_extension(name);
    bool known = false;
    for (const FormatSpec& s : formats()) known |= in_memory(s) && s.has_extension(ext);
    const auto by_ext = known ? by_extension(ext, text.substr(0, 8192), name) : std::nullopt;
    if (!by_ext)
      throw InvalidArgument("cannot tell the format of " + name + " from its extension: expected " +
                            format_list(in_memory, ", ", " or ", true));
    f = *by_ext;
  }
  const FormatSpec& spec = format_spec(f);
  if (!spec.read_memory) {
    std::string titles;
    for (const FormatSpec& s : formats())
      if (in_memory(s)) titles.append(titles.empty() ? "" : ", ").append(s.title);
    const size_t last = titles.rfind(", ");
    if (last != std::string::npos) titles.replace(last, 2, " or ");
    throw InvalidArgument(name + " is " + std::string(spec.name) +
                          ", which is not read from memory: expected " + titles + " 3D motion");
  }
  Motion m = spec.read_memory(bytes, name, options, warnings);
  if (m.meta.name.empty()) m.meta.name = std::filesystem::path(name).stem().string();
  if (m.meta.source.empty()) m.meta.source = name;
  return m;
}

void write_motion(const Motion& motion, const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  for (const FormatSpec& s : formats())
    if (s.write && s.has_extension(ext)) return s.write(motion, path);
  const auto writes_3d = [](const FormatSpec& s) { return s.write != nullptr; };
  throw InvalidArgument("cannot write " + path.string() + ": the extension must be " +
                        format_list(writes_3d, ", ", " or ", true));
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
