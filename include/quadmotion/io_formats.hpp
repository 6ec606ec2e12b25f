// The table of file formats. Every user of formats consults it: format names and detection
// (io.hpp), read_motion / read_motion_bytes / write_motion / read_track2d, convert, the
// database import, `quadmotion info`, and the CLI's --format choices and messages. Each row
// is defined in its reader's source file (src/io/<format>.cpp) and listed once in
// src/io/formats.cpp; docs/extending.md says how to add one.
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "quadmotion/io.hpp"
#include "quadmotion/motion.hpp"

namespace quadmotion::io {

// What a format can hold beyond frames x names x coordinates and the frame rate (convert
// lists under `dropped` what the target cannot hold).
enum FormatHolds : unsigned {
  kHoldsAnalog = 1u << 0,          // analog channels
  kHoldsForcePlatforms = 1u << 1,  // force platform geometry
  kHoldsEvents = 1u << 2,          // events (foot strikes, ...)
  kHoldsLengthUnit = 1u << 3,      // the length unit is written (else millimetres)
  kHoldsIndividuals = 1u << 4,     // several animals as a header level (2D)
};

// When a format's content test (`sniff`) is consulted during detection.
enum class SniffScope {
  kNone,           // never: the extension decides, or the format is the fallback of its extension
  kWithExtension,  // only for a file with one of the format's extensions (shared with others)
  kAnyExtension,   // also for a file whose extension no format claims
  kOverExtension,  // before any shared extension (a binary signature such as HDF5's)
};

struct FormatSpec {
  Format format = Format::kAuto;
  std::string_view name{};   // on the command line and in JSON: "c3d", "dog-joints", ...
  std::string_view title{};  // for people: "C3D", "marker CSV", ...
  // Lower-case extensions with the dot; the first is the one a writer is chosen by.
  std::vector<std::string_view> extensions{};
  // The extension alone decides (no other format shares it).
  bool extension_decides = false;
  SniffScope sniff_scope = SniffScope::kNone;
  // Content test over the first 8192 bytes of the file.
  bool (*sniff)(std::string_view head) = nullptr;
  // FormatError text when a file has the format's extension and fails its sniff (empty: fall
  // through to the other formats of that extension).
  std::string_view sniff_failure{};
  // A binary signature: tested after the text signatures for files of unknown extension.
  bool binary = false;
  bool two_d = false;
  // The file does not state its up axis and Z is taken, so a marker set's up axis applies on
  // import (BVH and the dog joints default to Y up instead).
  bool z_up_by_default = false;
  unsigned holds = 0;  // FormatHolds
  // 3D readers (from a file; from bytes in memory, where `name` stands for the file).
  Motion (*read)(const std::filesystem::path&, const ReadOptions&, Warnings*) = nullptr;
  Motion (*read_memory)(std::span<const std::byte>, const std::string& name, const ReadOptions&,
                        Warnings*) = nullptr;
  // 2D reader.
  Track2D (*read_track)(const std::filesystem::path&, const Read2DOptions&, Warnings*) = nullptr;
  // Writers (3D, 2D); null for a read-only format.
  void (*write)(const Motion&, const std::filesystem::path&) = nullptr;
  void (*write_track)(const Track2D&, const std::filesystem::path&) = nullptr;
  // Why the format is read only, for the error when it is asked for as an output.
  std::string_view read_only_reason{};

  bool readable() const { return read != nullptr || read_track != nullptr; }
  bool writable() const { return write != nullptr || write_track != nullptr; }
  bool has_extension(std::string_view lower_ext) const;
};

// Every format, in the order messages and --format help list them.
const std::vector<FormatSpec>& formats();
// The row of `f`; throws InvalidArgument for kAuto.
const FormatSpec& format_spec(Format f);
// The names (or, with `extensions`, the first extensions, each once) of the formats for which
// `keep` holds, joined by `sep`, the last two by `last_sep`: ("c3d", "trc", "csv") with ", "
// and " or " gives "c3d, trc or csv".
std::string format_list(const std::function<bool(const FormatSpec&)>& keep, std::string_view sep,
                        std::string_view last_sep, bool extensions = false);
// Lower-case extension of a path, with the dot ("" when it has none).
std::string lower_extension(const std::filesystem::path& path);

}  // namespace quadmotion::io
