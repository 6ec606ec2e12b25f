// The synthetic marker-video renderer (include/quadmotion/video.hpp, "Rendering").
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "internal.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/video.hpp"

namespace quadmotion::video {
namespace {

using Vec3 = std::array<double, 3>;
Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 lerp(const Vec3& a, const Vec3& b, double t) {
  return {a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t};
}

// A body part: a thick segment in the world (mm) with a grey level. `owners` are the markers
// sitting on it, which it never hides.
struct Part {
  Vec3 a, b;
  double radius_mm;
  int grey;
  std::vector<int> owners;
};

// Marker indices by role, from the built-in marker set the motion's names match.
struct Roles {
  int root = -1, heading = -1;
  std::vector<int> head, neck;
  std::array<int, 4> hooves{-1, -1, -1, -1};  // LF, RF, LH, RH
};

Roles find_roles(const Motion& motion, std::vector<std::string>* role_names) {
  auto set = detect_markerset(motion.markers);
  if (!set || (set->name != "horse-vhdc" && set->name != "horse14"))
    throw InvalidArgument("render: the motion's markers are not a horse-vhdc or horse14 marker set");
  Roles r;
  role_names->assign(motion.markers.size(), "");
  for (const auto& [name, role] : set->markers) {
    const int m = motion.marker_index(name);
    if (m < 0) continue;
    (*role_names)[m] = role_name(role);
    switch (role) {
      case Role::kRoot:
        r.root = m;
        break;
      case Role::kHeading:
        r.heading = m;
        break;
      case Role::kHead:
        r.head.push_back(m);
        break;
      case Role::kHoofLF:
        r.hooves[0] = m;
        break;
      case Role::kHoofRF:
        r.hooves[1] = m;
        break;
      case Role::kHoofLH:
        r.hooves[2] = m;
        break;
      case Role::kHoofRH:
        r.hooves[3] = m;
        break;
      default:
        r.neck.push_back(m);
        break;
    }
  }
  if (r.root < 0 || r.heading < 0 || r.head.empty() ||
      *std::min_element(r.hooves.begin(), r.hooves.end()) < 0)
    throw InvalidArgument("render: the motion lacks a role marker (head, withers, sacrum or a hoof)");
  // Neck markers from the withers toward the head (horse14 numbers them from the head).
  std::reverse(r.neck.begin(), r.neck.end());
  return r;
}

Vec3 pos(const Motion& m, int64_t f, int k) {
  const float* p = m.at(f, k);
  return {p[0], p[1], p[2]};
}

// The silhouette of one motion sample. `h` is the withers height of the trial (mm).
std::vector<Part> body_parts(const Motion& m, int64_t f, const Roles& r, double h, double floor_z) {
  std::vector<Part> parts;
  const Vec3 w = pos(m, f, r.root), s = pos(m, f, r.heading);
  Vec3 head{0, 0, 0};
  for (int k : r.head) head = add(head, pos(m, f, k));
  for (auto& c : head) c /= static_cast<double>(r.head.size());
  // Trunk: its top line runs through withers and sacrum, so the centre line is one radius lower.
  const double trunk_r = 0.21 * h;
  std::vector<int> trunk_owners = {r.root, r.heading};
  trunk_owners.insert(trunk_owners.end(), r.neck.begin(), r.neck.end());
  parts.push_back(
      {add(w, {0.02 * h, 0, -trunk_r}), add(s, {-0.04 * h, 0, -trunk_r * 0.95}), trunk_r, 38, trunk_owners});
  // Neck from its base (in front of and below the withers) through the neck markers to the head.
  std::vector<Vec3> chain = {add(w, {0.10 * h, 0, -0.13 * h})};
  for (int k : r.neck) chain.push_back(pos(m, f, k));
  chain.push_back(head);
  std::vector<int> neck_owners = r.head;
  neck_owners.insert(neck_owners.end(), r.neck.begin(), r.neck.end());
  neck_owners.push_back(r.root);
  for (size_t i = 0; i + 1 < chain.size(); ++i) {
    const double t = static_cast<double>(i) / static_cast<double>(chain.size() - 1);
    parts.push_back({chain[i], chain[i + 1], (0.11 - 0.05 * t) * h, 40, neck_owners});
  }
  // Head: from the forehead marker to the muzzle, down and forward.
  parts.push_back({head, add(head, {0.17 * h, 0, -0.17 * h}), 0.055 * h, 40, r.head});
  // Legs: top inside the trunk, a knee that flexes as the hoof lifts, the hoof.
  for (int leg = 0; leg < 4; ++leg) {
    const bool fore = leg < 2;
    const Vec3 hoof = pos(m, f, r.hooves[leg]);
    const Vec3 anchor = fore ? w : s;
    const Vec3 top = {anchor[0] + (fore ? 0.04 : -0.02) * h, hoof[1] * 0.8, anchor[2] - 0.33 * h};
    const double lift = std::clamp((hoof[2] - floor_z) / (0.12 * h), 0.0, 1.0);
    Vec3 knee = lerp(hoof, top, 0.45);
    knee[0] += (fore ? 0.10 : -0.08) * h * lift;
    const int grey = 30 + 6 * leg;
    parts.push_back({top, knee, 0.075 * h, grey, {r.hooves[leg]}});
    parts.push_back({knee, hoof, 0.04 * h, grey, {r.hooves[leg]}});
  }
  return parts;
}

double dist_to_segment(double px, double py, double ax, double ay, double bx, double by, double* t_out) {
  const double dx = bx - ax, dy = by - ay, len2 = dx * dx + dy * dy;
  double t = len2 > 0 ? ((px - ax) * dx + (py - ay) * dy) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  *t_out = t;
  const double qx = ax + t * dx - px, qy = ay + t * dy - py;
  return std::sqrt(qx * qx + qy * qy);
}

// Static background: large soft blotches (a wall) above the floor line, a striped belt below.
cv::Mat make_background(const RenderOptions& o, double floor_v) {
  cv::RNG rng(o.seed * 7919 + 17);
  cv::Mat small(std::max(2, o.height / 24), std::max(2, o.width / 24), CV_32F);
  rng.fill(small, cv::RNG::UNIFORM, 80, 150);
  cv::Mat bg;
  cv::resize(small, bg, cv::Size(o.width, o.height), 0, 0, cv::INTER_CUBIC);
  cv::Mat fine(o.height, o.width, CV_32F);
  rng.fill(fine, cv::RNG::NORMAL, 0, 6);
  cv::GaussianBlur(fine, fine, cv::Size(0, 0), 1.2);
  bg += fine;
  const int v0 = std::clamp(static_cast<int>(floor_v), 0, o.height);
  for (int y = v0; y < o.height; ++y) {
    float* row = bg.ptr<float>(y);
    const float stripe = ((y - v0) / std::max(2, o.height / 60)) % 2 ? 70.f : 85.f;
    for (int x = 0; x < o.width; ++x) row[x] = 0.5f * row[x] + 0.5f * stripe;
  }
  cv::min(bg, 155.0, bg);
  cv::max(bg, 50.0, bg);
  return bg;
}

// Adds an anti-aliased disc of radius r (pixels) at sub-pixel centre (cx, cy), grey `value`.
void draw_disc(cv::Mat& img, double cx, double cy, double r, float value) {
  const int x0 = std::max(0, static_cast<int>(std::floor(cx - r - 1))),
            x1 = std::min(img.cols - 1, static_cast<int>(std::ceil(cx + r + 1)));
  const int y0 = std::max(0, static_cast<int>(std::floor(cy - r - 1))),
            y1 = std::min(img.rows - 1, static_cast<int>(std::ceil(cy + r + 1)));
  for (int y = y0; y <= y1; ++y) {
    float* row = img.ptr<float>(y);
    for (int x = x0; x <= x1; ++x) {
      const double d = std::hypot(x - cx, y - cy);
      const double c = std::clamp(r + 0.5 - d, 0.0, 1.0);
      if (c > 0) row[x] = static_cast<float>(row[x] * (1 - c) + value * c);
    }
  }
}

GroundTruth render_impl(const Motion& motion, const RenderOptions& o,
                        const std::function<void(const cv::Mat&)>& sink, Progress* progress) {
  std::string error;
  if (!o.IsValid(&error)) throw InvalidArgument(error);
  if (std::abs(motion.fps - o.motion_fps()) > 1e-6 * o.motion_fps())
    throw InvalidArgument(fmt::format(
        "render: the motion must be sampled at {:g} Hz (fps x subframes / shutter), found {:g} Hz",
        o.motion_fps(), motion.fps));
  GroundTruth gt;
  const Roles roles = find_roles(motion, &gt.roles);
  const int M = motion.num_markers();
  const int step = o.step();
  const int64_t frames = motion.num_frames / step;
  if (frames < 1) throw InvalidArgument("render: the motion is shorter than one video frame");

  // Extent of the trial (mm) in the side view, and the floor height.
  double xmin = 1e300, xmax = -1e300, zmax = -1e300, floor_z = 1e300, wz = 0, xc = 0;
  int64_t wn = 0;
  for (int64_t f = 0; f < motion.num_frames; ++f)
    for (int k = 0; k < M; ++k) {
      if (!motion.present(f, k)) continue;
      const float* p = motion.at(f, k);
      xmin = std::min(xmin, double(p[0])), xmax = std::max(xmax, double(p[0]));
      zmax = std::max(zmax, double(p[2]));
      if (k == roles.root) wz += p[2], xc += p[0], ++wn;
      if (k == roles.hooves[0] || k == roles.hooves[1] || k == roles.hooves[2] || k == roles.hooves[3])
        floor_z = std::min(floor_z, double(p[2]));
    }
  if (wn == 0) throw InvalidArgument("render: the motion has no withers samples");
  const double h = wz / static_cast<double>(wn);
  xmin -= 0.15 * h, xmax += 0.2 * h;  // rump and muzzle beyond the markers
  zmax += 0.05 * h;
  const double zmin = 0.0;
  const double centre_x = 0.5 * (xmin + xmax), centre_z = 0.5 * (zmin + zmax);
  const double fx = o.focal_px > 0 ? o.focal_px : o.width;
  double distance = o.distance_mm;
  if (distance <= 0) {
    // Fit the extent into 85% of the image in both directions.
    const double dx = 0.5 * (xmax - xmin) * fx / (0.425 * o.width);
    const double dz = 0.5 * (zmax - zmin) * fx / (0.425 * o.height);
    distance = std::max(dx, dz);
  }
  const double cam_z = o.camera_height_mm > 0 ? o.camera_height_mm : centre_z;
  camera::Intrinsics K;
  K.fx = K.fy = fx;
  K.cx = 0.5 * (o.width - 1), K.cy = 0.5 * (o.height - 1);
  const double side = o.camera_left ? 1.0 : -1.0;
  gt.camera = camera::PinholeCamera::look_at(K, {centre_x, side * distance, cam_z}, {centre_x, 0, centre_z});
  gt.fps = o.fps, gt.frames = frames, gt.width = o.width, gt.height = o.height;
  gt.markers = motion.markers;
  gt.pixels.assign(frames * M * 2, kMissing);
  gt.visible.assign(frames * M, 0);
  gt.world.assign(frames * M * 3, kMissing);

  const double floor_v = gt.camera.project({centre_x, 0, floor_z})[1];
  const cv::Mat background = make_background(o, floor_v);
  cv::RNG noise_rng(o.seed * 104729 + 3);
  cv::Mat sub(o.height, o.width, CV_32F), acc(o.height, o.width, CV_32F), noise(o.height, o.width, CV_32F),
      out8;

  std::vector<double> mu(M), mv(M), mw(M * 3);
  std::vector<int> seen(M);
  for (int64_t fr = 0; fr < frames; ++fr) {
    acc.setTo(0);
    std::fill(mu.begin(), mu.end(), 0), std::fill(mv.begin(), mv.end(), 0),
        std::fill(mw.begin(), mw.end(), 0);
    std::fill(seen.begin(), seen.end(), 0);
    bool complete = true;
    for (int s = 0; s < o.subframes; ++s) {
      const int64_t f = fr * step + s;
      background.copyTo(sub);
      auto parts = body_parts(motion, f, roles, h, floor_z);
      // Painter's order: far parts first.
      std::sort(parts.begin(), parts.end(), [&](const Part& a, const Part& b) {
        return gt.camera.depth(lerp(a.a, a.b, 0.5)) > gt.camera.depth(lerp(b.a, b.b, 0.5));
      });
      struct Projected {
        double ax, ay, bx, by, ra, rb, da, db;
      };
      std::vector<Projected> proj;
      for (const Part& p : parts) {
        const auto pa = gt.camera.project(p.a), pb = gt.camera.project(p.b);
        const double da = gt.camera.depth(p.a), db = gt.camera.depth(p.b);
        proj.push_back({pa[0], pa[1], pb[0], pb[1], p.radius_mm * fx / da, p.radius_mm * fx / db, da, db});
        const double r = 0.5 * (proj.back().ra + proj.back().rb);
        constexpr int kShift = 4;  // sub-pixel line end points
        cv::line(sub, cv::Point(cvRound(pa[0] * 16), cvRound(pa[1] * 16)),
                 cv::Point(cvRound(pb[0] * 16), cvRound(pb[1] * 16)), cv::Scalar(p.grey),
                 std::max(1, static_cast<int>(std::lround(2 * r))), cv::LINE_AA, kShift);
      }
      for (int k = 0; k < M; ++k) {
        if (!motion.present(f, k)) {
          complete = false;
          continue;
        }
        const Vec3 X = pos(motion, f, k);
        const auto px = gt.camera.project(X);
        const double depth = gt.camera.depth(X);
        const double r = 0.5 * o.marker_diameter_mm * fx / depth;
        bool covered = px[0] < r || px[1] < r || px[0] > o.width - 1 - r || px[1] > o.height - 1 - r;
        for (size_t i = 0; i < parts.size() && !covered; ++i) {
          const auto& own = parts[i].owners;
          if (std::find(own.begin(), own.end(), k) != own.end()) continue;
          const Projected& q = proj[i];
          double t;
          const double d = dist_to_segment(px[0], px[1], q.ax, q.ay, q.bx, q.by, &t);
          const double pr = q.ra + (q.rb - q.ra) * t, pd = q.da + (q.db - q.da) * t;
          // Hidden when the marker's centre lies inside a nearer part's outline.
          if (d < pr && pd < depth) covered = true;
        }
        if (!covered) {
          draw_disc(sub, px[0], px[1], r, 250.f);
          ++seen[k];
        }
        mu[k] += px[0], mv[k] += px[1];
        for (int a = 0; a < 3; ++a) mw[k * 3 + a] += X[a];
      }
      acc += sub;
    }
    acc *= 1.0 / o.subframes;
    if (o.marker_blur_sigma > 0) cv::GaussianBlur(acc, acc, cv::Size(0, 0), o.marker_blur_sigma);
    if (o.noise_sigma > 0) {
      noise_rng.fill(noise, cv::RNG::NORMAL, 0, o.noise_sigma);
      acc += noise;
    }
    acc.convertTo(out8, CV_8U);
    for (int k = 0; k < M; ++k) {
      bool present = true;
      for (int s = 0; s < o.subframes; ++s) present = present && motion.present(fr * step + s, k);
      if (!present) continue;
      const int64_t i = fr * M + k;
      gt.pixels[i * 2] = static_cast<float>(mu[k] / o.subframes);
      gt.pixels[i * 2 + 1] = static_cast<float>(mv[k] / o.subframes);
      for (int a = 0; a < 3; ++a) gt.world[i * 3 + a] = static_cast<float>(mw[k * 3 + a] / o.subframes);
      gt.visible[i] = seen[k] == o.subframes ? 1 : 0;
    }
    (void)complete;
    sink(out8);
    if (progress) progress->update(fr + 1);
  }
  return gt;
}

}  // namespace

bool RenderOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (width < 32 || height < 32 || width > 7680 || height > 4320)
    return fail(fmt::format("render: image size must be 32x32 to 7680x4320, found {}x{}", width, height));
  if (!(fps > 0) || !std::isfinite(fps)) return fail(fmt::format("render: fps must be > 0, found {:g}", fps));
  if (subframes < 1 || subframes > 64)
    return fail(fmt::format("render: subframes must be 1-64, found {}", subframes));
  if (!(shutter > 0 && shutter <= 1))
    return fail(fmt::format("render: shutter must be in (0, 1], found {:g}", shutter));
  const double ratio = subframes / shutter;
  if (std::abs(ratio - std::round(ratio)) > 1e-9)
    return fail(fmt::format("render: subframes / shutter must be an integer, found {:g}", ratio));
  if (focal_px < 0 || distance_mm < 0 || !(marker_diameter_mm > 0) || noise_sigma < 0 ||
      marker_blur_sigma < 0)
    return fail(
        "render: focal_px, distance_mm, noise_sigma and marker_blur_sigma must be >= 0, marker_diameter_mm > "
        "0");
  if (codec != "auto" && codec.size() != 4)
    return fail("render: codec must be four characters (mp4v, MJPG, avc1) or auto, found '" + codec + "'");
  return true;
}

