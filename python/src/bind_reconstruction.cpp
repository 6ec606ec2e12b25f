// Reconstruction from 2D and recognition from 2D (reconstruction.hpp): views, the multi-view
// 2D index, 2D input from a file, an array or a database trial, the Reconstructor's whole-
// sequence form, and the two evaluations returning their JSON as dicts.
#include <cmath>
#include <filesystem>
#include <memory>

#include "common.hpp"
#include "pyindex.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/eval/recognition2d.hpp"
#include "quadmotion/eval/reconstruction.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/reconstruction.hpp"

namespace quadmotion::python {

namespace {

namespace qf = quadmotion::features;
namespace qr = quadmotion::retrieval;
namespace rc = quadmotion::recognition;
namespace rs = quadmotion::reconstruction;
namespace qe = quadmotion::eval;

rs::MultiViewOptions multiview_options(const std::string& azimuths, const std::string& elevations, double fps,
                                       const std::string& markerset) {
  rs::MultiViewOptions o;
  o.grid = rs::ViewGrid::parse(azimuths, elevations);
  o.fps = fps;
  o.markerset = markerset;
  std::string error;
  if (!o.IsValid(&error)) throw InvalidArgument("multi-view index: " + error);
  return o;
}

// mm per input unit to use: the caller's, else the input's own hint (1 for mm input, 0 =
// estimate), as the CLI decides it.
double input_scale(const py::object& input, double scale) {
  if (scale > 0) return scale;
  if (py::hasattr(input, "known_scale")) return input.attr("known_scale").cast<double>();
  return input.cast<const rs::Input2D&>().units == "mm" ? 1.0 : 0.0;
}

// Excluded entries: the caller's (a list of ranges), else the input's own default
// (same-trial for input projected from a database trial).
index::RowRanges input_excluded(const py::object& input, const py::object& excluded) {
  if (!excluded.is_none()) return row_ranges(excluded);
  if (py::hasattr(input, "excluded")) return row_ranges(input.attr("excluded"));
  return {};
}

py::array pose_stack(const rs::ReconstructionResult& r, std::vector<float> rs::FrameReconstruction::*member) {
  const size_t dim = r.markers.size() * 3;
  std::vector<float> out(r.frames.size() * dim, kMissing);
  for (size_t f = 0; f < r.frames.size(); ++f) {
    const auto& v = r.frames[f].*member;
    if (v.size() == dim) std::copy(v.begin(), v.end(), out.begin() + f * dim);
  }
  return own(std::move(out),
             {static_cast<py::ssize_t>(r.frames.size()), static_cast<py::ssize_t>(r.markers.size()), 3});
}

// What MultiViewIndex and MultiViewPrior share: the two builds (the same arguments) and the
// pose data's properties.
template <class T>
void bind_pose_data(py::class_<T>& c, const char* build_doc, const char* motions_doc) {
  c.def_static(
       "build",
       [](const Database& db, const std::string& azimuths, const std::string& elevations, double fps,
          const std::string& markerset) {
         auto o = multiview_options(azimuths, elevations, fps, markerset);
         py::gil_scoped_release release;
         return T::build(db, o);
       },
       py::arg("db"), py::arg("azimuths") = "0:10:350", py::arg("elevations") = "0:10:90",
       py::arg("fps") = 30.0, py::arg("markerset") = "", build_doc)
      .def_static(
          "build_from_motions",
          [](const std::vector<Motion>& motions, const std::string& markerset, const std::string& azimuths,
             const std::string& elevations, double fps) {
            auto o = multiview_options(azimuths, elevations, fps, "");
            const MarkerSet ms = resolve_markerset(markerset);
            py::gil_scoped_release release;
            return T::build(std::span<const Motion>(motions), ms, o);
          },
          py::arg("motions"), py::arg("markerset"), py::arg("azimuths") = "0:10:350",
          py::arg("elevations") = "0:10:90", py::arg("fps") = 30.0, motions_doc)
      .def_property_readonly("grid", &T::grid)
      .def_property_readonly("fps", [](const T& p) { return p.options().fps; })
      .def_property_readonly("size", &T::size, "number of entries (frames x views)")
      .def_property_readonly(
          "frames", [](const T& p) { return p.poses().points.rows(); }, "database frames (pose rows)")
      .def_property_readonly("markers", [](const T& p) { return p.poses().markers; })
      .def_property_readonly("markerset", [](const T& p) { return p.poses().markerset; })
      .def_property_readonly(
          "points", [](const T& p) -> const qf::FeatureDatabase& { return p.poses().points; },
          py::return_value_policy::reference_internal,
          "the database frames' five normalised points (pos features)");
}

// The keyword options of reconstruct() / reconstruct_from() (negative weights = the
// library's defaults), checked.
rs::ReconstructionOptions reconstruction_options(const py::object& input, int k, double alpha, double beta,
                                                 double gamma, double scale, bool refine_view,
                                                 bool distinct_frames, bool static_camera, bool trunk_points,
                                                 double placement_sigma) {
  rs::ReconstructionOptions ro;
  ro.k = k;
  if (alpha >= 0) ro.alpha = alpha;
  if (beta >= 0) ro.beta = beta;
  if (gamma >= 0) ro.gamma = gamma;
  if (placement_sigma >= 0) ro.placement_sigma = placement_sigma;
  ro.refine_view = refine_view;
  ro.distinct_frames = distinct_frames;
  ro.static_camera = static_camera;
  ro.trunk_points = trunk_points;
  ro.scale = input_scale(input, scale);
  std::string error;
  if (!ro.IsValid(&error)) throw InvalidArgument("reconstruct: " + error);
  return ro;
}

// A NeighbourSource written in Python: its knn_batch(queries (n, 10) float32, k, excluded
// [(first, last), ...] or None) returns (rows (n, k') int64, distances (n, k') float32), rows
// -1 for padding (as the sharded indexes give them). Called with the GIL taken back, from
// the thread that runs the reconstruction.
class PyNeighbourSource : public rs::NeighbourSource {
 public:
  std::vector<std::vector<index::Neighbour>> knn_batch(const float* queries, int64_t n, int k,
                                                       const index::RowRanges* excluded) const override {
    py::gil_scoped_acquire gil;
    py::function f = py::get_override(static_cast<const rs::NeighbourSource*>(this), "knn_batch");
    if (!f)
      throw InvalidArgument("NeighbourSource: the subclass does not define knn_batch(queries, k, excluded)");
    py::array_t<float> q({static_cast<py::ssize_t>(n), static_cast<py::ssize_t>(rs::kDim2D)});
    std::copy(queries, queries + n * rs::kDim2D, q.mutable_data());
    py::object ex = py::none();
    if (excluded && !excluded->empty()) {
      py::list l;
      for (const auto& [a, b] : excluded->ranges) l.append(py::make_tuple(a, b));
      ex = l;
    }
    const py::tuple res = f(q, k, ex).cast<py::tuple>();
    if (res.size() != 2) throw InvalidArgument("NeighbourSource.knn_batch: expected (rows, distances)");
    const auto rows = res[0].cast<py::array_t<int64_t, py::array::c_style | py::array::forcecast>>();
    const auto dist = res[1].cast<py::array_t<float, py::array::c_style | py::array::forcecast>>();
    if (rows.ndim() != 2 || dist.ndim() != 2 || rows.shape(0) != n || dist.shape(0) != n ||
        rows.shape(1) != dist.shape(1) || rows.shape(1) > k)
      throw InvalidArgument("NeighbourSource.knn_batch: expected two (" + std::to_string(n) +
                            ", <= " + std::to_string(k) + ") arrays");
    std::vector<std::vector<index::Neighbour>> out(static_cast<size_t>(n));
    const py::ssize_t kk = rows.shape(1);
    for (py::ssize_t i = 0; i < n; ++i)
      for (py::ssize_t j = 0; j < kk; ++j)
        if (rows.at(i, j) >= 0) out[static_cast<size_t>(i)].push_back({rows.at(i, j), dist.at(i, j)});
    return out;
  }
};

}  // namespace

// Over 80 lines: the module's registrations, one per bound name, read as a table.
void bind_reconstruction(py::module_& m) {
  py::class_<rs::View>(m, "View",
                       "An orthographic view: azimuth and elevation in degrees (90, 0 = the left side).")
      .def(py::init([](double a, double e) {
             return rs::View{a, e};
           }),
           py::arg("azimuth") = 0.0, py::arg("elevation") = 0.0)
      .def_readwrite("azimuth", &rs::View::azimuth)
      .def_readwrite("elevation", &rs::View::elevation)
      .def("__repr__", [](const rs::View& v) {
        return "View(azimuth=" + std::to_string(v.azimuth) + ", elevation=" + std::to_string(v.elevation) +
               ")";
      });
  py::class_<rs::ViewGrid>(m, "ViewGrid", "Every azimuth x every elevation (azimuth-major view index).")
      .def(py::init([](const std::string& a, const std::string& e) { return rs::ViewGrid::parse(a, e); }),
           py::arg("azimuths") = "0:10:350", py::arg("elevations") = "0:10:90",
           "from 'first:step:last', a single value or a comma list per axis")
      .def_readonly("azimuths", &rs::ViewGrid::azimuths)
      .def_readonly("elevations", &rs::ViewGrid::elevations)
      .def("view", &rs::ViewGrid::view, py::arg("index"))
      .def("__len__", &rs::ViewGrid::size);
  m.def(
      "project_f2d10",
      [](const py::object& points15, const rs::View& v) {
        auto a = float32_array(points15, "project_f2d10(points)");
        if (a.size() % 15 != 0) throw InvalidArgument("project_f2d10: expected (frames, 5, 3) points");
        const py::ssize_t n = a.size() / 15;
        std::vector<float> out(static_cast<size_t>(n) * rs::kDim2D);
        for (py::ssize_t i = 0; i < n; ++i)
          rs::project_f2d10(a.data() + i * 15, v, out.data() + i * rs::kDim2D);
        return own(std::move(out), {n, rs::kDim2D});
      },
      py::arg("points"), py::arg("view"),
      "F_2D10 (frames, 10) of normalised five points (frames, 5, 3) at a view");

  py::class_<rs::MultiViewPrior> prior_class(
      m, "MultiViewPrior",
      "What reconstruction needs of a multi-view index besides its kNN: the frames' normalised 3D poses, "
      "their five points, the view grid and the rate, without the entries (entry rows map to pose rows "
      "and views by the index's layout). The client's part of a sharded index.");
  bind_pose_data(
      prior_class,
      "The prior of MultiViewIndex.build(db, ...) with the same arguments (same rows), without the "
      "entries.",
      "The prior of MultiViewIndex.build_from_motions with the same arguments.");
  prior_class
      .def("memory_bytes", &rs::MultiViewPrior::memory_bytes, "bytes of the poses, five points and row maps")
      .def(
          "entry_map",
          [](const rs::MultiViewPrior& p) {
            py::gil_scoped_release release;
            return p.entry_map();
          },
          "the entries' RowMap as MultiViewIndex.entries has it (8 B per entry; for recognize_2d_from)")
      .def(
          "entry",
          [](const rs::MultiViewPrior& p, int64_t row) {
            if (row < 0 || row >= p.size()) throw InvalidArgument("entry: row out of range");
            auto e = p.entry(row);
            return own(std::vector<float>(e.begin(), e.end()), {rs::kDim2D});
          },
          py::arg("row"), "the F_2D10 of an entry row (computed: the index's value, bit for bit)")
      .def(
          "pose_row",
          [](const rs::MultiViewPrior& p, int64_t entry) {
            if (entry < 0 || entry >= p.size()) throw InvalidArgument("pose_row: entry out of range");
            return p.pose_row(entry);
          },
          py::arg("entry"))
      .def(
          "view_of",
          [](const rs::MultiViewPrior& p, int64_t entry) {
            if (entry < 0 || entry >= p.size()) throw InvalidArgument("view_of: entry out of range");
            return p.view_of(entry);
          },
          py::arg("entry"));

  py::class_<rs::NeighbourSource, PyNeighbourSource, std::shared_ptr<rs::NeighbourSource>>(
      m, "NeighbourSource",
      "Base class for a source of multi-view neighbours outside this process (reconstruct_from): a "
      "subclass defines knn_batch(queries (n, 10) float32, k, excluded [(first, last), ...] or None) "
      "returning (rows (n, k') int64 global entry rows, -1 = padding, distances (n, k') float32), each "
      "row sorted by (distance, row) as KnnIndex.knn_batch gives them.")
      .def(py::init<>())
      .def(
          "knn_batch",
          [](const rs::NeighbourSource&, const py::object&, int, const py::object&) -> py::tuple {
            throw InvalidArgument(
                "NeighbourSource: the subclass does not define knn_batch(queries, k, excluded)");
          },
          py::arg("queries"), py::arg("k"), py::arg("excluded"),
          "Defined by a subclass: (rows (n, k') int64, distances (n, k') float32) of the queries (n, 10).");

  py::class_<rs::MultiViewIndex> index_class(
      m, "MultiViewIndex",
      "Every database frame at every view of a grid as one 10-D entry (F_2D10) in one "
      "kNN index, with the frames' full normalised 3D poses; entries are trial-major.");
  bind_pose_data(index_class, "Builds over every trial of a Database (as `quadmotion reconstruct`).",
                 "Builds over in-memory motions (trial ids 1..n).");
  index_class
      .def_property_readonly(
          "entries", &rs::MultiViewIndex::entries, py::return_value_policy::reference_internal,
          "the entries' RowMap (one pseudo-trial per (trial, view)); the values are in the index")
      .def("memory_bytes", &rs::MultiViewIndex::memory_bytes)
      .def_property_readonly("build_seconds", &rs::MultiViewIndex::build_seconds)
      .def_property_readonly("prior", &rs::MultiViewIndex::prior, py::return_value_policy::reference_internal,
                             "the poses, grid and rate without the entries (a MultiViewPrior, no copy)")
      .def(
          "entry",
          [](const rs::MultiViewIndex& mv, int64_t row) {
            auto e = mv.entry(row);
            return own(std::vector<float>(e.begin(), e.end()), {rs::kDim2D});
          },
          py::arg("row"))
      .def("pose_row", &rs::MultiViewIndex::pose_row, py::arg("entry"))
      .def("view_of", &rs::MultiViewIndex::view_of, py::arg("entry"))
      .def(
          "pose",
          [](py::object self, int64_t row) {
            const auto& mv = self.cast<const rs::MultiViewIndex&>();
            if (row < 0 || row >= mv.poses().points.rows()) throw InvalidArgument("pose: row out of range");
            return view<float>(mv.poses().pose(row), {mv.poses().num_markers(), 3}, self);
          },
          py::arg("row"), "the normalised 3D pose (markers, 3) of a pose row, no copy")
      .def(
          "knn",
          [](const rs::MultiViewIndex& mv, const py::object& query, int k, const py::object& excluded) {
            auto q = float32_array(query, "MultiViewIndex.knn(query)", 1);
            if (q.shape(0) != rs::kDim2D)
              throw InvalidArgument("MultiViewIndex.knn: expected 10 values (F_2D10)");
            const index::RowRanges ex = row_ranges(excluded);
            std::vector<index::Neighbour> out;
            {
              py::gil_scoped_release release;
              mv.index().knn(q.data(), k, out, ex.empty() ? nullptr : &ex);
            }
            return neighbour_arrays(std::move(out));
          },
          py::arg("query"), py::arg("k"), py::arg("excluded") = py::none(),
          "The k nearest entries of one F_2D10 vector: (entry rows int64, distances float32).")
      .def(
          "knn_batch",
          [](const rs::MultiViewIndex& mv, const py::object& queries, int k, const py::object& excluded) {
            auto q = float32_array(queries, "MultiViewIndex.knn_batch(queries)", 2);
            if (q.shape(1) != rs::kDim2D)
              throw InvalidArgument("MultiViewIndex.knn_batch: expected (n, 10) queries");
            const index::RowRanges ex = row_ranges(excluded);
            std::vector<std::vector<index::Neighbour>> res;
            {
              py::gil_scoped_release release;
              res = mv.index().knn_batch(q.data(), q.shape(0), k, ex.empty() ? nullptr : &ex);
            }
            return batch_arrays(res);
          },
          py::arg("queries"), py::arg("k"), py::arg("excluded") = py::none())
      .def(
          "excluded_rows",
          [](const rs::MultiViewIndex& mv, const std::string& exclude, const std::string& trial,
             const std::string& session, const std::string& subject) {
            qr::QueryIdentity who{-1, session, subject};
            if (!trial.empty()) {
              const int ti = mv.poses().points.find_trial(trial);
              if (ti < 0) throw InvalidArgument("excluded_rows: '" + trial + "' is not a trial of the index");
              who = qr::identity_of(mv.poses().points, ti);
            }
            return qr::excluded_rows(mv.entries(), qr::parse_exclude(exclude), who);
          },
          py::arg("exclude"), py::arg("trial") = "", py::arg("session") = "", py::arg("subject") = "",
          "Entry rows a query from `trial` (name or id) or from an outside recording may not find.");

  py::class_<rs::Input2D>(
      m, "Input2D", py::dynamic_attr(),
      "2D input: the five points (head, LF, RF, LH, RH) per frame, x right, y up; optional "
      "trunk points (root, heading); units 'mm' or 'normalised'.")
      .def(py::init([](const py::object& points, double fps, const py::object& trunk,
                       const std::string& units, const std::string& source) {
             auto a = float32_array(points, "Input2D(points)");
             if (a.ndim() != 3 || a.shape(1) != 5 || a.shape(2) != 2)
               throw InvalidArgument("Input2D(points): expected shape (frames, 5, 2)");
             rs::Input2D in;
             in.frames = a.shape(0);
             in.points.assign(a.data(), a.data() + a.size());
             in.fps = fps;
             in.units = units;
             in.source = source;
             if (units != "mm" && units != "normalised")
               throw InvalidArgument("Input2D: units must be 'mm' or 'normalised', found '" + units + "'");
             if (!trunk.is_none()) {
               auto t = float32_array(trunk, "Input2D(trunk)");
               if (t.ndim() != 3 || t.shape(0) != a.shape(0) || t.shape(1) != 2 || t.shape(2) != 2)
                 throw InvalidArgument("Input2D(trunk): expected shape (frames, 2, 2)");
               in.trunk.assign(t.data(), t.data() + t.size());
             }
             return in;
           }),
           py::arg("points"), py::arg("fps"), py::arg("trunk") = py::none(), py::arg("units") = "mm",
           py::arg("source") = "<array>")
      .def_readonly("source", &rs::Input2D::source)
      .def_readonly("fps", &rs::Input2D::fps)
      .def_readonly("frames", &rs::Input2D::frames)
      .def_readonly("units", &rs::Input2D::units)
      .def_readonly("warnings", &rs::Input2D::warnings)
      .def_readonly("truth_markers", &rs::Input2D::truth_markers)
      .def_readonly("true_view", &rs::Input2D::true_view)
      .def_property_readonly(
          "points",
          [](py::object self) {
            auto& in = self.cast<rs::Input2D&>();
            return view<float>(in.points.data(), {in.frames, 5, 2}, self);
          },
          "(frames, 5, 2) float32 view")
      .def_property_readonly(
          "trunk",
          [](py::object self) -> py::object {
            auto& in = self.cast<rs::Input2D&>();
            if (in.trunk.empty()) return py::none();
            return view<float>(in.trunk.data(), {in.frames, 2, 2}, self);
          },
          "(frames, 2, 2) float32 view or None")
      .def_property_readonly(
          "truth",
          [](py::object self) -> py::object {
            auto& in = self.cast<rs::Input2D&>();
            if (in.truth.empty()) return py::none();
            return view<float>(in.truth.data(),
                               {in.frames, static_cast<py::ssize_t>(in.truth_markers.size()), 3}, self);
          },
          "(frames, markers, 3) true normalised pose (synthetic input) or None")
      .def("__len__", [](const rs::Input2D& in) { return in.frames; });

  m.def(
      "input_from_trial",
      [](const rs::MultiViewIndex& mv, const Database& db, const std::string& trial, double azimuth,
         double elevation, double noise_mm, double drop_rate, uint64_t seed) {
        const auto& pts = mv.poses().points;
        const int ti = pts.find_trial(trial);
        if (ti < 0) throw InvalidArgument("input_from_trial: '" + trial + "' is not a trial of the database");
        const auto& t = pts.trials[static_cast<size_t>(ti)];
        Motion motion = db.load(t.id);
        motion.meta.name = t.name;
        rs::SyntheticInputOptions so;
        so.view = {azimuth, elevation};
        so.fps = mv.options().fps;
        so.noise_mm = noise_mm;
        so.drop_rate = drop_rate;
        so.seed = seed;
        std::string error;
        if (!so.IsValid(&error)) throw InvalidArgument("input_from_trial: " + error);
        py::object in = py::cast(rs::synthetic_input(motion, mv.poses().markerset, so));
        in.attr("known_scale") = 1.0;
        in.attr("excluded") =
            qr::excluded_rows(mv.entries(), qr::Exclude::kSameTrial, qr::identity_of(pts, ti)).ranges;
        return in;
      },
      py::arg("mv"), py::arg("db"), py::arg("trial"), py::arg("azimuth") = 90.0, py::arg("elevation") = 0.0,
      py::arg("noise_mm") = 0.0, py::arg("drop_rate") = 0.0, py::arg("seed") = 1,
      "A database trial projected at a view (as `--from-trial`); its `excluded` entries (the trial itself) "
      "are used "
      "by reconstruct() and recognize_2d() unless they are given others.");
  m.def(
      "input_from_file",
      [](const std::string& path, const std::string& map, const std::string& camera, double fx, double fy,
         double cx, double cy, double pixels_per_mm, double likelihood) {
        if (!std::filesystem::exists(path))
          throw InvalidArgument("input_from_file: '" + path + "' does not exist");
        io::Read2DOptions ro;
        ro.likelihood_threshold = likelihood;
        io::Warnings warnings;
        Track2D track = io::read_track2d(path, ro, &warnings);
        if (track.meta.source.empty()) track.meta.source = path;
        rs::KeypointMap km;
        if (!map.empty()) {
          km = rs::resolve_keypoint_map(map);
        } else {
          km = rs::resolve_keypoint_map("roles");
          bool any = false;
          for (const auto& kp : km.keypoints) any = any || track.point_index(kp.first) >= 0;
          if (!any) km = rs::resolve_keypoint_map("horse-dlc");
        }
        rs::CameraModel cam;
        double scale = 1.0;
        if (camera == "pinhole") {
          cam.kind = rs::CameraModel::Kind::kPinhole;
          cam.intrinsics.fx = fx, cam.intrinsics.fy = fy, cam.intrinsics.cx = cx, cam.intrinsics.cy = cy;
          scale = 0;
        } else if (camera == "ortho") {
          cam.pixels_per_mm = pixels_per_mm > 0 ? pixels_per_mm : 1.0;
          scale = pixels_per_mm > 0 ? 1.0 : 0.0;
        } else {
          throw InvalidArgument("input_from_file: camera: expected ortho or pinhole, found '" + camera + "'");
        }
        rs::Input2D in = rs::input_from_track(track, km, cam);
        for (const auto& w : warnings) in.warnings.insert(in.warnings.begin(), w);
        if (scale == 0) in.units = "normalised";
        py::object o = py::cast(std::move(in));
        o.attr("known_scale") = scale;
        o.attr("session") = track.meta.session;
        o.attr("subject") = track.meta.subject;
        return o;
      },
      py::arg("path"), py::arg("map") = "", py::arg("camera") = "ortho", py::arg("fx") = 0.0,
      py::arg("fy") = 0.0, py::arg("cx") = 0.0, py::arg("cy") = 0.0, py::arg("pixels_per_mm") = 0.0,
      py::arg("likelihood") = 0.0,
      "2D input from a DeepLabCut or 2D CSV file as `--input2d` reads it (keypoint map horse-dlc, roles or a "
      "JSON "
      "file; camera ortho or pinhole; an unknown scale is estimated by reconstruct()).");
  m.def(
      "estimate_scale",
      [](const rs::MultiViewIndex& mv, const rs::Input2D& in, int iterations, const py::object& excluded) {
        const index::RowRanges ex = row_ranges(excluded);
        py::gil_scoped_release release;
        return rs::estimate_scale(mv, in, iterations, ex.empty() ? nullptr : &ex);
      },
      py::arg("mv"), py::arg("input"), py::arg("iterations") = 3, py::arg("excluded") = py::none(),
      "mm per input unit for input of unknown scale.");
  m.def(
      "features_2d", [](const rs::Input2D& in, double scale) { return rs::features_2d(in, scale); },
      py::arg("input"), py::arg("scale") = 1.0,
      "F_2D10 rows of an input as a FeatureMatrix (for recognition against mv.entries).");

  py::class_<rs::ReconstructionResult>(
      m, "ReconstructionResult",
      "Per frame: the reconstructed pose, both baselines, the view and the energies.")
      .def_readonly("markers", &rs::ReconstructionResult::markers)
      .def_readonly("fps", &rs::ReconstructionResult::fps)
      .def_readonly("warnings", &rs::ReconstructionResult::warnings)
      .def_readonly("seconds", &rs::ReconstructionResult::seconds)
      .def_readonly("errors", &rs::ReconstructionResult::errors,
                    "mean error (cm) against the truth: {'full'|'nn'|'mean': {'head+hooves'|'all': cm}}")
      .def_property_readonly("frames", [](const rs::ReconstructionResult& r) { return r.frames.size(); })
      .def_property_readonly(
          "poses",
          [](const rs::ReconstructionResult& r) { return pose_stack(r, &rs::FrameReconstruction::pose); },
          "(frames, markers, 3) float32, normalised mm; NaN for invalid frames")
      .def_property_readonly(
          "nn_poses",
          [](const rs::ReconstructionResult& r) { return pose_stack(r, &rs::FrameReconstruction::nn_pose); })
      .def_property_readonly("mean_poses",
                             [](const rs::ReconstructionResult& r) {
                               return pose_stack(r, &rs::FrameReconstruction::mean_pose);
                             })
      .def_property_readonly("valid",
                             [](const rs::ReconstructionResult& r) {
                               std::vector<uint8_t> v;
                               for (const auto& f : r.frames) v.push_back(f.valid ? 1 : 0);
                               return own(std::move(v), {static_cast<py::ssize_t>(r.frames.size())});
                             })
      .def_property_readonly(
          "views",
          [](const rs::ReconstructionResult& r) {
            std::vector<double> v;
            for (const auto& f : r.frames) v.push_back(f.view.azimuth), v.push_back(f.view.elevation);
            return own(std::move(v), {static_cast<py::ssize_t>(r.frames.size()), 2});
          },
          "(frames, 2): estimated azimuth, elevation (degrees)")
      .def_property_readonly("scales",
                             [](const rs::ReconstructionResult& r) {
                               std::vector<double> v;
                               for (const auto& f : r.frames) v.push_back(f.scale);
                               return own(std::move(v), {static_cast<py::ssize_t>(r.frames.size())});
                             })
      .def_property_readonly(
          "energies",
          [](const rs::ReconstructionResult& r) {
            std::vector<double> v;
            for (const auto& f : r.frames)
              v.push_back(f.e_prior), v.push_back(f.e_control), v.push_back(f.e_smooth);
            return own(std::move(v), {static_cast<py::ssize_t>(r.frames.size()), 3});
          },
          "(frames, 3): e_prior, e_control, e_smooth")
      .def("to_motion", &rs::ReconstructionResult::to_motion)
      .def("mean_view", &rs::ReconstructionResult::mean_view)
      .def(
          "write", [](const rs::ReconstructionResult& r, const std::string& p) { r.write(p); },
          py::arg("path"), "CSV (columns in docs/reconstruction.md) or .c3d")
      .def("summary", [](const rs::ReconstructionResult& r) { return json_loads(r.summary_json()); });

  m.def(
      "reconstruct",
      [](const rs::MultiViewIndex& mv, const py::object& input, int k, double alpha, double beta,
         double gamma, double scale, bool refine_view, bool distinct_frames, bool static_camera,
         bool trunk_points, double placement_sigma, const py::object& excluded) {
        const rs::ReconstructionOptions ro =
            reconstruction_options(input, k, alpha, beta, gamma, scale, refine_view, distinct_frames,
                                   static_camera, trunk_points, placement_sigma);
        const index::RowRanges ex = input_excluded(input, excluded);
        const rs::Input2D& in = input.cast<const rs::Input2D&>();
        py::gil_scoped_release release;
        return rs::reconstruct(mv, in, ro, ex);
      },
      py::arg("mv"), py::arg("input"), py::arg("k") = 64, py::arg("alpha") = -1.0, py::arg("beta") = -1.0,
      py::arg("gamma") = -1.0, py::arg("scale") = 0.0, py::arg("refine_view") = true,
      py::arg("distinct_frames") = true, py::arg("static_camera") = true, py::arg("trunk_points") = true,
      py::arg("placement_sigma") = -1.0, py::arg("excluded") = py::none(),
      "Reconstructs every frame of a 2D input as `quadmotion reconstruct` (negative weights = the library's "
      "defaults; scale 0 = the input's own or estimated).");
  m.def(
      "reconstruct_from",
      [](const rs::MultiViewPrior& prior, const rs::NeighbourSource& source, const py::object& input, int k,
         double alpha, double beta, double gamma, double scale, bool refine_view, bool distinct_frames,
         bool static_camera, bool trunk_points, double placement_sigma, const py::object& excluded) {
        const rs::ReconstructionOptions ro =
            reconstruction_options(input, k, alpha, beta, gamma, scale, refine_view, distinct_frames,
                                   static_camera, trunk_points, placement_sigma);
        const index::RowRanges ex = input_excluded(input, excluded);
        const rs::Input2D& in = input.cast<const rs::Input2D&>();
        py::gil_scoped_release release;
        return rs::reconstruct(prior, source, in, ro, ex);
      },
      py::arg("prior"), py::arg("source"), py::arg("input"), py::arg("k") = 64, py::arg("alpha") = -1.0,
      py::arg("beta") = -1.0, py::arg("gamma") = -1.0, py::arg("scale") = 0.0, py::arg("refine_view") = true,
      py::arg("distinct_frames") = true, py::arg("static_camera") = true, py::arg("trunk_points") = true,
      py::arg("placement_sigma") = -1.0, py::arg("excluded") = py::none(),
      "reconstruct() with the neighbours from `source` (a NeighbourSource, e.g. a sharded index) and the "
      "poses from `prior` (the same entries' MultiViewPrior): the same answer when the source answers as "
      "the index does.");

  m.def(
      "recognize_2d",
      [](const rs::MultiViewIndex& mv, const py::object& input, int k, int window, int s_max, int min_votes,
         double margin, double scale, const py::object& excluded) {
        rc::RecognizerOptions o;
        o.k = k, o.graph.window = window, o.graph.s_max = s_max, o.min_votes = min_votes, o.margin = margin;
        std::string error;
        if (!o.IsValid(&error)) throw InvalidArgument("recognize_2d: " + error);
        const index::RowRanges ex = input_excluded(input, excluded);
        const rs::Input2D& in = input.cast<const rs::Input2D&>();
        double s = input_scale(input, scale);
        PyRecognitionResult out;
        py::gil_scoped_release release;
        if (!(s > 0)) s = rs::estimate_scale(mv, in, 3, &ex);
        const qf::FeatureMatrix query = rs::features_2d(in, s);
        const rc::ClassMap classes = rc::class_map(mv.entries());
        out.result = rc::recognize(mv.entries(), mv.index(), classes, query, o, ex);
        return out;
      },
      py::arg("mv"), py::arg("input"), py::arg("k") = 256, py::arg("window") = 10, py::arg("s_max") = 3,
      py::arg("min_votes") = 1, py::arg("margin") = 0.0, py::arg("scale") = 0.0,
      py::arg("excluded") = py::none(),
      "Recognition from 2D (kNN and LNG voting over the multi-view entries), as `quadmotion recognize "
      "--input2d`.");

  m.def(
      "recognize_2d_from",
      [](const rs::MultiViewPrior& prior, const qf::RowMap& entries, const rs::NeighbourSource& source,
         const py::object& input, int k, int window, int s_max, int min_votes, double margin, double scale,
         double min_likelihood, double smooth_seconds, const py::object& excluded) {
        rs::Recognition2DOptions o;
        o.recognizer = rs::recognizer_2d_defaults();
        o.recognizer.k = k, o.recognizer.graph.window = window, o.recognizer.graph.s_max = s_max;
        o.recognizer.min_votes = min_votes, o.recognizer.margin = margin;
        o.min_likelihood = min_likelihood;
        o.smooth_seconds = smooth_seconds;
        o.scale = input_scale(input, scale);
        std::string error;
        if (!o.IsValid(&error)) throw InvalidArgument("recognize_2d_from: " + error);
        const index::RowRanges ex = input_excluded(input, excluded);
        const rs::Input2D& in = input.cast<const rs::Input2D&>();
        PyRecognitionResult out;
        py::gil_scoped_release release;
        out.result = rs::recognize_2d(prior, entries, source, in, o, ex).result;
        return out;
      },
      py::arg("prior"), py::arg("entries"), py::arg("source"), py::arg("input"), py::arg("k") = 256,
      py::arg("window") = 10, py::arg("s_max") = 3, py::arg("min_votes") = 1, py::arg("margin") = 0.0,
      py::arg("scale") = 0.0, py::arg("min_likelihood") = 0.0, py::arg("smooth_seconds") = 1.0,
      py::arg("excluded") = py::none(),
      "Robust recognition from 2D as `quadmotion recognize --input2d/--from-trial` (missing points, leg "
      "swaps, size trend, smoothing; docs/recognition2d.md) with the kNN searches sent to `source` (a "
      "NeighbourSource, e.g. a sharded index), the poses and subset scans from `prior` and `entries` its "
      "entry_map() (or MultiViewIndex.entries).");

  m.def(
      "evaluate_reconstruction",
      [](const Database& db, const Database* test, const std::string& azimuths, const std::string& elevations,
         const std::string& index_azimuths, const std::string& index_elevations, double fps, int k,
         const std::string& exclude, double noise_mm, int frames_per_query, int max_queries_per_class,
         bool refine_view, int threads) {
        qe::ReconstructionEvalOptions eo;
        eo.views = rs::ViewGrid::parse(azimuths, elevations);
        eo.index.grid = rs::ViewGrid::parse(index_azimuths, index_elevations);
        eo.index.fps = fps;
        eo.reconstruction.k = k;
        eo.reconstruction.refine_view = refine_view;
        eo.exclude = qr::parse_exclude(exclude);
        eo.noise_mm = noise_mm;
        eo.frames_per_query = frames_per_query;
        eo.max_queries_per_class = max_queries_per_class;
        eo.threads = threads;
        std::string error;
        if (!eo.IsValid(&error)) throw InvalidArgument("evaluate_reconstruction: " + error);
        std::string r;
        {
          py::gil_scoped_release release;
          r = qe::evaluate_reconstruction(db, test, eo).to_json();
        }
        return json_loads(r);
      },
      py::arg("db"), py::arg("test") = nullptr, py::arg("azimuths") = "0:5:180",
      py::arg("elevations") = "0:10:60", py::arg("index_azimuths") = "0:10:350",
      py::arg("index_elevations") = "0:10:90", py::arg("fps") = 30.0, py::arg("k") = 64,
      py::arg("exclude") = "same-trial", py::arg("noise_mm") = 0.0, py::arg("frames_per_query") = 0,
      py::arg("max_queries_per_class") = 0, py::arg("refine_view") = true, py::arg("threads") = 0,
      "The paper's figure 6 evaluation (`quadmotion eval reconstruction`): reconstruction.json as a dict.");
  m.def(
      "evaluate_recognition_2d",
      [](const Database& db, const Database* test, const std::string& views_az, const std::string& views_el,
         const std::string& index_azimuths, const std::string& index_elevations, double fps,
         const std::string& methods, int k, int window, const std::string& exclude, double noise_mm,
         int frames_per_query, int threads) {
        qe::Recognition2DEvalOptions o;
        o.recognition.methods = rc::parse_methods(methods);
        o.recognition.recognizer.k = k;
        o.recognition.recognizer.graph.window = window;
        o.recognition.exclude = qr::parse_exclude(exclude);
        o.views = rs::ViewGrid::parse(views_az, views_el);
        o.index.grid = rs::ViewGrid::parse(index_azimuths, index_elevations);
        o.index.fps = fps;
        o.noise_mm = noise_mm;
        o.frames_per_query = frames_per_query;
        o.threads = threads;
        std::string error;
        if (!o.IsValid(&error)) throw InvalidArgument("evaluate_recognition_2d: " + error);
        std::string r;
        {
          py::gil_scoped_release release;
          r = qe::evaluate_recognition_2d(db, test, o).to_json();
        }
        return json_loads(r);
      },
      py::arg("db"), py::arg("test") = nullptr, py::arg("views_az") = "60:10:120",
      py::arg("views_el") = "0:10:40", py::arg("index_azimuths") = "0:10:350",
      py::arg("index_elevations") = "0:10:90", py::arg("fps") = 30.0, py::arg("methods") = "knn,lng",
      py::arg("k") = 256, py::arg("window") = 10, py::arg("exclude") = "same-trial",
      py::arg("noise_mm") = 0.0, py::arg("frames_per_query") = 0, py::arg("threads") = 0,
      "Recognition from synthetic 2D views (`quadmotion eval recognition-2d`) as a dict.");
}

}  // namespace quadmotion::python
