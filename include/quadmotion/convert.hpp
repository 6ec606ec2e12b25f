// Conversion between motion file formats, with no database and no marker set: read one file,
// write another, keeping what the target format can hold and saying what it cannot.
//
// 3D formats: C3D, TRC and marker CSV are read and written; BVH and the MANN dog joint text
// are read only (a BVH file is a skeleton with joint rotations, quadmotion keeps joint
// positions, so it converts BVH to markers but writes no BVH). 2D formats: DeepLabCut CSV and
// generic 2D CSV are read and written; DeepLabCut .h5 is read only (write the DeepLabCut CSV,
// which DeepLabCut reads too). 3D and 2D do not convert into each other.
//
// Kept: frames, marker or point names, frame rate, first frame number, gaps as gaps (filled
// only with fill_gaps_seconds, by prepare::fill_gaps), the length unit where the target names
// one (C3D, TRC), likelihoods and frame names (2D). C3D analog channels, force platforms and
// events go to C3D only; for other targets the summary lists them under `dropped`.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "quadmotion/io.hpp"

namespace quadmotion::io {

struct ConvertOptions {
  Format input_format = Format::kAuto;   // kAuto: by extension and content
  Format output_format = Format::kAuto;  // kAuto: by the output extension (.csv follows the input: 3D or 2D)
  double unit_mm = 0.0;               // length unit of inputs that state none (BVH, dog joints, marker CSV)
  double fps = 0.0;                   // the input's rate (--input-fps): for files that state none, or wins
  std::string individual;             // multi-animal DeepLabCut: keep this animal only
  double likelihood_threshold = 0.0;  // DeepLabCut: predictions below it become gaps
  double fill_gaps_seconds = 0.0;     // 3D: fill gaps up to this long; 0 = gaps stay gaps
  bool create_dirs = true;            // make a missing output folder under the current directory
  bool IsValid(std::string* error) const;
};

struct ConvertSummary {
  std::string input, output;
  Format input_format = Format::kAuto, output_format = Format::kAuto;
  bool two_d = false;
  int64_t frames = 0;
  int names = 0;  // markers or points
  double fps = 0.0;
  int64_t first_frame = 1;
  std::string length_unit;                                   // unit written (3D), "px" for 2D
  int analog_channels = 0, force_platforms = 0, events = 0;  // written
  int64_t samples_filled = 0;
  double missing_fraction = 0.0;     // after any filling
  std::vector<std::string> dropped;  // what the target cannot hold, one line each
  Warnings warnings;                 // from the reader
  // JSON object with the keys above (formats by name).
  std::string to_json() const;
};

// The output format for `out` given the input's: the option when set, else by extension
// (.c3d, .trc; .csv is marker CSV for 3D input, DeepLabCut CSV for DeepLabCut input and 2D
// CSV for 2D CSV input). Throws InvalidArgument for formats that are read only, or that cross
// between 3D and 2D.
Format output_format_for(const std::filesystem::path& out, Format input, Format requested);

ConvertSummary convert(const std::filesystem::path& in, const std::filesystem::path& out,
                       const ConvertOptions& options = {});

}  // namespace quadmotion::io
