// The Motion model: marker trajectories as one struct of arrays.
//
// A Motion holds `num_frames` x `markers.size()` x 3 float32 coordinates in one contiguous
// buffer, frame-major (frame f, marker m, axis a at xyz[(f * M + m) * 3 + a]). Units are
// millimetres, the world is Z up, and a missing marker sample is NaN in all three axes.
// Readers convert to this convention; algorithms take spans of the buffer and never own
// per-marker or per-frame objects. Track2D is the 2D counterpart (pixels or normalised
// image coordinates) used by DeepLabCut input, video tracks and reconstruction.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace quadmotion {

inline constexpr float kMissing = std::numeric_limits<float>::quiet_NaN();

// Descriptive metadata of one recording. Everything is optional text.
struct MotionMeta {
  std::string name;     // trial name (defaults to the file stem)
  std::string subject;  // animal id, e.g. "Horse1"
  std::string session;  // e.g. "M1"
  std::string label;    // class label, e.g. "walk"
  std::string take;     // e.g. "1"
  std::string source;   // path of the file it was read from
  // Length unit the source file stated ("mm", "cm", "m"; empty = mm or unknown). The data are
  // always millimetres; writers of formats that carry a unit (C3D, TRC) write in this one, so a
  // conversion keeps the file's unit.
  std::string length_unit;
};

// A force platform as C3D's FORCE_PLATFORM group describes it: its type (1-4, 6, 7, ...),
// the 1-based analog channel numbers of its signals, the four corners and the origin
// offset, in millimetres in the world frame of the points (C3D axes, before any up-axis turn).
struct ForcePlatform {
  int type = 0;
  std::vector<int> channels;
  std::array<float, 12> corners{};  // corner k at [3k, 3k + 3)
  std::array<float, 3> origin{};
};

// Analog channels recorded with the markers (force plates, EMG), as C3D stores them.
// `rate` is samples per second (C3D requires an integer multiple of the point rate); values
// are in each channel's own unit after the file's scale and offset. Sample s of channel c is
// samples[s * names.size() + c]; NaN is a missing sample.
struct AnalogData {
  double rate = 0.0;
  std::vector<std::string> names;
  std::vector<std::string> units;         // one per channel (may be empty text)
  std::vector<std::string> descriptions;  // one per channel (may be empty text)
  int64_t num_samples = 0;
  std::vector<float> samples;
  std::vector<ForcePlatform> platforms;

  int num_channels() const { return static_cast<int>(names.size()); }
  bool empty() const { return names.empty(); }
  float at(int64_t s, int c) const {
    return samples[static_cast<size_t>(s) * names.size() + static_cast<size_t>(c)];
  }
};

// A labelled instant (C3D EVENT), such as label "Foot Strike" in context "Left". Times follow
// the C3D convention (BTK, ezc3d, Vicon): seconds from the file's frame number 1, so the frame
// numbered n by the file lies at (n - 1) / fps and the motion's frame index f at
// (first_frame - 1 + f) / fps.
struct MotionEvent {
  std::string label;
  std::string context;      // "Left", "Right", "General", ...
  std::string description;  // free text
  std::string subject;      // optional subject name
  double time_s = 0.0;
};

struct Motion {
  double fps = 0.0;                  // frames per second, > 0 for a valid motion
  std::vector<std::string> markers;  // marker names, unique
  int64_t num_frames = 0;
  std::vector<float> xyz;  // num_frames * markers.size() * 3, mm, Z up, NaN = missing
  MotionMeta meta;
  // Number the source file gives its first frame (C3D and TRC count from 1; a trimmed
  // recording starts later). Frame index f is the file's frame first_frame + f.
  int64_t first_frame = 1;
  AnalogData analog;                // empty unless the source has analog channels (C3D)
  std::vector<MotionEvent> events;  // in file order

  Motion() = default;
  // Allocates a motion of `frames` frames filled with NaN.
  Motion(int64_t frames, std::vector<std::string> marker_names, double frames_per_second);

  int num_markers() const { return static_cast<int>(markers.size()); }
  int64_t stride() const { return static_cast<int64_t>(markers.size()) * 3; }

  // All coordinates of frame f (markers x 3).
  std::span<float> frame(int64_t f) { return {xyz.data() + f * stride(), static_cast<size_t>(stride())}; }
  std::span<const float> frame(int64_t f) const {
    return {xyz.data() + f * stride(), static_cast<size_t>(stride())};
  }
  // Pointer to the 3 coordinates of marker m in frame f.
  float* at(int64_t f, int m) { return xyz.data() + f * stride() + m * 3; }
  const float* at(int64_t f, int m) const { return xyz.data() + f * stride() + m * 3; }
  bool present(int64_t f, int m) const { return !std::isnan(at(f, m)[0]); }

  // Index of a marker by exact name, or -1.
  int marker_index(std::string_view name) const;
  // Fraction of (frame, marker) samples that are missing, 0 for an empty motion.
  double missing_fraction() const;
  // Duration in seconds (num_frames / fps).
  double duration() const { return fps > 0 ? static_cast<double>(num_frames) / fps : 0.0; }
  // Time in seconds (C3D convention, see MotionEvent) of frame index f.
  double time_of(int64_t f) const { return static_cast<double>(first_frame - 1 + f) / fps; }
  // Frame index nearest to an event time (may lie outside [0, num_frames)).
  int64_t frame_of(double time_s) const {
    return static_cast<int64_t>(std::llround(time_s * fps)) - (first_frame - 1);
  }
  // Throws InvalidArgument when the buffer size, fps, marker names or analog data are inconsistent.
  void validate() const;
};

// 2D keypoint tracks: num_frames x points.size() x 2, NaN = missing, plus an optional
// per-sample likelihood (empty, or num_frames * points.size()).
struct Track2D {
  double fps = 0.0;  // 0 when unknown (e.g. labelled still images)
  std::vector<std::string> points;
  int64_t num_frames = 0;
  std::vector<float> xy;
  std::vector<float> likelihood;
  std::vector<std::string> frame_names;  // optional per-frame ids (image file names)
  // Multi-animal DeepLabCut: the individuals of the file, in order (empty for one animal).
  std::vector<std::string> individuals;
  MotionMeta meta;

  Track2D() = default;
  Track2D(int64_t frames, std::vector<std::string> point_names, double frames_per_second);

  int num_points() const { return static_cast<int>(points.size()); }
  float* at(int64_t f, int p) { return xy.data() + (f * num_points() + p) * 2; }
  const float* at(int64_t f, int p) const { return xy.data() + (f * num_points() + p) * 2; }
  bool present(int64_t f, int p) const { return !std::isnan(at(f, p)[0]); }
  int point_index(std::string_view name) const;
  double missing_fraction() const;
  void validate() const;
};

}  // namespace quadmotion
