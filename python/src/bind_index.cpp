// Features (features.hpp), the kNN index (index.hpp), pose and LNG motion search (lng.hpp)
// and the retrieval evaluation (eval/retrieval.hpp). Feature values and the per-row maps are
// numpy views of the C++ buffers; kNN answers are two arrays (rows int64, distances float32).
#include <cstddef>
#include <limits>

#include "common.hpp"
#include "pyindex.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/eval/retrieval.hpp"
#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/lng.hpp"

namespace quadmotion::python {

namespace {

namespace qf = quadmotion::features;
namespace qr = quadmotion::retrieval;
namespace qe = quadmotion::eval::retrieval;

index::IndexMethod parse_method(const std::string& s) {
  if (s == "auto") return index::IndexMethod::kAuto;
  if (s == "kdtree") return index::IndexMethod::kKdTree;
  if (s == "brute") return index::IndexMethod::kBruteForce;
  if (s == "nanoflann") return index::IndexMethod::kNanoflann;
  throw InvalidArgument("method: expected auto, kdtree, brute or nanoflann, found '" + s + "'");
}
std::string method_text(index::IndexMethod m) {
  switch (m) {
    case index::IndexMethod::kAuto:
      return "auto";
    case index::IndexMethod::kKdTree:
      return "kdtree";
    case index::IndexMethod::kBruteForce:
      return "brute";
    case index::IndexMethod::kNanoflann:
      return "nanoflann";
  }
  return "?";
}

qf::FeatureOptions feature_options(const std::string& set, double fps, const std::string& markerset) {
  qf::FeatureOptions o;
  o.set = qf::parse_feature_set(set);
  o.fps = fps;
  o.markerset = markerset;
  std::string error;
  if (!o.IsValid(&error)) throw InvalidArgument("features: " + error);
  return o;
}

py::dict layout_dict(const qf::FeatureLayout& l) {
  py::dict d;
  d["set"] = qf::feature_set_name(l.set);
  d["dim"] = l.dim;
  d["names"] = l.names;
  d["unit"] = l.unit;
  d["scale"] = l.scale;
  d["spread"] = l.spread;
  return d;
}

// The query of a motion search: a FeatureMatrix, or a (frames, dim) float32 array.
qf::FeatureMatrix as_query(const py::object& q, const qf::FeatureDatabase& db) {
  if (py::isinstance<qf::FeatureMatrix>(q)) return q.cast<qf::FeatureMatrix>();
  auto a = float32_array(q, "query", 2);
  if (a.shape(1) != db.dim())
    throw InvalidArgument("query: expected " + std::to_string(db.dim()) + " columns, found " +
                          std::to_string(a.shape(1)));
  qf::FeatureMatrix fm;
  fm.layout = db.layout();
  fm.fps = db.fps;
  fm.frames = a.shape(0);
  fm.values.assign(a.data(), a.data() + a.size());
  fm.valid.assign(static_cast<size_t>(fm.frames), 1);
  for (int64_t f = 0; f < fm.frames; ++f)
    for (int d = 0; d < db.dim(); ++d)
      if (std::isnan(fm.values[static_cast<size_t>(f * db.dim() + d)])) fm.valid[static_cast<size_t>(f)] = 0;
  return fm;
}

}  // namespace

// Two arrays over one result vector (no copy: strided views into the Neighbour structs).
py::tuple neighbour_arrays(std::vector<index::Neighbour>&& v) {
  auto* heap = new std::vector<index::Neighbour>(std::move(v));
  py::capsule cap(heap, [](void* p) { delete static_cast<std::vector<index::Neighbour>*>(p); });
  const py::ssize_t n = static_cast<py::ssize_t>(heap->size());
  const py::ssize_t stride = sizeof(index::Neighbour);
  static index::Neighbour dummy;
  const char* base =
      heap->empty() ? reinterpret_cast<const char*>(&dummy) : reinterpret_cast<const char*>(heap->data());
  py::array rows(py::dtype::of<int64_t>(), {n}, {stride},
                 reinterpret_cast<const int64_t*>(base + offsetof(index::Neighbour, row)), cap);
  py::array dist(py::dtype::of<float>(), {n}, {stride},
                 reinterpret_cast<const float*>(base + offsetof(index::Neighbour, distance)), cap);
  py::detail::array_proxy(rows.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  py::detail::array_proxy(dist.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return py::make_tuple(rows, dist);
}

py::tuple batch_arrays(const std::vector<std::vector<index::Neighbour>>& res) {
  size_t k = 0;
  for (const auto& r : res) k = std::max(k, r.size());
  std::vector<int64_t> rows(res.size() * k, -1);
  std::vector<float> dist(res.size() * k, std::numeric_limits<float>::infinity());
  for (size_t i = 0; i < res.size(); ++i)
    for (size_t j = 0; j < res[i].size(); ++j) {
      rows[i * k + j] = res[i][j].row;
      dist[i * k + j] = res[i][j].distance;
    }
  const auto n = static_cast<py::ssize_t>(res.size()), kk = static_cast<py::ssize_t>(k);
  return py::make_tuple(own(std::move(rows), {n, kk}), own(std::move(dist), {n, kk}));
}

// Over 80 lines: the module's registrations, one per bound name, read as a table.
void bind_index(py::module_& m) {
  // ---- features ----
  m.def("feature_sets", [] { return std::vector<std::string>{"pos", "vel", "acc", "posvel"}; });
  m.def(
      "feature_dim", [](const std::string& s) { return qf::feature_dim(qf::parse_feature_set(s)); },
      py::arg("set"));

  py::class_<qf::FeatureMatrix>(
      m, "FeatureMatrix", "One motion's features: values (frames, dim) float32, NaN rows where valid == 0.")
      .def_readonly("fps", &qf::FeatureMatrix::fps)
      .def_readonly("frames", &qf::FeatureMatrix::frames)
      .def_property_readonly("dim", &qf::FeatureMatrix::dim)
      .def_property_readonly("layout", [](const qf::FeatureMatrix& f) { return layout_dict(f.layout); })
      .def_property_readonly(
          "values",
          [](py::object self) {
            auto& f = self.cast<qf::FeatureMatrix&>();
            return view<float>(f.values.data(), {f.frames, f.dim()}, self);
          },
          "(frames, dim) float32 view, no copy")
      .def_property_readonly("valid",
                             [](py::object self) {
                               auto& f = self.cast<qf::FeatureMatrix&>();
                               return view<uint8_t>(f.valid.data(), {f.frames}, self);
                             })
      .def("num_valid", &qf::FeatureMatrix::num_valid)
      .def("__len__", [](const qf::FeatureMatrix& f) { return f.frames; });

  m.def(
      "compute_features",
      [](const Motion& motion, const std::string& markerset, const std::string& set, double fps) {
        const MarkerSet ms = resolve_markerset(markerset);
        qf::FeatureOptions o = feature_options(set, fps, markerset);
        py::gil_scoped_release release;
        return qf::query_features(motion, ms, o);
      },
      py::arg("motion"), py::arg("markerset"), py::arg("set") = "pos", py::arg("fps") = 0.0,
      "Features of a motion (resampled to `fps` first when > 0): pos, vel, acc or posvel.");
  m.def(
      "normalised_points",
      [](const Motion& motion, const std::string& markerset) {
        const MarkerSet ms = resolve_markerset(markerset);
        auto v = qf::normalised_points(motion, resolve_roles(ms, motion));
        return own(std::move(v), {motion.num_frames, qf::kNumPoints, 3});
      },
      py::arg("motion"), py::arg("markerset"),
      "(frames, 5, 3): head and four hooves per frame, root at the origin, facing +X (mm).");

  py::class_<qf::FeatureTrial>(m, "FeatureTrial", "One trial's rows in a FeatureDatabase.")
      .def_readonly("id", &qf::FeatureTrial::id)
      .def_readonly("name", &qf::FeatureTrial::name)
      .def_readonly("subject", &qf::FeatureTrial::subject)
      .def_readonly("session", &qf::FeatureTrial::session)
      .def_readonly("label", &qf::FeatureTrial::label)
      .def_readonly("take", &qf::FeatureTrial::take)
      .def_readonly("source_fps", &qf::FeatureTrial::source_fps)
      .def_readonly("source_frames", &qf::FeatureTrial::source_frames)
      .def_readonly("fps", &qf::FeatureTrial::fps)
      .def_readonly("frames", &qf::FeatureTrial::frames)
      .def_readonly("first_row", &qf::FeatureTrial::first_row)
      .def_readonly("num_rows", &qf::FeatureTrial::num_rows)
      .def_readonly("skipped", &qf::FeatureTrial::skipped)
      .def("source_frame", &qf::FeatureTrial::source_frame, py::arg("f"))
      .def("feature_frame", &qf::FeatureTrial::feature_frame, py::arg("source_frame"))
      .def("__repr__", [](const qf::FeatureTrial& t) {
        return "FeatureTrial(id=" + std::to_string(t.id) + ", name='" + t.name + "', rows " +
               std::to_string(t.first_row) + "+" + std::to_string(t.num_rows) + ")";
      });

  py::class_<qf::RowMap>(m, "RowMap",
                         "Which trial and frame every row of a feature table is: trials with row_trial "
                         "and row_frame maps (a FeatureDatabase's, or a multi-view index's entries).")
      .def_readonly("trials", &qf::RowMap::trials)
      .def_property_readonly("rows", &qf::RowMap::rows)
      .def_property_readonly(
          "row_trial",
          [](py::object self) {
            auto& f = self.cast<qf::RowMap&>();
            return view<int32_t>(f.row_trial.data(), {f.rows()}, self);
          },
          "row -> index into trials")
      .def_property_readonly(
          "row_frame",
          [](py::object self) {
            auto& f = self.cast<qf::RowMap&>();
            return view<int32_t>(f.row_frame.data(), {f.rows()}, self);
          },
          "row -> frame at the feature rate")
      .def("trial_index", &qf::RowMap::trial_index, py::arg("trial_id"))
      .def("find_trial", &qf::RowMap::find_trial, py::arg("id_or_name"))
      .def("row_of", &qf::RowMap::row_of, py::arg("trial_index"), py::arg("frame"))
      .def("total_skipped", &qf::RowMap::total_skipped)
      .def("__len__", &qf::RowMap::rows);

  py::class_<qf::FeatureDatabase, qf::RowMap>(
      m, "FeatureDatabase",
      "Feature rows of many trials: values (rows, dim) float32 with the RowMap's row_trial and "
      "row_frame maps; build a KnnIndex over `values`.")
      .def_readonly("fps", &qf::FeatureDatabase::fps)
      .def_property_readonly("dim", &qf::FeatureDatabase::dim)
      .def_property_readonly("layout", [](const qf::FeatureDatabase& f) { return layout_dict(f.layout()); })
      .def_property_readonly(
          "values",
          [](py::object self) {
            auto& f = self.cast<qf::FeatureDatabase&>();
            return view<float>(f.values().data(), {f.rows(), f.dim()}, self);
          },
          "(rows, dim) float32 view, no copy");

  m.def(
      "build_feature_database",
      [](const Database& db, const std::string& set, double fps, const std::string& markerset) {
        auto o = feature_options(set, fps, markerset);
        py::gil_scoped_release release;
        return qf::build_feature_database(db, o);
      },
      py::arg("db"), py::arg("set") = "pos", py::arg("fps") = 0.0, py::arg("markerset") = "",
      "Features of every trial of a Database (resampled to `fps` when > 0), as `quadmotion search` builds "
      "them.");
  m.def(
      "build_feature_database_from_motions",
      [](const std::vector<Motion>& motions, const std::string& markerset, const std::string& set,
         double fps) {
        auto o = feature_options(set, fps, markerset);
        const MarkerSet ms = resolve_markerset(markerset);
        py::gil_scoped_release release;
        return qf::build_feature_database(std::span<const Motion>(motions), ms, o);
      },
      py::arg("motions"), py::arg("markerset"), py::arg("set") = "pos", py::arg("fps") = 0.0,
      "Features of in-memory motions (trial ids 1..n, names and labels from each motion's meta).");

  // ---- index ----
  py::class_<index::RowRanges>(m, "RowRanges", "Sorted, merged half-open row ranges [first, last) to skip.")
      .def(py::init<>())
      .def(py::init([](const py::object& o) { return row_ranges(o); }), py::arg("ranges"))
      .def("add", &index::RowRanges::add, py::arg("first"), py::arg("last"))
      .def("contains", &index::RowRanges::contains, py::arg("row"))
      .def_readonly("ranges", &index::RowRanges::ranges)
      .def("__len__", [](const index::RowRanges& r) { return r.ranges.size(); });

  py::class_<PyIndex>(
      m, "KnnIndex",
      "Exact Euclidean kNN over the rows of a (rows, dim) float32 array; answers sorted by "
      "(distance, row), ties to the smaller row, identical for every method. Searches release the "
      "GIL and are thread-safe.")
      .def(py::init([](const py::object& data, const std::string& method, int leaf_size,
                       int64_t brute_force_max_rows) {
             auto a = float32_array(data, "KnnIndex(data)", 2);
             index::IndexOptions o;
             o.method = parse_method(method);
             o.leaf_size = leaf_size;
             o.brute_force_max_rows = brute_force_max_rows;
             auto p = std::make_unique<PyIndex>();
             p->data = a;
             const float* ptr = a.data();
             const int64_t rows = a.shape(0);
             const int dim = static_cast<int>(a.shape(1));
             {
               py::gil_scoped_release release;
               p->index = index::KnnIndex(ptr, rows, dim, o);
             }
             return p;
           }),
           py::arg("data"), py::arg("method") = "auto", py::arg("leaf_size") = 64,
           py::arg("brute_force_max_rows") = 40000,
           "Builds over `data` (float32, any layout: a strided array is copied once); method auto, kdtree, "
           "brute "
           "or nanoflann. The index keeps `data` alive.")
      .def_property_readonly("rows", [](const PyIndex& p) { return p.index.rows(); })
      .def_property_readonly("dim", [](const PyIndex& p) { return p.index.dim(); })
      .def_property_readonly("method", [](const PyIndex& p) { return method_text(p.index.method()); })
      .def_property_readonly("data", [](const PyIndex& p) { return p.data; })
      .def("memory_bytes", [](const PyIndex& p) { return p.index.memory_bytes(); })
      .def(
          "point",
          [](const PyIndex& p, int64_t row) {
            std::vector<float> out(static_cast<size_t>(p.index.dim()));
            p.index.point(row, out.data());
            return own(std::move(out), {p.index.dim()});
          },
          py::arg("row"))
      .def(
          "knn",
          [](const PyIndex& p, const py::object& query, int k, const py::object& excluded) {
            auto q = float32_array(query, "knn(query)", 1);
            if (q.shape(0) != p.index.dim())
              throw InvalidArgument("knn(query): expected " + std::to_string(p.index.dim()) +
                                    " values, found " + std::to_string(q.shape(0)));
            const index::RowRanges ex = row_ranges(excluded);
            std::vector<index::Neighbour> out;
            {
              py::gil_scoped_release release;
              p.index.knn(q.data(), k, out, ex.empty() ? nullptr : &ex);
            }
            return neighbour_arrays(std::move(out));
          },
          py::arg("query"), py::arg("k"), py::arg("excluded") = py::none(),
          "The min(k, rows) nearest rows of one query: (rows int64, distances float32), no copy.")
      .def(
          "knn_batch",
          [](const PyIndex& p, const py::object& queries, int k, const py::object& excluded) {
            auto q = float32_array(queries, "knn_batch(queries)", 2);
            if (q.shape(1) != p.index.dim())
              throw InvalidArgument("knn_batch(queries): expected " + std::to_string(p.index.dim()) +
                                    " columns, found " + std::to_string(q.shape(1)));
            const index::RowRanges ex = row_ranges(excluded);
            std::vector<std::vector<index::Neighbour>> res;
            {
              py::gil_scoped_release release;
              res = p.index.knn_batch(q.data(), q.shape(0), k, ex.empty() ? nullptr : &ex);
            }
            return batch_arrays(res);
          },
          py::arg("queries"), py::arg("k"), py::arg("excluded") = py::none(),
          "kNN of every row of `queries` (n, dim): (rows (n, k) int64, distances (n, k) float32).")
      .def("__len__", [](const PyIndex& p) { return p.index.rows(); });

  m.def(
      "brute_force_knn",
      [](const py::object& data, const py::object& query, int k, const py::object& excluded) {
        auto a = float32_array(data, "brute_force_knn(data)", 2);
        auto q = float32_array(query, "brute_force_knn(query)", 1);
        if (q.shape(0) != a.shape(1))
          throw InvalidArgument("brute_force_knn: query and data dimensions differ");
        const index::RowRanges ex = row_ranges(excluded);
        std::vector<index::Neighbour> out;
        {
          py::gil_scoped_release release;
          out = index::brute_force_knn(a.data(), a.shape(0), static_cast<int>(a.shape(1)), q.data(), k,
                                       ex.empty() ? nullptr : &ex);
        }
        return neighbour_arrays(std::move(out));
      },
      py::arg("data"), py::arg("query"), py::arg("k"), py::arg("excluded") = py::none(),
      "The obvious reference: every row's distance, sorted by (distance, row).");

  // ---- retrieval ----
  py::class_<qr::PoseMatch>(m, "PoseMatch")
      .def_readonly("trial", &qr::PoseMatch::trial)
      .def_readonly("trial_index", &qr::PoseMatch::trial_index)
      .def_readonly("frame", &qr::PoseMatch::frame)
      .def_readonly("row", &qr::PoseMatch::row)
      .def_readonly("distance", &qr::PoseMatch::distance)
      .def("__repr__", [](const qr::PoseMatch& p) {
        return "PoseMatch(trial=" + std::to_string(p.trial) + ", frame=" + std::to_string(p.frame) +
               ", distance=" + std::to_string(p.distance) + ")";
      });
  py::class_<qr::MotionMatch>(m, "MotionMatch")
      .def_readonly("trial", &qr::MotionMatch::trial)
      .def_readonly("trial_index", &qr::MotionMatch::trial_index)
      .def_readonly("start", &qr::MotionMatch::start)
      .def_readonly("end", &qr::MotionMatch::end)
      .def_readonly("first_row", &qr::MotionMatch::first_row)
      .def_readonly("last_row", &qr::MotionMatch::last_row)
      .def_readonly("length", &qr::MotionMatch::length)
      .def_readonly("cost", &qr::MotionMatch::cost)
      .def_readonly("merged", &qr::MotionMatch::merged)
      .def_readonly("merged_adjacent", &qr::MotionMatch::merged_adjacent)
      .def("__repr__", [](const qr::MotionMatch& x) {
        return "MotionMatch(trial=" + std::to_string(x.trial) + ", " + std::to_string(x.start) + "-" +
               std::to_string(x.end) + ", cost=" + std::to_string(x.cost) + ")";
      });
  py::class_<qr::MotionSearchResult>(m, "MotionSearchResult")
      .def_readonly("matches", &qr::MotionSearchResult::matches)
      .def_readonly("query_frames", &qr::MotionSearchResult::query_frames)
      .def_readonly("full_paths", &qr::MotionSearchResult::full_paths)
      .def_readonly("merged", &qr::MotionSearchResult::merged)
      .def_readonly("knn_seconds", &qr::MotionSearchResult::knn_seconds)
      .def_readonly("graph_seconds", &qr::MotionSearchResult::graph_seconds);

  m.def(
      "excluded_rows",
      [](const qf::RowMap& db, const std::string& exclude, int trial_index, const std::string& session,
         const std::string& subject) {
        qr::QueryIdentity who;
        if (trial_index >= 0)
          who = qr::identity_of(db, trial_index);
        else
          who = {-1, session, subject};
        return qr::excluded_rows(db, qr::parse_exclude(exclude), who);
      },
      py::arg("db"), py::arg("exclude"), py::arg("trial_index") = -1, py::arg("session") = "",
      py::arg("subject") = "",
      "Rows that `exclude` (none, same-trial, same-session, same-subject) removes for a query from "
      "trials[trial_index] "
      "(or, with trial_index -1, from an outside recording of that session and subject).");
  m.def(
      "search_pose",
      [](const qf::FeatureDatabase& db, const PyIndex& idx, const py::object& feature, int k,
         const py::object& excluded) {
        auto q = float32_array(feature, "search_pose(feature)", 1);
        if (q.shape(0) != db.dim()) throw InvalidArgument("search_pose: feature has the wrong dimension");
        const index::RowRanges ex = row_ranges(excluded);
        py::gil_scoped_release release;
        return qr::search_pose(db, idx.index, q.data(), k, ex.empty() ? nullptr : &ex);
      },
      py::arg("db"), py::arg("index"), py::arg("feature"), py::arg("k"), py::arg("excluded") = py::none(),
      "The k nearest database frames of one feature vector, with their trials and own frame numbers.");
  m.def(
      "search_motion",
      [](const qf::FeatureDatabase& db, const PyIndex& idx, const py::object& query, int k, int top,
         int s_max, bool allow_zero_step, const std::string& exclude, int min_length, int query_trial_index,
         const std::string& session, const std::string& subject, int merge_gap) {
        qr::LngOptions o;
        o.k = k, o.top = top, o.graph.s_max = s_max, o.graph.allow_zero_step = allow_zero_step;
        o.exclude = qr::parse_exclude(exclude);
        o.min_length = min_length;
        o.merge_gap = merge_gap;
        std::string error;
        if (!o.IsValid(&error)) throw InvalidArgument("search_motion: " + error);
        qr::QueryIdentity who;
        if (query_trial_index >= 0)
          who = qr::identity_of(db, query_trial_index);
        else
          who = {-1, session, subject};
        const qf::FeatureMatrix q = as_query(query, db);
        py::gil_scoped_release release;
        return qr::search_motion(db, idx.index, q, o, who);
      },
      py::arg("db"), py::arg("index"), py::arg("query"), py::arg("k") = qr::LngOptions{}.k,
      py::arg("top") = qr::LngOptions{}.top, py::arg("s_max") = qr::LngGraphOptions{}.s_max,
      py::arg("allow_zero_step") = false, py::arg("exclude") = "none", py::arg("min_length") = 0,
      py::arg("query_trial_index") = -1, py::arg("session") = "", py::arg("subject") = "",
      py::arg("merge_gap") = qr::LngOptions{}.merge_gap,
      "LNG motion search: the best database segments for a query (a FeatureMatrix or (frames, dim) float32; "
      "every "
      "frame valid), as `quadmotion search motion`; matches of one trial at most merge_gap frames apart "
      "merge into the cheapest (-1: overlapping ones only).");

  m.def(
      "evaluate_retrieval",
      [](const Database& db, const Database* test, std::vector<std::string> feature_sets, double fps,
         const std::string& exclude, const std::string& hoof, int k_start, double k_growth, int k_cap,
         int max_queries_per_class, bool numerical, bool logical, int logical_k) {
        qe::EvalOptions o;
        o.feature_sets.clear();
        for (const auto& s : feature_sets) o.feature_sets.push_back(qf::parse_feature_set(s));
        o.fps = fps, o.exclude = qr::parse_exclude(exclude), o.hoof = hoof;
        o.k_start = k_start, o.k_growth = k_growth, o.k_cap = k_cap;
        o.max_queries_per_class = max_queries_per_class;
        o.numerical = numerical, o.logical = logical, o.logical_k = logical_k;
        std::string error;
        if (!o.IsValid(&error)) throw InvalidArgument("evaluate_retrieval: " + error);
        qe::RetrievalEvaluation e;
        {
          py::gil_scoped_release release;
          e = qe::evaluate_retrieval(db, test, o);
        }
        py::dict d;
        d["retrieval"] = json_loads(e.retrieval_json());
        d["logical"] = json_loads(e.logical_json());
        return d;
      },
      py::arg("db"), py::arg("test") = nullptr,
      py::arg("feature_sets") = std::vector<std::string>{"pos", "vel", "acc"},
      py::arg("fps") = qe::EvalOptions{}.fps, py::arg("exclude") = "same-trial",
      py::arg("hoof") = qe::EvalOptions{}.hoof, py::arg("k_start") = qe::EvalOptions{}.k_start,
      py::arg("k_growth") = qe::EvalOptions{}.k_growth, py::arg("k_cap") = qe::EvalOptions{}.k_cap,
      py::arg("max_queries_per_class") = 0, py::arg("numerical") = true, py::arg("logical") = true,
      py::arg("logical_k") = qe::EvalOptions{}.logical_k,
      "The paper's retrieval evaluation (numerical precision/recall and logical similarity) as a dict "
      "{'retrieval': retrieval.json, 'logical': logical.json} (keys in docs/evaluation.md).");
}

}  // namespace quadmotion::python
