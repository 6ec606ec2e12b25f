// Video input: synthetic marker videos with ground truth, marker detection, tracking,
// key-frame labelling and 2D track output (the paper's sections 4.3 and 7.2-7.3).
//
// Rendering. A synthetic trial (synth::generate_trial) is filmed by a side-view pinhole
// camera (camera::PinholeCamera::look_at) with known intrinsics: the horse is a dark
// silhouette (thick segments for trunk, neck, head and legs), the markers are bright blurred
// discs, over a textured background with sensor noise. Each frame averages `subframes`
// renders over the exposure (motion blur). Body parts are depth ordered: a marker whose centre
// is covered by a nearer part (the trunk or a near-side leg) is not drawn and is recorded as
// not visible. The ground truth per frame and marker is the mean pixel position over the
// exposure and its visibility (visible in every sub-frame).
//
// Tracking. Each frame is decoded (cv::VideoCapture), bright markers are detected (threshold
// plus connected components, or MSER), with intensity-weighted sub-pixel centres and area and
// circularity gates. Every live track is predicted by pyramidal Lucas-Kanade flow (constant
// velocity when the flow fails or the track is coasting), detections are associated to the
// predictions by a gated Hungarian assignment, unmatched tracks coast for a few frames with a
// growing gate and re-acquire their marker, unmatched detections start new tracks. Ambiguous
// associations (two detections nearly equally close) are counted, never hidden.
//
// Labels. A key-frame file `[{"frame": 0, "role": "head", "x": 312.5, "y": 140.0}, ...]` gives
// each role (head, root, heading, hoof_lf, hoof_rf, hoof_lh, hoof_rh) the track nearest the
// point at that frame; the role follows that track until its next key frame, so a later key
// frame corrects a wrong or lost assignment. Two repairs follow the labelling: a role whose
// track ends continues on the track that picks its marker up (stitching), and where a fore
// hoof is found behind the hind hoof of its side (impossible at any instant: the fore hoof
// lifts off before the hind hoof lands in or beyond its print) the two tracks exchanged markers
// where they met, and the two roles exchange tracks from that meeting on. With them one key frame
// per role is enough on the rendered walk and trot (docs/video.md). The output is a DeepLabCut
// CSV (io::write_dlc_csv) with one part per role (x, y in pixels, y down; likelihood 1
// detected, 0.5 coasting).
//
// OpenCV is a private dependency of the library: nothing here exposes its types. Pixels follow
// OpenCV: u right, v down, (0, 0) the centre of the top-left pixel.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "quadmotion/camera.hpp"
#include "quadmotion/motion.hpp"

namespace quadmotion {
class Progress;
}

namespace quadmotion::video {

// The roles a key-frame file may name, in output column order.
inline constexpr std::array<const char*, 7> kRoleNames = {"head",    "root",    "heading", "hoof_lf",
                                                          "hoof_rf", "hoof_lh", "hoof_rh"};

// An 8-bit grey image, row-major, no padding.
struct GrayImage {
  int width = 0, height = 0;
  std::vector<uint8_t> pixels;
  uint8_t at(int x, int y) const { return pixels[static_cast<size_t>(y) * width + x]; }
};

// ---- rendering ----

struct RenderOptions {
  int width = 640, height = 360;
  double fps = 30.0;       // video frame rate
  int subframes = 4;       // renders averaged per frame (motion blur)
  double shutter = 0.25;   // exposure as a fraction of the frame interval
  double focal_px = 0;     // fx = fy; 0 = the image width (53 degrees horizontal field of view)
  double distance_mm = 0;  // camera to the body's mid-plane; 0 = fit the trial's extent
  double camera_height_mm = 1000;
  bool camera_left = true;         // camera on the horse's left (+Y); right legs are the far side
  double marker_diameter_mm = 50;  // bright disc diameter (retro-reflective ball)
  double noise_sigma = 3.0;        // sensor noise, grey levels (standard deviation)
  double marker_blur_sigma = 0.7;  // Gaussian blur of the whole frame, pixels
  uint64_t seed = 1;               // background texture and noise
  std::string codec = "auto";      // four characters, or auto: mp4v for .mp4, MJPG for .avi
  bool IsValid(std::string* error) const;
  // Rate the motion must be sampled at: fps * subframes / shutter (one sample per sub-frame,
  // the exposure at the start of each frame interval).
  double motion_fps() const { return fps * subframes / shutter; }
  // Motion samples per video frame (motion_fps / fps, an integer).
  int step() const;
};

struct GroundTruth {
  camera::PinholeCamera camera;
  double fps = 0;
  int64_t frames = 0;
  int width = 0, height = 0;
  std::vector<std::string> markers;  // the motion's marker names
  std::vector<std::string> roles;    // per marker: role name or "" (from the built-in marker set)
  std::vector<float> pixels;         // frames x markers x 2: mean pixel over the exposure
  std::vector<uint8_t> visible;      // frames x markers: 1 = uncovered in every sub-frame, in the image
  std::vector<float> world;          // frames x markers x 3: mean world position (mm) over the exposure

