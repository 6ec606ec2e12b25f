// Motion, Track2D, marker sets and the file readers and writers (io.hpp). A Motion's
// positions and a Track2D's points are numpy views of the C++ buffers (no copy).
#include <filesystem>
#include <optional>

#include "common.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/io_formats.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/motion.hpp"

namespace quadmotion::python {

namespace {

void set_meta(MotionMeta& meta, const py::dict& kw) {
  for (auto [k, v] : kw) {
    const std::string key = py::str(k);
    const std::string val = py::str(v);
    if (key == "name")
      meta.name = val;
    else if (key == "subject")
      meta.subject = val;
    else if (key == "session")
      meta.session = val;
    else if (key == "label")
      meta.label = val;
    else if (key == "take")
      meta.take = val;
    else if (key == "source")
      meta.source = val;
    else
      throw InvalidArgument("unknown metadata field '" + key +
                            "' (expected name, subject, session, label, take or source)");
  }
}

template <class T>
py::object with_warnings(T&& value, io::Warnings warnings) {
  py::object o = py::cast(std::forward<T>(value));
  o.attr("warnings") = py::cast(warnings);
  return o;
}

io::UpAxis parse_up(const std::string& s) {
  if (s == "x" || s == "X") return io::UpAxis::kX;
  if (s == "y" || s == "Y") return io::UpAxis::kY;
  if (s == "z" || s == "Z") return io::UpAxis::kZ;
  throw InvalidArgument("up: expected x, y or z, found '" + s + "'");
}

}  // namespace

// Over 80 lines: the module's registrations, one per bound name, read as a table.
void bind_io(py::module_& m) {
  py::class_<MotionMeta>(m, "MotionMeta", "Descriptive metadata of one recording (all optional text).")
      .def(py::init<>())
      .def_readwrite("name", &MotionMeta::name)
      .def_readwrite("subject", &MotionMeta::subject)
      .def_readwrite("session", &MotionMeta::session)
      .def_readwrite("label", &MotionMeta::label)
      .def_readwrite("take", &MotionMeta::take)
      .def_readwrite("source", &MotionMeta::source)
      .def("__repr__", [](const MotionMeta& mm) {
        return "MotionMeta(name='" + mm.name + "', subject='" + mm.subject + "', session='" + mm.session +
               "', label='" + mm.label + "', take='" + mm.take + "')";
      });

  py::class_<Motion>(
      m, "Motion", py::dynamic_attr(),
      "Marker trajectories: positions (frames, markers, 3) float32 in mm, Z up, NaN = missing, "
      "at `fps` frames per second.")
      .def(py::init([](const py::object& positions, std::vector<std::string> markers, double fps,
                       const py::kwargs& meta) {
             auto a = float32_array(positions, "Motion(positions)", 3);
             if (a.shape(2) != 3)
               throw InvalidArgument("Motion(positions): expected shape (frames, markers, 3)");
             if (a.shape(1) != static_cast<py::ssize_t>(markers.size()))
               throw InvalidArgument("Motion: positions has " + std::to_string(a.shape(1)) +
                                     " markers, markers names " + std::to_string(markers.size()));
             Motion mo(a.shape(0), std::move(markers), fps);
             std::copy(a.data(), a.data() + a.size(), mo.xyz.begin());
             set_meta(mo.meta, meta);
             mo.validate();
             return mo;
           }),
           py::arg("positions"), py::arg("markers"), py::arg("fps"),
           "Copies `positions` (frames, markers, 3) float32 mm into a new Motion; keyword arguments set the "
           "metadata (name, subject, session, label, take, source).")
      .def_readwrite("fps", &Motion::fps, "frames per second")
      .def_readonly("markers", &Motion::markers, "marker names")
      .def_readonly("num_frames", &Motion::num_frames)
      .def_readwrite("meta", &Motion::meta)
      .def_property_readonly("num_markers", &Motion::num_markers)
      .def_property_readonly(
          "positions",
          [](py::object self) {
            auto& mo = self.cast<Motion&>();
            return view<float>(mo.xyz.data(), {mo.num_frames, mo.num_markers(), 3}, self, true);
          },
          "(frames, markers, 3) float32 view of the motion's buffer (mm, Z up, NaN = missing); writable, no "
          "copy.")
      .def("marker_index", &Motion::marker_index, py::arg("name"), "index of a marker by exact name, or -1")
      .def("missing_fraction", &Motion::missing_fraction)
      .def("duration", &Motion::duration, "seconds")
      .def("validate", &Motion::validate, "raises InvalidArgument when buffer, fps or names are inconsistent")
      .def("copy", [](const Motion& mo) { return Motion(mo); })
      .def("__len__", [](const Motion& mo) { return mo.num_frames; })
      .def("__repr__", [](const Motion& mo) {
        return "Motion('" + mo.meta.name + "', " + std::to_string(mo.num_frames) + " frames x " +
               std::to_string(mo.num_markers()) + " markers at " + std::to_string(mo.fps) + " Hz)";
      });

  py::class_<Track2D>(
      m, "Track2D", py::dynamic_attr(),
      "2D keypoint tracks: xy (frames, points, 2) float32, NaN = missing; likelihood (frames, "
      "points) or None; fps 0 when unknown.")
      .def(py::init([](const py::object& xy, std::vector<std::string> points, double fps,
                       const py::object& likelihood, const py::kwargs& meta) {
             auto a = float32_array(xy, "Track2D(xy)", 3);
             if (a.shape(2) != 2 || a.shape(1) != static_cast<py::ssize_t>(points.size()))
               throw InvalidArgument("Track2D(xy): expected shape (frames, " + std::to_string(points.size()) +
                                     ", 2)");
             Track2D t(a.shape(0), std::move(points), fps);
             std::copy(a.data(), a.data() + a.size(), t.xy.begin());
             if (!likelihood.is_none()) {
               auto l = float32_array(likelihood, "Track2D(likelihood)", 2);
               if (l.shape(0) != a.shape(0) || l.shape(1) != a.shape(1))
                 throw InvalidArgument("Track2D(likelihood): expected shape (frames, points)");
               t.likelihood.assign(l.data(), l.data() + l.size());
             }
             set_meta(t.meta, meta);
             t.validate();
             return t;
           }),
           py::arg("xy"), py::arg("points"), py::arg("fps") = 0.0, py::arg("likelihood") = py::none())
      .def_readwrite("fps", &Track2D::fps)
      .def_readonly("points", &Track2D::points)
      .def_readonly("num_frames", &Track2D::num_frames)
      .def_readwrite("frame_names", &Track2D::frame_names)
      .def_readwrite("meta", &Track2D::meta)
      .def_property_readonly("num_points", &Track2D::num_points)
      .def_property_readonly(
          "xy",
          [](py::object self) {
            auto& t = self.cast<Track2D&>();
            return view<float>(t.xy.data(), {t.num_frames, t.num_points(), 2}, self, true);
          },
          "(frames, points, 2) float32 view (pixels or image units; NaN = missing), no copy.")
      .def_property_readonly(
          "likelihood",
          [](py::object self) -> py::object {
            auto& t = self.cast<Track2D&>();
            if (t.likelihood.empty()) return py::none();
            return view<float>(t.likelihood.data(), {t.num_frames, t.num_points()}, self, true);
          },
          "(frames, points) float32 view, or None when the file has no likelihood.")
      .def("point_index", &Track2D::point_index, py::arg("name"))
      .def("missing_fraction", &Track2D::missing_fraction)
      .def("__len__", [](const Track2D& t) { return t.num_frames; })
      .def("__repr__", [](const Track2D& t) {
        return "Track2D(" + std::to_string(t.num_frames) + " frames x " + std::to_string(t.num_points()) +
               " points, fps " + std::to_string(t.fps) + ")";
      });

  py::class_<MarkerSet>(m, "MarkerSet", "Which marker plays which role (root, heading, head, hoof_lf, ...).")
      .def_readonly("name", &MarkerSet::name)
      .def_property_readonly("up", [](const MarkerSet& s) { return std::string(1, s.up); })
      .def_property_readonly(
          "markers",
          [](const MarkerSet& s) {
            std::vector<std::pair<std::string, std::string>> out;
            for (const auto& [n, r] : s.markers) out.emplace_back(n, role_name(r));
            return out;
          },
          "[(marker, role)], role '' for a marker without a feature role")
      .def_readonly("edges", &MarkerSet::edges)
      .def(
          "with_role", [](const MarkerSet& s, const std::string& r) { return s.with_role(parse_role(r)); },
          py::arg("role"))
      .def("to_json", &MarkerSet::to_json)
      .def_static("from_json", &MarkerSet::from_json, py::arg("text"), py::arg("source") = "<json>")
      .def_static(
          "load", [](const std::string& p) { return MarkerSet::load(p); }, py::arg("path"))
      .def("__repr__", [](const MarkerSet& s) { return "MarkerSet('" + s.name + "')"; });
  m.def("builtin_markerset_names", &builtin_markerset_names);
  m.def("resolve_markerset", &resolve_markerset, py::arg("name_or_path"),
        "a built-in marker set (horse-vhdc, horse14, dog-mann) or a JSON file");
  m.def("detect_markerset", &detect_markerset, py::arg("markers"),
        "the built-in marker set whose role markers all appear in `markers`, or None");

  m.def(
      "formats",
      [] {
        std::vector<std::string> out;
        for (const io::FormatSpec& s : io::formats()) out.push_back(std::string(s.name));
        return out;
      },
      "names of the file formats (as on the command line)");
  m.def(
      "detect_format", [](const std::string& p) { return io::format_name(io::detect_format(p)); },
      py::arg("path"), "format name detected from the extension and the first bytes");

  m.def(
      "read_motion",
      [](const std::string& path, const std::string& format, double fps, double unit_mm,
         const std::optional<std::string>& up) {
        io::ReadOptions o;
        o.format = io::parse_format(format);
        o.fps = fps;
        o.unit_mm = unit_mm;
        if (up) o.up = parse_up(*up);
        io::Warnings w;
        Motion mo;
        {
          py::gil_scoped_release release;
          mo = io::read_motion(path, o, &w);
        }
        return with_warnings(std::move(mo), std::move(w));
      },
      py::arg("path"), py::arg("format") = "auto", py::arg("fps") = 0.0, py::arg("unit_mm") = 0.0,
      py::arg("up") = py::none(),
      "Reads a 3D motion file (C3D, BVH, TRC, marker CSV, dog joint text) into mm, Z up. `fps` gives or "
      "overrides "
      "the frame rate, `unit_mm` the BVH/dog length unit, `up` the source's up axis ('x', 'y', 'z'). The "
      "result's "
      "`warnings` lists recoverable oddities.");
  m.def(
      "read_c3d_info",
      [](const std::string& path) {
        io::Warnings w;
        const io::C3dInfo i = io::read_c3d_info(path, &w);
        py::dict d;
        d["processor"] = i.processor;
        d["float_storage"] = i.float_storage;
        d["scale"] = i.scale;
        d["points"] = i.points;
        d["analog_per_frame"] = i.analog_per_frame;
        d["analog_channels"] = i.analog_channels;
        d["rate"] = i.rate;
        d["analog_rate"] = i.analog_rate;
        d["units"] = i.units;
        d["unit_mm"] = i.unit_mm;
        d["first_frame"] = i.first_frame;
        d["frames_declared"] = i.frames_declared;
        d["frames"] = i.frames;
        d["data_start"] = i.data_start;
        d["labels"] = i.labels;
        d["warnings"] = w;
        return d;
      },
      py::arg("path"), "Header and parameter facts of a C3D file as a dict (keys as io::C3dInfo).");
  m.def(
      "write_motion", [](const Motion& mo, const std::string& path) { io::write_motion(mo, path); },
      py::arg("motion"), py::arg("path"), GilRelease(),
      "Writes by extension: .c3d (Intel float), .trc, .csv.");
  m.def(
      "read_track2d",
      [](const std::string& path, const std::string& format, double likelihood_threshold, double fps) {
        io::Read2DOptions o;
        o.format = io::parse_format(format);
        o.likelihood_threshold = likelihood_threshold;
        o.fps = fps;
        io::Warnings w;
        Track2D t;
        {
          py::gil_scoped_release release;
          t = io::read_track2d(path, o, &w);
        }
        return with_warnings(std::move(t), std::move(w));
      },
      py::arg("path"), py::arg("format") = "auto", py::arg("likelihood_threshold") = 0.0,
      py::arg("fps") = 0.0,
      "Reads a DeepLabCut CSV (labelled or prediction layout) or a generic 2D CSV; predictions below "
      "`likelihood_threshold` become missing.");
  m.def(
      "write_dlc_csv", [](const Track2D& t, const std::string& path) { io::write_dlc_csv(t, path); },
      py::arg("track"), py::arg("path"), GilRelease(),
      "Writes a DeepLabCut prediction-layout CSV (scorer quadmotion).");
}

}  // namespace quadmotion::python
