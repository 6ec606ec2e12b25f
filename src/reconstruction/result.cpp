// reconstruct(): one Reconstructor over an input, and the result's errors and writers.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <vector>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/reconstruction/input2d.hpp"
#include "quadmotion/reconstruction/multiview_index.hpp"
#include "quadmotion/reconstruction/reconstructor.hpp"

namespace quadmotion::reconstruction {

namespace {

// Mean Euclidean distance (mm) over `markers` (indices into the pose) between a pose and the
// truth (truth_index maps pose markers to truth markers, -1 = not in the truth); NaN when no
// marker is present in both.
double pose_error(const float* pose, const float* truth, const std::vector<int>& truth_index,
                  const std::vector<int>& markers) {
  double sum = 0;
  int n = 0;
  for (int m : markers) {
    const int t = truth_index[static_cast<size_t>(m)];
    if (t < 0) continue;
    const float* a = pose + m * 3;
    const float* b = truth + t * 3;
    if (!std::isfinite(a[0]) || !std::isfinite(b[0]) || !std::isfinite(a[1]) || !std::isfinite(b[1]) ||
        !std::isfinite(a[2]) || !std::isfinite(b[2]))
      continue;
    sum += std::sqrt(double(a[0] - b[0]) * (a[0] - b[0]) + double(a[1] - b[1]) * (a[1] - b[1]) +
                     double(a[2] - b[2]) * (a[2] - b[2]));
    ++n;
  }
  return n > 0 ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

std::string fmt_num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

ReconstructionResult reconstruct(const MultiViewIndex& mv, const Input2D& input,
                                 const ReconstructionOptions& options, const index::RowRanges& excluded) {
  const IndexNeighbours source(mv.index());
  return reconstruct(mv.prior(), source, input, options, excluded);
}

// Over 80 lines: the input checks, the scale, the frames and the errors against the truth
// are one pass over the input.
ReconstructionResult reconstruct(const MultiViewPrior& mv, const NeighbourSource& source,
                                 const Input2D& input, const ReconstructionOptions& options,
                                 const index::RowRanges& excluded) {
  const auto t0 = std::chrono::steady_clock::now();
  if (input.points.size() != static_cast<size_t>(input.frames) * kDim2D)
    throw InvalidArgument("quadmotion: reconstruct: input " + input.source + " has " +
                          std::to_string(input.points.size()) + " values for " +
                          std::to_string(input.frames) + " frames of 10");
  if (!input.trunk.empty() && input.trunk.size() != static_cast<size_t>(input.frames) * kDimTrunk)
    throw InvalidArgument("quadmotion: reconstruct: input " + input.source + " has " +
                          std::to_string(input.trunk.size()) + " trunk values for " +
                          std::to_string(input.frames) + " frames of 4");
  ReconstructionOptions o = options;
  if (o.scale <= 0 && input.units == "mm") o.scale = 1.0;
  // Unknown scale: start from the shape-based estimate over the whole input (the first
  // frame's size ratio alone is 10-20% low for side views; docs/reconstruction.md).
  std::string ambiguity;
  if (o.scale <= 0 && o.scale_start <= 0) {
    try {
      const ScaleEstimate est =
          estimate_scale_candidates(mv, source, input, 3, excluded.empty() ? nullptr : &excluded);
      o.scale_start = est.scale;
      if (est.ambiguous()) ambiguity = scale_ambiguity_warning(input, est);
    } catch (const InvalidArgument&) {
      // No complete frame: the reconstructor falls back to the first frame's size ratio.
    }
  }
  Reconstructor rec(mv, source, o, excluded);
  ReconstructionResult result;
  result.markers = mv.poses().markers;
  result.fps = input.fps;
  result.warnings = input.warnings;
  if (!ambiguity.empty()) result.warnings.push_back(ambiguity);
  result.frames.reserve(static_cast<size_t>(input.frames));
  for (int64_t f = 0; f < input.frames; ++f) {
    const FrameReconstruction& fr = rec.push(input.frame(f), input.trunk_frame(f));
    result.frames.push_back(fr);
    if (!fr.valid && !fr.warning.empty()) {
      // The input's own warnings already name frames it dropped; add the reconstructor's.
      result.warnings.push_back(fr.warning);
    }
  }
  // Errors against the truth.
  const int nm = static_cast<int>(result.markers.size());
  if (!input.truth.empty() && !input.truth_markers.empty() &&
      input.truth.size() == static_cast<size_t>(input.frames) * input.truth_markers.size() * 3) {
    std::vector<int> truth_index(static_cast<size_t>(nm), -1);
    for (int m = 0; m < nm; ++m)
      for (size_t t = 0; t < input.truth_markers.size(); ++t)
        if (input.truth_markers[t] == result.markers[static_cast<size_t>(m)])
          truth_index[static_cast<size_t>(m)] = static_cast<int>(t);
    std::vector<int> all(static_cast<size_t>(nm));
    for (int m = 0; m < nm; ++m) all[static_cast<size_t>(m)] = m;
    const std::vector<int>& hh = mv.poses().head_hoof_markers;
    const int64_t tstride = static_cast<int64_t>(input.truth_markers.size()) * 3;
    double sums[3][2] = {{0, 0}, {0, 0}, {0, 0}};
    int64_t counts[3][2] = {{0, 0}, {0, 0}, {0, 0}};
    for (const FrameReconstruction& fr : result.frames) {
      if (!fr.valid) continue;
      const float* truth = input.truth.data() + fr.frame * tstride;
      const float* poses[3] = {fr.pose.data(), fr.nn_pose.data(), fr.mean_pose.data()};
      for (int m = 0; m < 3; ++m)
        for (int w = 0; w < 2; ++w) {
          const double e = pose_error(poses[m], truth, truth_index, w == 0 ? hh : all);
          if (std::isfinite(e)) {
            sums[m][w] += e;
            ++counts[m][w];
          }
        }
    }
    const char* methods[3] = {"full", "nn", "mean"};
    const char* which[2] = {"head+hooves", "all"};
    for (int m = 0; m < 3; ++m)
      for (int w = 0; w < 2; ++w)
        if (counts[m][w] > 0) result.errors[methods[m]][which[w]] = sums[m][w] / counts[m][w] / 10.0;  // cm
  }
  if (o.camera) place_in_world(result, *o.camera, 1.0, o.withers_height_mm);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

namespace {
// A frame's markers: the pose, or (placed in the world) turned by the heading about Z and
// moved to the root's world position; false when the frame has no such pose.
bool frame_markers(const FrameReconstruction& fr, bool world, size_t stride, float* out) {
  if (!fr.valid || fr.pose.size() != stride) return false;
  if (!world) {
    std::copy(fr.pose.begin(), fr.pose.end(), out);
    return true;
  }
  if (!std::isfinite(fr.heading) || !std::isfinite(fr.root_world[0])) return false;
  const double h = fr.heading * std::numbers::pi / 180, c = std::cos(h), s = std::sin(h);
  for (size_t m = 0; m < stride / 3; ++m) {
    const float* p = fr.pose.data() + m * 3;
    out[m * 3] = static_cast<float>(fr.root_world[0] + c * p[0] - s * p[1]);
    out[m * 3 + 1] = static_cast<float>(fr.root_world[1] + s * p[0] + c * p[1]);
    out[m * 3 + 2] = static_cast<float>(fr.root_world[2] + p[2]);
  }
  return true;
}
}  // namespace

Motion ReconstructionResult::to_motion() const {
  Motion m(static_cast<int64_t>(frames.size()), markers, fps > 0 ? fps : 30.0);
  m.meta.name = "reconstruction";
  const size_t stride = markers.size() * 3;
  for (size_t f = 0; f < frames.size(); ++f)
    frame_markers(frames[f], world, stride, m.xyz.data() + f * stride);
  return m;
}

void ReconstructionResult::write(const std::filesystem::path& path) const {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".c3d") {
    io::write_c3d(to_motion(), path);
    return;
  }
  if (ext == ".trc") {
    io::write_trc(to_motion(), path);
    return;
  }
  if (ext != ".csv")
    throw InvalidArgument("quadmotion: reconstruct: output " + path.string() +
                          ": expected .csv, .trc or .c3d, found " +
                          (ext.empty() ? std::string("no extension") : ext));
  // Written to a temporary file and renamed, so a failure leaves no half-written output.
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw Error("quadmotion: reconstruct: cannot write " + path.string());
    out << "frame,time";
    for (const std::string& m : markers) out << ',' << m << "_x," << m << "_y," << m << "_z";
    out << ",azimuth,elevation,scale,e_prior,e_control,e_smooth,points,neighbours,offset_x,offset_y,offset_"
           "z"
        << (world ? ",root_x,root_y,root_z,heading" : "") << "\n";
    const size_t stride = markers.size() * 3;
    std::vector<float> xyz(stride);
    for (const FrameReconstruction& fr : frames) {
      out << fr.frame << ',' << fmt_num(static_cast<double>(fr.frame) / fps);
      if (!frame_markers(fr, world, stride, xyz.data())) {
        // Invalid frames: empty cells (never NaN); the warning names the frame.
        for (size_t i = 0; i < markers.size() * 3 + 6; ++i) out << ',';
        out << ',' << fr.points << ',' << fr.neighbours << ",,," << (world ? ",,,," : "") << "\n";
        continue;
      }
      for (float v : xyz) out << ',' << (std::isfinite(v) ? fmt_num(v) : std::string());
      out << ',' << fmt_num(fr.view.azimuth) << ',' << fmt_num(fr.view.elevation) << ',' << fmt_num(fr.scale)
          << ',' << fmt_num(fr.e_prior) << ',' << fmt_num(fr.e_control) << ',' << fmt_num(fr.e_smooth) << ','
          << fr.points << ',' << fr.neighbours << ',' << fmt_num(fr.offset[0]) << ',' << fmt_num(fr.offset[1])
          << ',' << fmt_num(fr.offset[2]);
      if (world)
        out << ',' << fmt_num(fr.root_world[0]) << ',' << fmt_num(fr.root_world[1]) << ','
            << fmt_num(fr.root_world[2]) << ',' << fmt_num(fr.heading);
      out << '\n';
    }
    out.flush();
    if (!out) {
      out.close();
      std::filesystem::remove(tmp);
      throw Error("quadmotion: reconstruct: cannot write " + path.string());
    }
  }
  std::filesystem::rename(tmp, path);
}

std::optional<View> ReconstructionResult::mean_view() const {
  double sx = 0, sy = 0, el = 0;
  int64_t valid = 0;
  for (const FrameReconstruction& fr : frames) {
    if (!fr.valid) continue;
    ++valid;
    sx += std::cos(fr.view.azimuth * std::numbers::pi / 180);
    sy += std::sin(fr.view.azimuth * std::numbers::pi / 180);
    el += fr.view.elevation;
  }
  if (valid == 0) return std::nullopt;
  double az = std::atan2(sy, sx) * 180 / std::numbers::pi;
  if (az < 0) az += 360;
  return View{az, el / static_cast<double>(valid)};
}

std::array<double, 3> ReconstructionResult::mean_offset() const {
  std::array<double, 3> offset{};
  int64_t valid = 0;
  for (const FrameReconstruction& fr : frames) {
    if (!fr.valid) continue;
    ++valid;
    for (size_t a = 0; a < 3; ++a) offset[a] += fr.offset[a];
  }
  for (double& o : offset) o = valid > 0 ? o / static_cast<double>(valid) : 0.0;
  return offset;
}

ReconstructionResult::ViewConfidence ReconstructionResult::view_confidence() const {
  ViewConfidence c;
  double sq = 0, agree = 0, sx = 0, sy = 0;
  for (const FrameReconstruction& fr : frames) {
    if (!fr.valid) continue;
    ++c.frames;
    const double d = view_angle_deg(fr.frame_view, fr.view);
    sq += d * d;
    agree += d <= 30.0 ? 1 : 0;
    sx += std::cos(fr.frame_view.azimuth * std::numbers::pi / 180);
    sy += std::sin(fr.frame_view.azimuth * std::numbers::pi / 180);
  }
  if (c.frames == 0) return c;
  const double n = static_cast<double>(c.frames);
  c.spread_deg = std::sqrt(sq / n);
  c.agreeing = agree / n;
  // Circular standard deviation sqrt(-2 ln R), R the mean resultant length.
  const double R = std::min(1.0, std::hypot(sx, sy) / n);
  c.azimuth_sd_deg = R > 0 ? std::sqrt(std::max(0.0, -2.0 * std::log(R))) * 180 / std::numbers::pi : 180.0;
  c.stable = c.agreeing >= 0.6 && c.spread_deg <= 30.0;
  return c;
}

double ReconstructionResult::withers_height() const {
  std::vector<double> heights;
  for (const FrameReconstruction& fr : frames) {
    if (!fr.valid || fr.pose.size() < 3) continue;
    double low = std::numeric_limits<double>::infinity();
    for (size_t i = 2; i < fr.pose.size(); i += 3)
      if (std::isfinite(fr.pose[i])) low = std::min(low, static_cast<double>(fr.pose[i]));
    if (std::isfinite(low) && low < 0) heights.push_back(-low);
  }
  if (heights.empty()) return std::nan("");
  const auto mid = heights.begin() + static_cast<std::ptrdiff_t>(heights.size() / 2);
  std::nth_element(heights.begin(), mid, heights.end());
  return *mid;
}

GroundCheck ReconstructionResult::ground_check(bool depth_known) const {
  const std::optional<View> view = mean_view();
  if (!view) return GroundCheck{};
  std::vector<double> scales;
  for (const FrameReconstruction& fr : frames)
    if (fr.valid && std::isfinite(fr.scale) && fr.scale > 0) scales.push_back(fr.scale);
  double depth = std::nan("");
  if (depth_known && !scales.empty()) {
    const auto mid = scales.begin() + static_cast<std::ptrdiff_t>(scales.size() / 2);
    std::nth_element(scales.begin(), mid, scales.end());
    depth = *mid;
  }
  return check_camera_above_ground(*view, withers_height(), depth);
}

std::string ReconstructionResult::summary_json() const {
  nlohmann::json j;
  int64_t valid = 0;
  double scale = 0, ep = 0, ec = 0, es = 0;
  for (const FrameReconstruction& fr : frames) {
    if (!fr.valid) continue;
    ++valid;
    scale += fr.scale;
    ep += fr.e_prior;
    ec += fr.e_control;
    es += fr.e_smooth;
  }
  j["frames"] = frames.size();
  j["valid_frames"] = valid;
  j["fps"] = fps;
  j["seconds"] = seconds;
  j["frames_per_second"] = seconds > 0 ? static_cast<double>(frames.size()) / seconds : 0.0;
  j["markers"] = markers;
  if (const auto view = mean_view()) {
    j["mean_view"] = {{"azimuth", view->azimuth}, {"elevation", view->elevation}};
    j["mean_scale"] = scale / valid;
    j["mean_energy"] = {{"prior", ep / valid}, {"control", ec / valid}, {"smooth", es / valid}};
    j["offset_mm"] = mean_offset();
    const ViewConfidence vc = view_confidence();
    j["view_confidence"] = {{"frames", vc.frames},
                            {"spread_deg", vc.spread_deg},
                            {"agreeing", vc.agreeing},
                            {"azimuth_sd_deg", vc.azimuth_sd_deg},
                            {"stable", vc.stable}};
    if (world) {
      double sx = 0, sy = 0;
      for (const FrameReconstruction& fr : frames)
        if (fr.valid && std::isfinite(fr.heading)) {
          sx += std::cos(fr.heading * std::numbers::pi / 180);
          sy += std::sin(fr.heading * std::numbers::pi / 180);
        }
      double h = std::atan2(sy, sx) * 180 / std::numbers::pi;
      j["world"] = {{"mean_heading_deg", h < 0 ? h + 360 : h}};
    }
  } else {
    j["mean_view"] = nullptr;
  }
  j["errors_cm"] = errors;
  j["warnings"] = warnings;
  return j.dump(2);
}

}  // namespace quadmotion::reconstruction