  const float* pixel(int64_t f, int m) const { return pixels.data() + (f * markers.size() + m) * 2; }
  bool is_visible(int64_t f, int m) const { return visible[f * markers.size() + m] != 0; }
  // Marker index playing `role` (the first marker of the role), or -1.
  int role_marker(const std::string& role) const;
  double visible_fraction() const;
  // The 2D truth as a track, parts named by marker; invisible samples missing when visible_only.
  Track2D to_track(bool visible_only = true) const;
  // The same with parts named by role (role markers only), as the tracker writes it.
  Track2D to_role_track(bool visible_only = true) const;
  // The 3D positions at the video frames (for calibration), markers named as the motion.
  Motion to_motion() const;
  // Key frames from the truth: each role's marker at each of `frames` where it is visible.
  std::vector<struct KeyFrame> keyframes(std::span<const int64_t> frames) const;
  // One key frame per role, at the first frame where its marker is visible (a labeller's
  // minimum: every role named once), plus each role's marker at every `every`-th frame after
  // frame 0 where it is visible (every = 0: none).
  std::vector<struct KeyFrame> first_keyframes(int64_t every = 0) const;
  // Mean depth (mm) of a role's marker from the camera over the frames: for "root" the
  // weak-perspective scale (mm per normalised image unit) a reconstruction of this video
  // needs (camera.json's withers_depth_mm). NaN when the role has no marker.
  double mean_depth(const std::string& role) const;
};

// Renders `motion` (sampled at options.motion_fps(), Z up, mm; a horse-vhdc or horse14 marker
// set) to a video file. Frames: floor((motion frames) / step). Throws InvalidArgument on bad
// options or a motion at the wrong rate, Error when the video cannot be written.
GroundTruth render_video(const Motion& motion, const RenderOptions& options,
                         const std::filesystem::path& path, Progress* progress = nullptr);
// The same into memory (grey frames), for tests and the benchmark.
GroundTruth render_frames(const Motion& motion, const RenderOptions& options, std::vector<GrayImage>* frames);

// A synthetic trial sampled for rendering is synth::video_motion (synth.hpp): the generator
// sits above this module.

// ---- detection ----

enum class Detector { kBlob, kMser };
std::string detector_name(Detector d);        // "blob", "mser"
Detector parse_detector(const std::string&);  // throws InvalidArgument

struct DetectOptions {
  Detector detector = Detector::kBlob;
  int threshold = 170;           // grey level above which a pixel may be marker (blob; MSER ROI)
  double min_area = 4;           // pixels
  double max_area = 600;         // pixels
  double min_circularity = 0.2;  // 4 pi area / perimeter^2 of the region (1 = disc); blur streaks are ~0.3
  int mser_delta = 5;            // cv::MSER delta
  bool IsValid(std::string* error) const;
};

struct Detection {
  float x = 0, y = 0;  // intensity-weighted centre, pixels
  float area = 0;      // pixels
  float circularity = 0;
  float peak = 0;  // brightest grey level
};

std::vector<Detection> detect_markers(const GrayImage& image, const DetectOptions& options);

// ---- assignment ----

// Minimum-cost assignment with a gate: row r is matched to a column c with cost[r * cols + c]
// <= gate, or left unmatched at cost `gate`; each column at most once; the total cost is
// minimal (Hungarian algorithm, O(n^3)). Returns per row the column or -1.
std::vector<int> assign(std::span<const double> cost, int rows, int cols, double gate);

// ---- key frames ----

struct KeyFrame {
  int64_t frame = 0;
  std::string role;
  double x = 0, y = 0;  // pixels
};
// Parses the JSON array; throws FormatError naming the entry for a wrong shape, an unknown
// role (naming the known ones) or a negative frame.
std::vector<KeyFrame> parse_keyframes(const std::string& text, const std::string& source = "<json>");
std::vector<KeyFrame> read_keyframes(const std::filesystem::path& path);
std::string keyframes_to_json(std::span<const KeyFrame> keyframes);

// ---- tracking ----

struct TrackOptions {
  DetectOptions detect;
  int lk_window = 21;  // pyramidal Lucas-Kanade window, pixels
  int lk_levels = 3;   // pyramid levels above the base
  double gate_px = 0;  // association gate; 0 = gate_fraction x the image width
  double gate_fraction = 0.06;
  double flow_agreement =
      0.3;                    // flow is used within this fraction of the gate of the constant-velocity guess
  int max_coast_frames = 15;  // frames a track survives without a detection
  double coast_gate_growth = 0.15;  // the gate grows by this fraction per coasted frame
  double ambiguity_ratio = 0.8;     // second-best / best distance below 1/this counts as ambiguous
  double keyframe_radius_px = 0;    // a key frame takes the nearest track within this; 0 = the gate
  // Role repairs after labelling (docs/video.md, "Key frames"): a role whose track ends goes on
  // with a track that starts where its marker reappears; a fore hoof found behind the hind hoof
  // of its side (by more than order_margin_px, order_persistence detected samples in a row) means
  // the two tracks exchanged markers where they met, and the roles exchange tracks from there.
  bool stitch = true;
  bool repair_order = true;
  double order_margin_px = 2.0;
  // Detected samples in a row out of order before the ordering repair acts: the synthetic
  // walks put a hind hoof up to 13 px ahead of the fore hoof for one or two frames.
  int order_persistence = 3;
  bool IsValid(std::string* error) const;
};

struct RoleSummary {
  std::string role;
  int64_t present = 0, detected = 0, coasted = 0;  // frames
  std::vector<int> tracks;                         // track ids the role followed, in order
  int reassignments = 0;  // key frames that moved the role from a track still alive to another
};

struct TrackSummary {
  std::string source;
  int width = 0, height = 0;
  double fps = 0;
  int64_t frames = 0;
  int64_t tracks = 0;  // tracks started
  double detections_per_frame = 0;
  int64_t ambiguous = 0;      // associations with a close second candidate (possible ID switch)
  int64_t reacquired = 0;     // coasting tracks that found their marker again
  int64_t stitched = 0;       // role continued on a new track after its track ended
  int64_t order_repairs = 0;  // fore/hind roles of one side exchanged tracks (ordering repair)
  std::vector<RoleSummary> roles;
  std::vector<std::string> warnings;
  double decode_seconds = 0, detect_seconds = 0, flow_seconds = 0, assign_seconds = 0, seconds = 0;
  double frames_per_second = 0;  // frames / seconds (decode, detection, flow, association; no output)
  std::string to_json() const;   // keys documented in docs/video.md
};

struct TrackResult {
  TrackSummary summary;
  Track2D roles;  // one part per role of kRoleNames with a key frame; empty parts without key frames
  // Every track: frames x tracks x 2 (NaN outside the track's life), for previews and tests.
  int64_t num_tracks = 0;
  std::vector<float> tracks_xy;
  std::vector<uint8_t> tracks_state;  // 0 absent, 1 detected, 2 coasting
};

struct TrackIO {
  std::filesystem::path preview;      // overlay video (empty = none); written beside, renamed at the end
  std::filesystem::path preview_png;  // one overlay frame as PNG (empty = none)
  int64_t preview_png_frame = 0;
};

// Frame count the container declares (an estimate for some formats), 0 when unknown or the
// file cannot be opened; for progress bars only.
int64_t video_frame_count(const std::filesystem::path& path);

// Tracks a video file. Key frames are checked against the video (frame beyond the last, role
// unknown) before any output is written. Throws FormatError for a file that is not a video or
// has no frames, InvalidArgument for bad options or key frames.
TrackResult track_video(const std::filesystem::path& path, const TrackOptions& options,
                        std::span<const KeyFrame> keyframes, const TrackIO& io = {},
                        Progress* progress = nullptr);
// The same on frames in memory (source names them in messages).
TrackResult track_frames(std::span<const GrayImage> frames, double fps, const TrackOptions& options,
                         std::span<const KeyFrame> keyframes, const std::string& source = "<frames>");

// ---- evaluation against ground truth ----

struct RoleScore {
  int64_t visible = 0, within = 0;  // visible truth samples; of those, tracked within tolerance
  double mean_error_px = 0;         // over visible samples the output has
  int id_switches = 0;              // the output's nearest marker changed to a different one
};
struct TrackingScore {
  double tolerance_px = 2.0;
  int64_t visible = 0, within = 0, present = 0;
  double within_fraction = 0;  // within / visible
  double mean_error_px = 0;
  int id_switches = 0;       // sum over roles
  int64_t wrong_frames = 0;  // output samples nearer another marker than their own (within tolerance)
  std::map<std::string, RoleScore> roles;
  std::string to_json() const;
};
// Scores a role track (parts named by role, as track_video writes) against the truth.
// An ID switch: the marker nearest the output (within `id_radius_px`) changes from one marker
// to another between consecutive identified samples.
TrackingScore score_tracks(const Track2D& roles, const GroundTruth& truth, double tolerance_px = 2.0,
                           double id_radius_px = 6.0);

}  // namespace quadmotion::video
