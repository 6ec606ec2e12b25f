// Readers and writers of motion files. Every reader validates its input once, converts to
// the library's convention (millimetres, Z up, NaN = missing) and throws FormatError naming
// the file, the place and what was expected versus found. Recoverable oddities (a truncated
// data section, a cut-short last text row) are reported through `Warnings` and reading goes on.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "quadmotion/motion.hpp"

namespace quadmotion::io {

using Warnings = std::vector<std::string>;

enum class Format { kAuto, kC3d, kBvh, kTrc, kCsv, kDogJoints, kDlc, kCsv2d, kDlcH5 };

// Format name as used on the command line: "c3d", "bvh", "trc", "csv", "dog-joints", "dlc",
// "csv2d", "dlc-h5".
std::string format_name(Format f);
// Parses a format name (also "auto"); throws InvalidArgument on an unknown name.
Format parse_format(const std::string& name);
// Detects the format from the extension and, where ambiguous, the first bytes or lines.
Format detect_format(const std::filesystem::path& path);

// Axis that is "up" in a source file; readers rotate it to +Z.
enum class UpAxis { kX, kY, kZ };

struct ReadOptions {
  Format format = Format::kAuto;
  // Frame rate to use when the file does not give one (CSV without a Time column), or to
  // override it; 0 = take it from the file.
  double fps = 0.0;
  // BVH/dog-joints: length unit of the file in millimetres (1000 = metres, 10 = cm,
  // 0 = the format's default: metres for the dog files; for BVH metres unless the file looks
  // like CMU data, whose unit is 0.056444 m).
  double unit_mm = 0.0;
  // Up axis of the source; default per format (BVH and dog joints: Y; others: Z).
  std::optional<UpAxis> up;
  // fps and unit_mm finite and >= 0 (the format is any value of Format).
  bool IsValid(std::string* error) const;
};

// Millimetres per unit for a --unit option: "mm", "cm", "m" (also "in"); throws InvalidArgument
// naming the accepted units otherwise.
double parse_length_unit(const std::string& name);
// True for the 2D keypoint formats (dlc, dlc-h5, csv2d).
bool is_2d_format(Format f);

// Reads any supported 3D motion file (C3D, BVH, TRC, marker CSV, dog joint text).
Motion read_motion(const std::filesystem::path& path, const ReadOptions& options = {},
                   Warnings* warnings = nullptr);

Motion read_c3d(const std::filesystem::path& path, Warnings* warnings = nullptr);
// The same from bytes in memory (used by read_c3d, the fuzzer and the mutation test); `name`
// stands for the file in messages, meta.source and (its stem) meta.name.
Motion read_c3d_bytes(std::span<const std::byte> bytes, const std::string& name,
                      Warnings* warnings = nullptr);

// Header and parameter facts of a C3D file, as read_c3d interprets them (see
// docs/formats-c3d.md). Frame numbers are the file's own (1-based in most files).
struct C3dInfo {
  std::string processor;            // "intel", "dec" or "mips"
  bool float_storage = false;       // POINT:SCALE < 0
  double scale = 0.0;               // POINT:SCALE (header word 7 when the parameter is absent)
  int points = 0;                   // 3D points per frame (header word 2)
  int analog_per_frame = 0;         // analog samples per 3D frame, all channels together
  int analog_channels = 0;          // ANALOG:USED
  double rate = 0.0;                // POINT:RATE, Hz
  double analog_rate = 0.0;         // ANALOG:RATE, Hz (0 when absent)
  std::string units;                // POINT:UNITS as written, trimmed
  double unit_mm = 1.0;             // millimetres per unit of the file
  int64_t first_frame = 1;          // number of the first frame stored
  int64_t frames_declared = 0;      // frame count the header/parameters promise
  int64_t frames = 0;               // whole frames the data section holds (what read_c3d returns)
  int64_t data_start = 0;           // byte offset of the data section
  std::vector<std::string> labels;  // point labels as read_c3d names the markers
  // Analog channels (names, units, descriptions, rate, force platforms; `samples` left empty),
  // and the samples per channel that the data section holds.
  AnalogData analog;
  int64_t analog_samples = 0;
  // EVENT group (or, when it is absent, the header's event block), times in seconds.
  std::vector<MotionEvent> events;
};
// Parses the header and parameter section; does not require point data (an analog-only
// file gives points = 0). Throws FormatError like read_c3d.
C3dInfo read_c3d_info(const std::filesystem::path& path, Warnings* warnings = nullptr);
Motion read_bvh(const std::filesystem::path& path, const ReadOptions& options = {},
                Warnings* warnings = nullptr);
// The same from text in memory (for fuzzing and tests); `name` stands in for the file name
// in error messages and becomes meta.name.
Motion read_bvh_text(std::string_view text, const std::string& name, const ReadOptions& options = {},
                     Warnings* warnings = nullptr);
Motion read_trc(const std::filesystem::path& path, Warnings* warnings = nullptr);
// Marker CSV: columns <Name>X,<Name>Y,<Name>Z, optional "Frame" and "Time" columns (the
// VHDC layout). fps from the Time column, else from options.fps, else an error.
Motion read_marker_csv(const std::filesystem::path& path, const ReadOptions& options = {},
                       Warnings* warnings = nullptr);
// The text readers over text in memory (the server's uploads, tests): `name` stands for the
// file in messages and meta.source, its stem becomes meta.name.
Motion read_marker_csv_text(std::string_view text, const std::string& name, const ReadOptions& options = {},
                            Warnings* warnings = nullptr);
Motion read_trc_text(std::string_view text, const std::string& name, Warnings* warnings = nullptr);
// Any 3D motion file held in memory (an upload): the format from options.format, else from
// the extension of `name` (.c3d, .bvh, .trc, .csv); the rest as read_motion. Throws
// InvalidArgument for a 2D file, a dog joint file or an unknown extension.
Motion read_motion_bytes(std::span<const std::byte> bytes, const std::string& name,
                         const ReadOptions& options = {}, Warnings* warnings = nullptr);
// MANN dog joint positions: 27 joints x 3 per line, metres, Y up, 60 fps.
Motion read_dog_joints(const std::filesystem::path& path, const ReadOptions& options = {},
                       Warnings* warnings = nullptr);

// Intel float. Keeps first_frame, meta.length_unit (mm, cm or m), the analog channels and
// force platforms (rate an integer multiple of fps) and the events (at most 255, the
// C3D parameter limit); throws InvalidArgument naming what does not fit.
void write_c3d(const Motion& motion, const std::filesystem::path& path);
void write_trc(const Motion& motion, const std::filesystem::path& path);
void write_marker_csv(const Motion& motion, const std::filesystem::path& path);
// Writes by extension (.c3d, .trc, .csv).
void write_motion(const Motion& motion, const std::filesystem::path& path);
// Makes sure the folder of an output file exists: returns `path` when it does; creates it
// when `create_dirs` and it lies under the current directory; otherwise throws
// InvalidArgument naming the missing folder (never a temporary file name).
std::filesystem::path prepare_output_path(const std::filesystem::path& path, bool create_dirs = true);

struct Read2DOptions {
  Format format = Format::kAuto;      // kDlc, kDlcH5 or kCsv2d
  double likelihood_threshold = 0.0;  // DLC predictions below it become missing
  // The track's rate (the CLI's --input-fps); 0 = the file's own (Time column, else sidecar).
  // A given rate wins over the file's, with a warning when they disagree.
  double fps = 0.0;
  // Multi-animal DeepLabCut (an `individuals` header level): keep only this individual, its
  // points named by body part. Empty: every individual, points named <individual>_<bodypart>.
  std::string individual;
  // A 2D format (or kAuto), the threshold in [0, 1], fps finite and >= 0.
  bool IsValid(std::string* error) const;
};

// The sidecar of a 2D track file: `<file>.json` beside it (tracks.csv -> tracks.csv.json).
// DeepLabCut CSV has no place for the frame rate, so the tracker (and write_dlc_csv whenever
// the rate is known) keeps it there, and read_track2d reads it. JSON keys (docs/formats.md):
// "fps" (Hz, > 0, required), "frames", "width", "height" (image size in pixels), "video"
// (the source video), "generator"; unknown keys are ignored.
struct TrackSidecar {
  double fps = 0.0;
  int64_t frames = -1;        // -1 = not stated
  int width = 0, height = 0;  // 0 = not stated
  std::string video, generator;
};
std::filesystem::path sidecar_path(const std::filesystem::path& track_file);
// The sidecar of `track_file`, or nullopt when there is none. Throws FormatError naming the
// sidecar when it is not such JSON.
std::optional<TrackSidecar> read_track_sidecar(const std::filesystem::path& track_file);
void write_track_sidecar(const TrackSidecar& sidecar, const std::filesystem::path& track_file);

// DeepLabCut CSV (labelled layout: three index columns and x, y; prediction layout: one
// index column and x, y, likelihood) or a generic 2D CSV (<Name>_x,<Name>_y or <Name>X,<Name>Y
// columns, optional Frame/Time). Empty cells become missing. The rate: options.fps, else the
// Time column, else the sidecar, else 0 (unknown; the caller assumes one and says so).
Track2D read_track2d(const std::filesystem::path& path, const Read2DOptions& options = {},
                     Warnings* warnings = nullptr);
// DeepLabCut .h5 (pandas "table" or "fixed" layout, read with libhdf5); gives the same track
// as read_track2d on the CSV of the same predictions. read_track2d calls it for kDlcH5.
Track2D read_dlc_h5(const std::filesystem::path& path, const Read2DOptions& options = {},
                    Warnings* warnings = nullptr);
// Writes a DeepLabCut prediction-layout CSV (scorer "quadmotion"; the individuals header row
// when the points carry names from track.individuals). When track.fps > 0 it also writes the
// sidecar (fps and frames from the track, the rest from `info`); otherwise it removes a
// sidecar left from an earlier file of that name, which would state a wrong rate.
void write_dlc_csv(const Track2D& track, const std::filesystem::path& path, const TrackSidecar& info = {});
// Writes a generic 2D CSV: Frame (the file's frame numbers or names), Time when fps > 0,
// then <name>_x, <name>_y (and <name>_likelihood when the track has likelihoods).
void write_csv2d(const Track2D& track, const std::filesystem::path& path);
// The same from text in memory (the server's uploads); `name` stands for the file in
// messages and meta.source, its stem becomes meta.name.
Track2D read_track2d_text(std::string_view text, const std::string& name, const Read2DOptions& options = {},
                          Warnings* warnings = nullptr);

}  // namespace quadmotion::io
