// Shared pieces of the video module that use OpenCV types (never installed or included by
// the public header: OpenCV is a private dependency).
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "quadmotion/video.hpp"

namespace quadmotion::video::detail {

// A non-owning cv::Mat view of a grey image.
inline cv::Mat as_mat(const GrayImage& image) {
  return cv::Mat(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.pixels.data()));
}
GrayImage to_gray_image(const cv::Mat& gray);

std::vector<Detection> detect(const cv::Mat& gray, const DetectOptions& options);

// Four-character code for a video path: `codec` itself when given (4 characters), else mp4v
// for .mp4/.m4v/.mov, MJPG otherwise. Throws InvalidArgument for a code of the wrong length.
int fourcc_for(const std::filesystem::path& path, const std::string& codec);

// Silences FFmpeg's own log lines (a broken file would print several), so that errors reach
// the user as the one line of our exception; OPENCV_FFMPEG_LOGLEVEL set by the user wins.
void quiet_ffmpeg();

// path with ".partial" before the extension: written first, renamed into place at the end.
std::filesystem::path partial_path(const std::filesystem::path& path);

}  // namespace quadmotion::video::detail
