// Marker detection (bright blobs, MSER) and the gated Hungarian assignment
// (include/quadmotion/video.hpp).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "internal.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/video.hpp"

namespace quadmotion::video {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Shape and sub-pixel centre of the region of `box` where in(x, y) holds: centre weighted by
// grey - base (intensity-weighted centroid), area, boundary pixel count (pixels with a
// 4-neighbour outside), circularity 4 pi A / P^2 (1 for a disc, clamped).
template <class In>
Detection measure(const cv::Mat& gray, const cv::Rect& box, float base, In in) {
  double sw = 0, sx = 0, sy = 0;
  int area = 0, boundary = 0, peak = 0;
  for (int y = box.y; y < box.y + box.height; ++y) {
    const uint8_t* row = gray.ptr<uint8_t>(y);
    for (int x = box.x; x < box.x + box.width; ++x) {
      if (!in(x, y)) continue;
      ++area;
      const double w = std::max(0.0, row[x] - static_cast<double>(base)) + 1e-3;
      sw += w, sx += w * x, sy += w * y;
      peak = std::max(peak, static_cast<int>(row[x]));
      if (x == 0 || y == 0 || x == gray.cols - 1 || y == gray.rows - 1 || !in(x - 1, y) || !in(x + 1, y) ||
          !in(x, y - 1) || !in(x, y + 1))
        ++boundary;
    }
  }
  Detection d;
  d.x = static_cast<float>(sx / sw), d.y = static_cast<float>(sy / sw);
  d.area = static_cast<float>(area);
  // Boundary pixels undercount the perimeter of a digital disc by about pi/4 * 4/pi; the +1
  // keeps single pixels finite.
  const double perimeter = boundary + 1.0;
  d.circularity = static_cast<float>(std::min(1.0, 4 * kPi * area / (perimeter * perimeter)));
  d.peak = static_cast<float>(peak);
  return d;
}

std::vector<Detection> detect_blobs(const cv::Mat& gray, const DetectOptions& o) {
  cv::Mat bin, labels, stats, centroids;
  cv::threshold(gray, bin, o.threshold, 255, cv::THRESH_BINARY);
  const int n = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
  std::vector<Detection> out;
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area < o.min_area || area > o.max_area) continue;
    const cv::Rect box(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP),
                       stats.at<int>(i, cv::CC_STAT_WIDTH), stats.at<int>(i, cv::CC_STAT_HEIGHT));
    const Detection d = measure(gray, box, static_cast<float>(o.threshold),
                                [&](int x, int y) { return labels.at<int>(y, x) == i; });
    if (d.circularity >= o.min_circularity) out.push_back(d);
  }
  return out;
}

std::vector<Detection> detect_mser(const cv::Mat& gray, const DetectOptions& o) {
  auto mser = cv::MSER::create(o.mser_delta, static_cast<int>(std::max(1.0, o.min_area)),
                               static_cast<int>(o.max_area));
  std::vector<std::vector<cv::Point>> regions;
  std::vector<cv::Rect> boxes;
  mser->detectRegions(gray, regions, boxes);
  std::vector<Detection> cand;
  cv::Mat mask(gray.size(), CV_8U, cv::Scalar(0));
  for (size_t r = 0; r < regions.size(); ++r) {
    const auto& pts = regions[r];
    int lo = 255, hi = 0;
    for (const auto& p : pts) {
      const int v = gray.at<uint8_t>(p);
      lo = std::min(lo, v), hi = std::max(hi, v);
    }
    // Bright markers only: MSER also returns dark regions (the body) and dim texture.
    if (hi < o.threshold || lo < o.threshold / 2) continue;
    for (const auto& p : pts) mask.at<uint8_t>(p) = 1;
    Detection d = measure(gray, boxes[r], static_cast<float>(lo),
                          [&](int x, int y) { return mask.at<uint8_t>(y, x) != 0; });
    for (const auto& p : pts) mask.at<uint8_t>(p) = 0;
    if (d.area < o.min_area || d.area > o.max_area || d.circularity < o.min_circularity) continue;
    cand.push_back(d);
  }
  // Nested regions of one marker: keep the largest of those with centres within 3 px.
  std::sort(cand.begin(), cand.end(), [](const Detection& a, const Detection& b) { return a.area > b.area; });
  std::vector<Detection> out;
  for (const auto& d : cand) {
    bool dup = false;
    for (const auto& e : out) dup = dup || std::hypot(d.x - e.x, d.y - e.y) < 3.0;
    if (!dup) out.push_back(d);
  }
  return out;
}

}  // namespace

std::string detector_name(Detector d) { return d == Detector::kMser ? "mser" : "blob"; }

Detector parse_detector(const std::string& name) {
  if (name == "blob") return Detector::kBlob;
  if (name == "mser") return Detector::kMser;
  throw InvalidArgument("unknown detector '" + name + "', expected blob or mser");
}

bool DetectOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (threshold < 1 || threshold > 254)
    return fail(fmt::format("detect: threshold must be 1-254, found {}", threshold));
  if (!(min_area >= 1) || !(max_area >= min_area))
    return fail(
        fmt::format("detect: need 1 <= min-area <= max-area, found {:g} and {:g}", min_area, max_area));
  if (!(min_circularity >= 0 && min_circularity <= 1))
    return fail(fmt::format("detect: min circularity must be in [0, 1], found {:g}", min_circularity));
  if (mser_delta < 1) return fail(fmt::format("detect: MSER delta must be >= 1, found {}", mser_delta));
  return true;
}

std::vector<Detection> detail::detect(const cv::Mat& gray, const DetectOptions& options) {
  return options.detector == Detector::kMser ? detect_mser(gray, options) : detect_blobs(gray, options);
}

std::vector<Detection> detect_markers(const GrayImage& image, const DetectOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument(error);
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != static_cast<size_t>(image.width) * image.height)
    throw InvalidArgument("detect_markers: the image buffer does not match its size");
  return detail::detect(detail::as_mat(image), options);
}

// Hungarian algorithm (Kuhn-Munkres with potentials, the e-maxx formulation) on the
// rows x (cols + rows) matrix [cost | gate on the diagonal]: each row takes a real column
// at its cost (forbidden above the gate) or its own dummy column at the gate.
std::vector<int> assign(std::span<const double> cost, int rows, int cols, double gate) {
  if (rows < 0 || cols < 0 || cost.size() != static_cast<size_t>(rows) * cols)
    throw InvalidArgument("assign: the cost matrix does not match its size");
  std::vector<int> result(rows, -1);
  if (rows == 0) return result;
  const int n = rows, m = cols + rows;
  const double kBig = 1e9 * (1 + std::abs(gate));
  auto a = [&](int i, int j) -> double {  // 1-based
    if (j <= cols) {
      const double c = cost[static_cast<size_t>(i - 1) * cols + (j - 1)];
      return (std::isfinite(c) && c <= gate) ? c : kBig;
    }
    return (j - cols == i) ? gate : kBig;
  };
  const double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0), v(m + 1, 0);
  std::vector<int> p(m + 1, 0), way(m + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(m + 1, kInf);
    std::vector<char> used(m + 1, 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = kInf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = a(i0, j) - u[i0] - v[j];
        if (cur < minv[j]) minv[j] = cur, way[j] = j0;
        if (minv[j] < delta) delta = minv[j], j1 = j;
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j])
          u[p[j]] += delta, v[j] -= delta;
        else
          minv[j] -= delta;
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0);
  }
  for (int j = 1; j <= cols; ++j)
    if (p[j] != 0 && a(p[j], j) < kBig) result[p[j] - 1] = j - 1;
  return result;
}

}  // namespace quadmotion::video