int RenderOptions::step() const { return static_cast<int>(std::lround(subframes / shutter)); }

int GroundTruth::role_marker(const std::string& role) const {
  for (size_t m = 0; m < roles.size(); ++m)
    if (roles[m] == role) return static_cast<int>(m);
  return -1;
}

double GroundTruth::visible_fraction() const {
  if (visible.empty()) return 0;
  return static_cast<double>(std::count(visible.begin(), visible.end(), 1)) /
         static_cast<double>(visible.size());
}

Track2D GroundTruth::to_track(bool visible_only) const {
  Track2D t(frames, markers, fps);
  const int M = static_cast<int>(markers.size());
  for (int64_t f = 0; f < frames; ++f)
    for (int m = 0; m < M; ++m)
      if (!visible_only || is_visible(f, m)) {
        t.at(f, m)[0] = pixel(f, m)[0];
        t.at(f, m)[1] = pixel(f, m)[1];
      }
  t.meta.name = "truth";
  return t;
}

Track2D GroundTruth::to_role_track(bool visible_only) const {
  std::vector<std::string> names;
  std::vector<int> idx;
  for (const char* r : kRoleNames) {
    const int m = role_marker(r);
    if (m >= 0) names.push_back(r), idx.push_back(m);
  }
  Track2D t(frames, names, fps);
  t.likelihood.assign(frames * names.size(), 0.f);
  for (int64_t f = 0; f < frames; ++f)
    for (size_t p = 0; p < idx.size(); ++p)
      if (!visible_only || is_visible(f, idx[p])) {
        t.at(f, static_cast<int>(p))[0] = pixel(f, idx[p])[0];
        t.at(f, static_cast<int>(p))[1] = pixel(f, idx[p])[1];
        t.likelihood[f * names.size() + p] = 1.f;
      }
  t.meta.name = "truth";
  return t;
}

