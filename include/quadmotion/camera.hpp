// Cameras: pinhole intrinsics, a posed pinhole camera that projects world points (mm, Z up)
// to pixels, and calibration of a camera from 2D-3D correspondences (DLT, then non-linear
// refinement of intrinsics and pose by reprojection error). Used by reconstruction (to turn
// pixels into normalised image coordinates), by the video renderer (to make test videos
// with known cameras) and by `quadmotion calibrate` (the paper's section 4.3: intrinsics
// from a few frames with known 3D marker positions).
//
// Pixel convention (OpenCV's): u to the right, v down, (0, 0) the centre of the top-left
// pixel. Camera frame: x right, y down, z forward. World: mm, Z up (DESIGN.md).
#pragma once

#include <array>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace quadmotion::camera {

struct Intrinsics {
  double fx = 1000, fy = 1000;             // focal lengths, pixels
  double cx = 640, cy = 360;               // principal point, pixels
  double skew = 0;                         // usually 0
  bool IsValid(std::string* error) const;  // fx, fy > 0 and finite
  // Normalised image coordinates of pixel (u, v): x = (u - cx - skew*y) / fx, y = (v - cy) / fy
  // (y down, as the camera frame).
  std::array<double, 2> normalise(double u, double v) const;
};

// A pinhole camera: world point X (mm) -> camera frame Xc = R X + t -> pixel
// u = fx * xc/zc + skew * yc/zc + cx, v = fy * yc/zc + cy. R row-major, world -> camera.
struct PinholeCamera {
  Intrinsics intrinsics;
  std::array<double, 9> R{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::array<double, 3> t{0, 0, 0};

  // Camera at `eye` looking at `target`, with world `up` (default Z) pointing up in the image.
  static PinholeCamera look_at(const Intrinsics& intrinsics, const std::array<double, 3>& eye,
                               const std::array<double, 3>& target,
                               const std::array<double, 3>& up = {0, 0, 1});
  // Camera-frame depth of a world point (mm; > 0 in front of the camera).
  double depth(const std::array<double, 3>& world) const;
  // Pixel of a world point; NaN when the point is not in front of the camera.
  std::array<double, 2> project(const std::array<double, 3>& world) const;
  // Camera centre in world coordinates (-R^T t).
  std::array<double, 3> centre() const;
};

// A camera file (JSON, keys in docs/camera.md): a posed pinhole camera in the world frame
// (mm, Z up) and the image size it was calibrated for. `quadmotion calibrate -o` writes it;
// `reconstruct`, `recognize --input2d` and `track` read it with --camera-file.
struct CameraFile {
  PinholeCamera camera;
  int width = 0, height = 0;  // image size, pixels; 0 = not stated
  std::string to_json() const;
  // Throws FormatError naming `source` and the key for a malformed file: a missing or
  // non-numeric key, fx/fy not > 0, R not a rotation, a negative image size.
  static CameraFile from_json(const std::string& text, const std::string& source = "<json>");
  static CameraFile load(const std::filesystem::path& path);
  // Writes to_json() to `path` (through a temporary file beside it, so a failed write leaves
  // no partial file).
  void save(const std::filesystem::path& path) const;
};

// One synchronous 2D-3D correspondence.
struct Correspondence {
  std::array<double, 3> world;  // mm
  std::array<double, 2> pixel;
  std::string name;  // e.g. "frame 12, HoofLF" (for messages)
};

struct CalibrationOptions {
  bool refine = true;          // non-linear refinement after the DLT
  bool zero_skew = true;       // fix skew = 0 in the refinement
  bool square_pixels = false;  // fix fx = fy
  int max_iterations = 100;
  // Refuse a calibration whose focal length is this uncertain: the standard deviation of fx
  // (or fy) from the parameter covariance, relative to fx (0.05 = 5%). The covariance is
  // sigma^2 (J^T J)^-1 at the solution, J the Jacobian of the pixel residuals in fx, fy, cx,
  // cy, (skew,) rotation and t, sigma^2 = the sum of squared residuals / (2n - parameters).
  double max_focal_uncertainty = 0.05;
  bool IsValid(std::string* error) const;
};

// One standard deviation of each intrinsic from the parameter covariance (pixels).
struct IntrinsicsUncertainty {
  double fx = 0, fy = 0, cx = 0, cy = 0, skew = 0;
};

struct CalibrationResult {
  PinholeCamera camera;
  PinholeCamera dlt;  // the linear estimate before refinement
  int correspondences = 0;
  double rms_px = 0, max_px = 0;  // reprojection error of `camera`
  double dlt_rms_px = 0;
  std::vector<double> residuals_px;   // per correspondence
  IntrinsicsUncertainty uncertainty;  // of `camera`, pixels
  double sigma_px = 0;                // residual standard deviation per image coordinate
  // Reciprocal condition number of the normalised DLT system (its 11th singular value over
  // its first): near 0 means the points barely determine the projection matrix.
  double dlt_condition = 0;
  std::string to_json() const;  // keys documented in docs/camera.md
};

// Calibrates from at least 6 correspondences that are not all coplanar. Throws
// InvalidArgument with a clear message for fewer than 6, degenerate (coplanar/collinear)
// points, non-finite values, a camera that puts a point behind it (non-finite reprojection
// error), a rank-deficient parameter covariance, or a focal length uncertainty above
// options.max_focal_uncertainty.
CalibrationResult calibrate(std::span<const Correspondence> correspondences,
                            const CalibrationOptions& options = {});

// Which point names paired between a 2D and a 3D file (read_correspondences).
struct NameMatch {
  std::vector<std::string> matched;  // 2D name (3D name when it differs: "hooflf = Horse:HoofLF")
  std::vector<std::string> only_2d, only_3d;
};

// Correspondences from a 2D file (DeepLabCut or 2D CSV, read with io::read_track2d) and a 3D
// motion file (any io::read_motion format) recorded in sync: every frame and point name
// present in both (names compared after a "Subject:" prefix and case-insensitively), frames
// matched by index. `frames` optionally restricts the frames used (empty = all).
std::vector<Correspondence> read_correspondences(const std::filesystem::path& points2d,
                                                 const std::filesystem::path& points3d,
                                                 std::span<const int64_t> frames = {},
                                                 NameMatch* match = nullptr);

}  // namespace quadmotion::camera
