// Tracking entry points (include/quadmotion/video.hpp): options, key-frame files, tracking a
// video or frames in memory, the preview. The tracker is tracker.cpp, the labelling and its
// repairs labelling.cpp, the scoring scoring.cpp.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "internal.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/video.hpp"
#include "tracker.hpp"
#include "util/json_parse.hpp"

namespace quadmotion::video {
namespace {

using detail::Clock;
using detail::since;
using detail::Tracker;

bool known_role(const std::string& r) {
  return std::find_if(kRoleNames.begin(), kRoleNames.end(), [&](const char* k) { return r == k; }) !=
         kRoleNames.end();
}
std::string role_list() {
  std::string s;
  for (const char* r : kRoleNames) s += (s.empty() ? "" : ", ") + std::string(r);
  return s;
}

void check_keyframes(std::span<const KeyFrame> keyframes, int64_t frames, int width, int height,
                     const std::string& source) {
  for (size_t i = 0; i < keyframes.size(); ++i) {
    const auto& k = keyframes[i];
    if (!known_role(k.role))
      throw InvalidArgument(
          fmt::format("key frame {}: unknown role '{}' (known: {})", i, k.role, role_list()));
    if (k.frame < 0 || k.frame >= frames)
      throw InvalidArgument(fmt::format("key frame {}: frame {} does not exist in {} ({} frames, 0-{})", i,
                                        k.frame, source, frames, frames - 1));
    if (!(k.x >= -0.5 && k.x <= width - 0.5 && k.y >= -0.5 && k.y <= height - 0.5))
      throw InvalidArgument(fmt::format("key frame {}: point ({:g}, {:g}) lies outside the {}x{} image", i,
                                        k.x, k.y, width, height));
  }
}

const cv::Scalar kRoleColours[7] = {{60, 60, 255}, {60, 220, 60}, {255, 160, 40}, {0, 220, 255},
                                    {255, 0, 255}, {255, 255, 0}, {40, 120, 255}};

// Draws tracks (grey), role tracks (coloured, labelled) and short trails on a BGR frame.
void draw_overlay(cv::Mat& bgr, const TrackResult& res, int64_t f) {
  const int64_t T = res.num_tracks;
  for (int64_t t = 0; t < T; ++t) {
    if (res.tracks_state[f * T + t] == 0) continue;
    const cv::Point2f p(res.tracks_xy[(f * T + t) * 2], res.tracks_xy[(f * T + t) * 2 + 1]);
    cv::circle(bgr, p, 7, cv::Scalar(160, 160, 160), 1, cv::LINE_AA);
  }
  const Track2D& r = res.roles;
  for (int p = 0; p < r.num_points(); ++p) {
    const cv::Scalar colour = kRoleColours[p % 7];
    for (int64_t g = std::max<int64_t>(1, f - 12); g <= f; ++g)
      if (r.present(g, p) && r.present(g - 1, p))
        cv::line(bgr, cv::Point2f(r.at(g - 1, p)[0], r.at(g - 1, p)[1]),
                 cv::Point2f(r.at(g, p)[0], r.at(g, p)[1]), colour, 1, cv::LINE_AA);
    if (!r.present(f, p)) continue;
    const cv::Point2f c(r.at(f, p)[0], r.at(f, p)[1]);
    const bool coasting = r.likelihood[f * r.num_points() + p] < 1.f;
    cv::circle(bgr, c, 9, colour, coasting ? 1 : 2, cv::LINE_AA);
    cv::putText(bgr, r.points[p], c + cv::Point2f(10, -8), cv::FONT_HERSHEY_SIMPLEX, 0.4, colour, 1,
                cv::LINE_AA);
  }
  cv::putText(bgr, fmt::format("frame {}", f), cv::Point(8, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

cv::Mat to_gray(const cv::Mat& frame) {
  if (frame.channels() == 1) return frame;
  cv::Mat g;
  cv::cvtColor(frame, g, frame.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return g;
}

cv::VideoCapture open_video(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw FormatError(path.string(), "byte 0", "expected a video file, found no such file");
  detail::quiet_ffmpeg();
  cv::VideoCapture cap(path.string(), cv::CAP_FFMPEG);
  if (!cap.isOpened())
    throw FormatError(path.string(), "byte 0",
                      "expected a video FFmpeg can decode, found an unreadable or non-video file");
  return cap;
}

// Films the overlay of `res` over the video again: the preview video and/or one PNG frame.
void write_preview(const std::filesystem::path& path, const TrackResult& res, const TrackIO& io) {
  cv::Mat frame;
  cv::VideoCapture again = open_video(path);
  cv::VideoWriter writer;
  const auto tmp = detail::partial_path(io.preview);
  if (!io.preview.empty()) {
    writer.open(tmp.string(), cv::CAP_FFMPEG, detail::fourcc_for(io.preview, "auto"), res.summary.fps,
                cv::Size(res.summary.width, res.summary.height), true);
    if (!writer.isOpened()) throw Error(io.preview.string() + ": cannot open a video writer for the preview");
  }
  cv::Mat bgr;
  for (int64_t f = 0; f < res.summary.frames && again.read(frame); ++f) {
    if (frame.channels() == 1)
      cv::cvtColor(frame, bgr, cv::COLOR_GRAY2BGR);
    else
      bgr = frame.clone();
    draw_overlay(bgr, res, f);
    if (writer.isOpened()) writer.write(bgr);
    if (!io.preview_png.empty() && f == std::clamp<int64_t>(io.preview_png_frame, 0, res.summary.frames - 1))
      if (!cv::imwrite(io.preview_png.string(), bgr))
        throw Error(io.preview_png.string() + ": cannot write the PNG");
  }
  if (writer.isOpened()) {
    writer.release();
    std::error_code ec;
    std::filesystem::rename(tmp, io.preview, ec);
    if (ec) throw Error(io.preview.string() + ": cannot move the preview into place: " + ec.message());
  }
}

}  // namespace

bool TrackOptions::IsValid(std::string* error) const {
  if (!detect.IsValid(error)) return false;
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (lk_window < 5 || lk_window > 101)
    return fail(fmt::format("track: LK window must be 5-101, found {}", lk_window));
  if (lk_levels < 0 || lk_levels > 8)
    return fail(fmt::format("track: LK levels must be 0-8, found {}", lk_levels));
  if (gate_px < 0 || keyframe_radius_px < 0) return fail("track: gate and key-frame radius must be >= 0");
  if (max_coast_frames < 0) return fail("track: max coast frames must be >= 0");
  if (coast_gate_growth < 0) return fail("track: coast gate growth must be >= 0");
  if (!(ambiguity_ratio > 0 && ambiguity_ratio <= 1)) return fail("track: ambiguity ratio must be in (0, 1]");
  if (!(order_margin_px >= 0) || !std::isfinite(order_margin_px))
    return fail(fmt::format("track: order margin must be >= 0 px, found {:g}", order_margin_px));
  if (order_persistence < 1)
    return fail(fmt::format("track: order persistence must be >= 1 frame, found {}", order_persistence));
  return true;
}

int64_t video_frame_count(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return 0;
  detail::quiet_ffmpeg();
  cv::VideoCapture cap(path.string(), cv::CAP_FFMPEG);
  if (!cap.isOpened()) return 0;
  const double n = cap.get(cv::CAP_PROP_FRAME_COUNT);
  return n > 0 && std::isfinite(n) ? static_cast<int64_t>(n) : 0;
}

// ---- key frames ----

std::vector<KeyFrame> parse_keyframes(const std::string& text, const std::string& source) {
  nlohmann::json j =
      util::parse_json(text, source, "expected a JSON array of key frames, found invalid JSON");
  if (!j.is_array())
    throw FormatError(source, "top level", "expected a JSON array of {frame, role, x, y} objects");
  std::vector<KeyFrame> out;
  for (size_t i = 0; i < j.size(); ++i) {
    const auto& e = j[i];
    const std::string place = fmt::format("key frame {}", i);
    if (!e.is_object()) throw FormatError(source, place, "expected an object {frame, role, x, y}");
    for (const char* key : {"frame", "role", "x", "y"})
      if (!e.contains(key))
        throw FormatError(source, place, fmt::format("expected key \"{}\", found none", key));
    if (!e["frame"].is_number_integer()) throw FormatError(source, place, "expected an integer frame");
    if (!e["role"].is_string()) throw FormatError(source, place, "expected a role name string");
    if (!e["x"].is_number() || !e["y"].is_number())
      throw FormatError(source, place, "expected numbers x and y");
    KeyFrame k;
    k.frame = e["frame"].get<int64_t>();
    k.role = e["role"].get<std::string>();
    k.x = e["x"].get<double>(), k.y = e["y"].get<double>();
    if (k.frame < 0)
      throw FormatError(source, place, fmt::format("expected a frame >= 0, found {}", k.frame));
    if (!known_role(k.role))
      throw FormatError(source, place, fmt::format("expected a role of {}, found '{}'", role_list(), k.role));
    if (!std::isfinite(k.x) || !std::isfinite(k.y))
      throw FormatError(source, place, "expected finite x and y");
    out.push_back(k);
  }
  return out;
}

std::vector<KeyFrame> read_keyframes(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw FormatError(path.string(), "byte 0", "expected a readable key-frame file, found none");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_keyframes(ss.str(), path.string());
}

std::string keyframes_to_json(std::span<const KeyFrame> keyframes) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& k : keyframes) j.push_back({{"frame", k.frame}, {"role", k.role}, {"x", k.x}, {"y", k.y}});
  return j.dump(1);
}

// ---- tracking ----

TrackResult track_frames(std::span<const GrayImage> frames, double fps, const TrackOptions& options,
                         std::span<const KeyFrame> keyframes, const std::string& source) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument(error);
  if (frames.empty()) throw FormatError(source, "frame 0", "expected at least one frame, found none");
  TrackSummary s;
  s.source = source, s.fps = fps, s.width = frames[0].width, s.height = frames[0].height;
  check_keyframes(keyframes, static_cast<int64_t>(frames.size()), s.width, s.height, source);
  const auto t0 = Clock::now();
  Tracker tracker(options, s.width, &s);
  for (const auto& f : frames) tracker.push(detail::as_mat(f));
  tracker.finish();
  s.seconds = since(t0);
  s.frames_per_second = s.seconds > 0 ? static_cast<double>(frames.size()) / s.seconds : 0;
  return detail::assemble(tracker, options, keyframes, std::move(s));
}

TrackResult track_video(const std::filesystem::path& path, const TrackOptions& options,
                        std::span<const KeyFrame> keyframes, const TrackIO& io, Progress* progress) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument(error);
  for (const auto& k : keyframes)
    if (!known_role(k.role))
      throw InvalidArgument(fmt::format("key frame: unknown role '{}' (known: {})", k.role, role_list()));
  cv::VideoCapture cap = open_video(path);
  TrackSummary s;
  s.source = path.string();
  s.fps = cap.get(cv::CAP_PROP_FPS);
  if (!(s.fps > 0) || !std::isfinite(s.fps))
    s.fps = 30.0, s.warnings.push_back("the video gives no frame rate; 30 assumed (set it with --input-fps)");
  const auto t0 = Clock::now();
  std::unique_ptr<Tracker> tracker;
  cv::Mat frame;
  for (;;) {
    auto td = Clock::now();
    if (!cap.read(frame) || frame.empty()) break;
    const cv::Mat gray = to_gray(frame);
    s.decode_seconds += since(td);
    if (!tracker) {
      s.width = gray.cols, s.height = gray.rows;
      tracker = std::make_unique<Tracker>(options, s.width, &s);
    }
    tracker->push(gray);
    if (progress) progress->update(tracker->frames());
  }
  if (!tracker || tracker->frames() == 0)
    throw FormatError(path.string(), "frame 0", "expected at least one video frame, found none");
  tracker->finish();
  s.seconds = since(t0);
  s.frames_per_second = static_cast<double>(tracker->frames()) / std::max(1e-9, s.seconds);
  check_keyframes(keyframes, tracker->frames(), s.width, s.height, path.string());
  TrackResult res = detail::assemble(*tracker, options, keyframes, std::move(s));

  if (!io.preview.empty() || !io.preview_png.empty()) write_preview(path, res, io);
  return res;
}

std::string TrackSummary::to_json() const {
  nlohmann::json j;
  j["source"] = source;
  j["width"] = width, j["height"] = height, j["fps"] = fps, j["frames"] = frames;
  j["tracks"] = tracks;
  j["detections_per_frame"] = detections_per_frame;
  j["ambiguous"] = ambiguous;
  j["reacquired"] = reacquired;
  j["stitched"] = stitched;
  j["order_repairs"] = order_repairs;
  j["seconds"] = {{"total", seconds},
                  {"decode", decode_seconds},
                  {"detect", detect_seconds},
                  {"flow", flow_seconds},
                  {"assign", assign_seconds}};
  j["frames_per_second"] = frames_per_second;
  nlohmann::json roles_j = nlohmann::json::array();
  for (const auto& r : roles)
    roles_j.push_back({{"role", r.role},
                       {"present", r.present},
                       {"detected", r.detected},
                       {"coasted", r.coasted},
                       {"tracks", r.tracks},
                       {"reassignments", r.reassignments}});
  j["roles"] = roles_j;
  j["warnings"] = warnings;
  return j.dump(2);
}

}  // namespace quadmotion::video