Motion GroundTruth::to_motion() const {
  Motion m(frames, markers, fps);
  std::copy(world.begin(), world.end(), m.xyz.begin());
  m.meta.name = "truth";
  return m;
}

std::vector<KeyFrame> GroundTruth::keyframes(std::span<const int64_t> at) const {
  std::vector<KeyFrame> out;
  for (int64_t f : at) {
    if (f < 0 || f >= frames) continue;
    for (const char* r : kRoleNames) {
      const int m = role_marker(r);
      if (m < 0 || !is_visible(f, m)) continue;
      out.push_back({f, r, pixel(f, m)[0], pixel(f, m)[1]});
    }
  }
  return out;
}

double GroundTruth::mean_depth(const std::string& role) const {
  const int m = role_marker(role);
  if (m < 0 || frames <= 0) return std::numeric_limits<double>::quiet_NaN();
  double depth = 0;
  for (int64_t f = 0; f < frames; ++f) {
    const float* p = world.data() + (f * static_cast<int64_t>(markers.size()) + m) * 3;
    depth += camera.depth({p[0], p[1], p[2]});
  }
  return depth / static_cast<double>(frames);
}

std::vector<KeyFrame> GroundTruth::first_keyframes(int64_t every) const {
  std::vector<KeyFrame> out;
  for (const char* r : kRoleNames) {
    const int m = role_marker(r);
    for (int64_t f = 0; m >= 0 && f < frames; ++f)
      if (is_visible(f, m)) {
        out.push_back({f, r, pixel(f, m)[0], pixel(f, m)[1]});
        break;
      }
  }
  std::vector<int64_t> at;
  for (int64_t f = every; every > 0 && f < frames; f += every) at.push_back(f);
  const auto more = keyframes(at);
  out.insert(out.end(), more.begin(), more.end());
  return out;
}

