// Video: rendering synthetic marker videos with ground truth and tracking markers in a video
// into role tracks (video.hpp).
#include <algorithm>
#include <cstdio>

#include "common.hpp"
#include "quadmotion/synth.hpp"
#include "quadmotion/video.hpp"

namespace quadmotion::python {

namespace {

std::vector<video::KeyFrame> keyframes_from(const py::object& obj) {
  if (obj.is_none()) return {};
  if (py::isinstance<py::str>(obj)) return video::read_keyframes(obj.cast<std::string>());
  // A list of {"frame", "role", "x", "y"} dicts: through the library's parser, so that the
  // checks and messages are the file's.
  const std::string text = py::module_::import("json").attr("dumps")(obj).cast<std::string>();
  return video::parse_keyframes(text, "<keyframes>");
}

py::list keyframes_list(const std::vector<video::KeyFrame>& keys) {
  py::list out;
  for (const auto& k : keys) {
    py::dict d;
    d["frame"] = k.frame, d["role"] = k.role, d["x"] = k.x, d["y"] = k.y;
    out.append(d);
  }
  return out;
}

}  // namespace

// Over 80 lines: the module's registrations, one per bound name, read as a table.
void bind_video(py::module_& m) {
  m.def(
      "render_synthetic_video",
      [](const std::string& path, const std::string& gait, int horse, int take, uint64_t seed, double seconds,
         int width, int height, double fps, const std::string& markerset, int64_t keyframe_every,
         double noise_sigma) {
        video::RenderOptions ro;
        ro.width = width, ro.height = height, ro.fps = fps, ro.seed = seed, ro.noise_sigma = noise_sigma;
        std::string error;
        if (!ro.IsValid(&error)) throw InvalidArgument("render: " + error);
        if (!(seconds > 0 && seconds <= 600)) throw InvalidArgument("render: seconds must be in (0, 600]");
        synth::SynthOptions so;
        so.seed = seed;
        so.markerset = markerset;
        so.horses = std::max(5, horse + 1);
        video::GroundTruth gt;
        {
          py::gil_scoped_release release;
          const Motion motion = synth::video_motion(so, horse, synth::parse_gait(gait), take, seconds, ro);
          gt = video::render_video(motion, ro, path);
        }
        py::dict d;
        d["video"] = path;
        d["frames"] = gt.frames, d["fps"] = gt.fps, d["width"] = gt.width, d["height"] = gt.height;
        d["visible_fraction"] = gt.visible_fraction();
        d["truth2d"] = gt.to_track(true);
        d["truth_roles"] = gt.to_role_track(true);
        d["truth3d"] = gt.to_motion();
        d["keyframes"] = keyframes_list(gt.first_keyframes(keyframe_every));
        const auto& c = gt.camera;
        py::dict cam;
        cam["fx"] = c.intrinsics.fx, cam["fy"] = c.intrinsics.fy, cam["cx"] = c.intrinsics.cx;
        cam["cy"] = c.intrinsics.cy, cam["R"] = c.R, cam["t"] = c.t;
        cam["withers_depth_mm"] = gt.mean_depth("root");
        d["camera"] = cam;
        return d;
      },
      py::arg("path"), py::arg("gait") = "walk", py::arg("horse") = 0, py::arg("take") = 1,
      py::arg("seed") = 1, py::arg("seconds") = 4.0, py::arg("width") = 640, py::arg("height") = 360,
      py::arg("fps") = 30.0, py::arg("markerset") = "horse-vhdc", py::arg("keyframe_every") = 0,
      py::arg("noise_sigma") = 3.0,
      "Renders a synthetic trial to a video file (as `quadmotion track --render`); returns the ground truth: "
      "truth2d / truth_roles (Track2D), truth3d (Motion), keyframes (list of dicts), camera (dict).");

  py::class_<video::TrackResult>(m, "TrackResult", "Role tracks of a video and the tracker's summary.")
      .def_readonly("roles", &video::TrackResult::roles,
                    "Track2D, one part per role with a key frame (pixels, y down)")
      .def_property_readonly(
          "summary", [](const video::TrackResult& r) { return json_loads(r.summary.to_json()); },
          "the summary dict (`quadmotion track --json`, keys in docs/video.md)")
      .def_readonly("num_tracks", &video::TrackResult::num_tracks)
      .def_property_readonly(
          "tracks_xy",
          [](py::object self) {
            auto& r = self.cast<video::TrackResult&>();
            const int64_t frames =
                r.num_tracks ? static_cast<int64_t>(r.tracks_xy.size()) / (r.num_tracks * 2) : 0;
            return view<float>(r.tracks_xy.data(), {frames, r.num_tracks, 2}, self);
          },
          "(frames, tracks, 2) every track (NaN outside its life)");

  m.def(
      "track_video",
      [](const std::string& path, const py::object& keyframes, const std::string& detector, int threshold,
         double min_area, double max_area, double min_circularity, double gate_px, int max_coast_frames,
         bool repairs) {
        video::TrackOptions o;
        o.detect.detector = video::parse_detector(detector);
        o.detect.threshold = threshold, o.detect.min_area = min_area, o.detect.max_area = max_area;
        o.detect.min_circularity = min_circularity;
        o.gate_px = gate_px;
        o.max_coast_frames = max_coast_frames;
        if (!repairs) o.stitch = o.repair_order = false;
        std::string error;
        if (!o.IsValid(&error)) throw InvalidArgument("track: " + error);
        const std::vector<video::KeyFrame> keys = keyframes_from(keyframes);
        py::gil_scoped_release release;
        return video::track_video(path, o, keys);
      },
      py::arg("path"), py::arg("keyframes") = py::none(), py::arg("detector") = "blob",
      py::arg("threshold") = 170, py::arg("min_area") = 4.0, py::arg("max_area") = 600.0,
      py::arg("min_circularity") = 0.2, py::arg("gate_px") = 0.0, py::arg("max_coast_frames") = 15,
      py::arg("repairs") = true,
      "Tracks the markers of a video (as `quadmotion track`); keyframes: a key-frame JSON path or a list of "
      "{'frame', 'role', 'x', 'y'} dicts.");
  m.def(
      "score_tracks",
      [](const Track2D& roles, const Track2D& truth_roles, double tolerance_px) {
        // Per role: the fraction of truth samples the output has within tolerance (the full
        // score needs the renderer's GroundTruth; this is the part a user can compute from files).
        py::dict d;
        for (int p = 0; p < truth_roles.num_points(); ++p) {
          const int q = roles.point_index(truth_roles.points[static_cast<size_t>(p)]);
          int64_t visible = 0, within = 0;
          for (int64_t f = 0; f < truth_roles.num_frames && f < roles.num_frames; ++f) {
            if (!truth_roles.present(f, p)) continue;
            ++visible;
            if (q < 0 || !roles.present(f, q)) continue;
            const float dx = roles.at(f, q)[0] - truth_roles.at(f, p)[0];
            const float dy = roles.at(f, q)[1] - truth_roles.at(f, p)[1];
            if (dx * dx + dy * dy <= tolerance_px * tolerance_px) ++within;
          }
          d[py::str(truth_roles.points[static_cast<size_t>(p)])] =
              visible ? static_cast<double>(within) / static_cast<double>(visible) : 0.0;
        }
        return d;
      },
      py::arg("roles"), py::arg("truth_roles"), py::arg("tolerance_px") = 2.0,
      "Per role: the fraction of visible truth samples tracked within tolerance_px.");
}

}  // namespace quadmotion::python