int detail::fourcc_for(const std::filesystem::path& path, const std::string& codec) {
  std::string c = codec;
  if (c == "auto" || c.empty()) {
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
    c = (ext == ".mp4" || ext == ".m4v" || ext == ".mov") ? "mp4v" : "MJPG";
  }
  if (c.size() != 4) throw InvalidArgument("video codec must be four characters, found '" + c + "'");
  return cv::VideoWriter::fourcc(c[0], c[1], c[2], c[3]);
}

void detail::quiet_ffmpeg() { ::setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0); }

std::filesystem::path detail::partial_path(const std::filesystem::path& path) {
  auto p = path;
  p.replace_filename(path.stem().string() + ".partial" + path.extension().string());
  return p;
}

GrayImage detail::to_gray_image(const cv::Mat& gray) {
  GrayImage g;
  g.width = gray.cols, g.height = gray.rows;
  g.pixels.resize(static_cast<size_t>(g.width) * g.height);
  for (int y = 0; y < gray.rows; ++y)
    std::memcpy(g.pixels.data() + static_cast<size_t>(y) * g.width, gray.ptr(y), g.width);
  return g;
}

GroundTruth render_video(const Motion& motion, const RenderOptions& options,
                         const std::filesystem::path& path, Progress* progress) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument(error);
  const auto tmp = detail::partial_path(path);
  detail::quiet_ffmpeg();
  cv::VideoWriter writer;
  writer.open(tmp.string(), cv::CAP_FFMPEG, detail::fourcc_for(path, options.codec), options.fps,
              cv::Size(options.width, options.height), true);
  if (!writer.isOpened())
    throw Error(fmt::format("{}: cannot open a video writer (codec {}, FFmpeg back end)", path.string(),
                            options.codec));
  cv::Mat bgr;
  GroundTruth gt;
  try {
    gt = render_impl(
        motion, options,
        [&](const cv::Mat& gray) {
          cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);
          writer.write(bgr);
        },
        progress);
    writer.release();
  } catch (...) {
    writer.release();
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec)
    throw Error(
        fmt::format("{}: cannot move the rendered video into place: {}", path.string(), ec.message()));
  return gt;
}

GroundTruth render_frames(const Motion& motion, const RenderOptions& options,
                          std::vector<GrayImage>* frames) {
  frames->clear();
  return render_impl(
      motion, options, [&](const cv::Mat& gray) { frames->push_back(detail::to_gray_image(gray)); }, nullptr);
}

}  // namespace quadmotion::video
