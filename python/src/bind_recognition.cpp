// Recognition (recognition.hpp): the online Recognizer (push a feature frame, get the label
// and the votes), offline recognition of a whole query, the distance gate, streaming marker
// frames to feature frames, and the recognition evaluation returning its JSON as a dict.
#include <memory>

#include "common.hpp"
#include "pyindex.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/recognition.hpp"

namespace quadmotion::python {

namespace {

namespace qf = quadmotion::features;
namespace qr = quadmotion::retrieval;
namespace rc = quadmotion::recognition;

rc::RecognizerOptions recognizer_options(int k, int window, int s_max, bool allow_zero_step, int min_votes,
                                         double margin, bool lng, double radius, double path_radius,
                                         double gate_quantile) {
  rc::RecognizerOptions o;
  o.k = k, o.window = window, o.s_max = s_max, o.allow_zero_step = allow_zero_step;
  o.min_votes = min_votes, o.margin = margin, o.lng = lng, o.radius = radius, o.path_radius = path_radius;
  o.gate_quantile = gate_quantile;
  std::string error;
  if (!o.IsValid(&error)) throw InvalidArgument("recognizer: " + error);
  return o;
}

// The CLI's gate (apps/quadmotion/recognize.cpp): fixed radii win; else calibrated on the
// database without the rows the query may not see, leaving out each calibration trial's
// subject, or its session when the database has one subject; no gate when neither has two.
void set_gate(rc::RecognizerOptions& o, const qf::FeatureDatabase& fdb, const index::KnnIndex& index,
              const rc::ClassMap& classes, qr::Exclude exclude, const index::RowRanges& excluded) {
  if (o.radius > 0 || o.path_radius > 0 || o.gate_quantile == 0) return;
  const qr::Exclude by = exclude == qr::Exclude::kSameSession ? exclude : qr::Exclude::kSameSubject;
  const int stride = rc::EvalOptions{}.gate_stride;
  rc::GateRadii g = rc::calibrate_gate(fdb, index, classes, o, by, o.gate_quantile, excluded, stride, 0);
  if (g.empty() && by == qr::Exclude::kSameSubject)
    g = rc::calibrate_gate(fdb, index, classes, o, qr::Exclude::kSameSession, o.gate_quantile, excluded,
                           stride, 0);
  o.radius = g.radius;
  o.path_radius = g.path_radius;
}

std::string label_of(const rc::ClassMap& c, int label) {
  return label < 0 ? std::string("unknown") : c.names[static_cast<size_t>(label)];
}

py::dict votes_dict(const rc::Votes& v, const rc::ClassMap& c) {
  py::dict d;
  for (size_t i = 0; i < v.counts.size(); ++i) d[py::str(c.names[i])] = v.counts[i];
  return d;
}

py::dict frame_dict(const rc::FrameResult& r, const rc::ClassMap& c, bool lng) {
  py::dict d;
  d["frame"] = r.frame;
  d["valid"] = r.valid;
  const rc::Votes& v = lng ? r.lng : r.knn;
  d["label"] = label_of(c, v.label);
  d["votes"] = votes_dict(v, c);
  d["paths"] = v.voters;
  d["knn_label"] = label_of(c, r.knn.label);
  d["knn_votes"] = votes_dict(r.knn, c);
  d["neighbours"] = r.knn.voters;
  d["nearest"] = r.nearest;
  d["best_path"] = r.best_path;
  return d;
}

// A Recognizer with the objects it points to kept alive from Python.
struct PyStream {
  rc::StreamFeatures stream;
  int dim;
};

struct PyRecognizer {
  py::object db_ref, index_ref;
  rc::ClassMap classes;
  std::unique_ptr<rc::Recognizer> rec;
};

}  // namespace

void bind_recognition(py::module_& m) {
  m.def(
      "class_map", [](const qf::FeatureDatabase& db) { return rc::class_map(db).names; }, py::arg("db"),
      "the sorted class labels of a feature database");

  py::class_<PyRecognizer>(
      m, "Recognizer",
      "Online recognition: push one feature frame at a time (db.dim floats), get its label "
      "and votes. Keeps the last `window` kNN sets (LNG voting).")
      .def(py::init([](py::object db, py::object idx, int k, int window, int s_max, bool allow_zero_step,
                       int min_votes, double margin, bool lng, double radius, double path_radius,
                       double gate_quantile, const py::object& excluded) {
             auto p = std::make_unique<PyRecognizer>();
             p->db_ref = db, p->index_ref = idx;
             const auto& fdb = db.cast<const qf::FeatureDatabase&>();
             const auto& index = idx.cast<const PyIndex&>().index;
             p->classes = rc::class_map(fdb);
             auto o = recognizer_options(k, window, s_max, allow_zero_step, min_votes, margin, lng, radius,
                                         path_radius, gate_quantile);
             const index::RowRanges ex = row_ranges(excluded);
             {
               py::gil_scoped_release release;
               set_gate(o, fdb, index, p->classes, qr::Exclude::kNone, ex);
             }
             p->rec = std::make_unique<rc::Recognizer>(fdb, index, p->classes, o, ex);
             return p;
           }),
           py::arg("db"), py::arg("index"), py::arg("k") = 256, py::arg("window") = 10, py::arg("s_max") = 3,
           py::arg("allow_zero_step") = rc::RecognizerOptions{}.allow_zero_step, py::arg("min_votes") = 1,
           py::arg("margin") = 0.0, py::arg("lng") = true, py::arg("radius") = 0.0,
           py::arg("path_radius") = 0.0, py::arg("gate_quantile") = 0.99, py::arg("excluded") = py::none(),
           "`index` must be a KnnIndex over db.values. With radius = path_radius = 0 and gate_quantile > 0 "
           "the "
           "distance gate is calibrated on the database as `quadmotion recognize --stream` does.")
      .def(
          "push",
          [](PyRecognizer& p, const py::object& feature) {
            auto q = float32_array(feature, "Recognizer.push(feature)", 1);
            const auto& fdb = p.db_ref.cast<const qf::FeatureDatabase&>();
            if (q.shape(0) != fdb.dim())
              throw InvalidArgument("Recognizer.push: expected " + std::to_string(fdb.dim()) +
                                    " values, found " + std::to_string(q.shape(0)));
            const rc::FrameResult* r;
            {
              py::gil_scoped_release release;
              r = &p.rec->push(q.data());
            }
            return frame_dict(*r, p.classes, p.rec->options().lng);
          },
          py::arg("feature"),
          "Recognises the next frame: {'frame', 'valid', 'label', 'votes': {class: count}, 'paths', "
          "'knn_label', "
          "'knn_votes', 'neighbours', 'nearest', 'best_path'} (LNG votes when lng is on, else kNN).")
      .def("reset", [](PyRecognizer& p) { p.rec->reset(); })
      .def_property_readonly("frames", [](const PyRecognizer& p) { return p.rec->frames(); })
      .def_property_readonly("classes", [](const PyRecognizer& p) { return p.classes.names; })
      .def_property_readonly("radius", [](const PyRecognizer& p) { return p.rec->options().radius; })
      .def_property_readonly("path_radius",
                             [](const PyRecognizer& p) { return p.rec->options().path_radius; });

  py::class_<PyRecognitionResult>(m, "RecognitionResult", "Per-frame votes of a recognised query.")
      .def_property_readonly("classes", [](const PyRecognitionResult& r) { return r.result.classes; })
      .def_property_readonly("seconds", [](const PyRecognitionResult& r) { return r.result.seconds; })
      .def_property_readonly("frames", [](const PyRecognitionResult& r) { return r.result.frames.size(); })
      .def(
          "labels",
          [](const PyRecognitionResult& r, const std::string& method) {
            const rc::Method mm = rc::parse_method(method);
            std::vector<std::string> out;
            for (const auto& f : r.result.frames) {
              const int l = f.votes(mm).label;
              out.push_back(l < 0 ? "unknown" : r.result.classes[static_cast<size_t>(l)]);
            }
            return out;
          },
          py::arg("method") = "lng", "the label of every frame ('unknown' when undecided)")
      .def(
          "votes",
          [](const PyRecognitionResult& r, const std::string& method) {
            const rc::Method mm = rc::parse_method(method);
            const size_t c = r.result.classes.size();
            std::vector<int32_t> v(r.result.frames.size() * c, 0);
            for (size_t i = 0; i < r.result.frames.size(); ++i) {
              const auto& counts = r.result.frames[i].votes(mm).counts;
              for (size_t j = 0; j < counts.size() && j < c; ++j) v[i * c + j] = counts[j];
            }
            return own(std::move(v),
                       {static_cast<py::ssize_t>(r.result.frames.size()), static_cast<py::ssize_t>(c)});
          },
          py::arg("method") = "lng", "(frames, classes) int32 vote counts")
      .def(
          "summary",
          [](const PyRecognitionResult& r, const std::string& method) {
            return r.result.summary(rc::parse_method(method));
          },
          py::arg("method") = "lng", "fraction of frames per label")
      .def(
          "to_json",
          [](const PyRecognitionResult& r, const std::string& method) {
            return json_loads(r.result.to_json(rc::parse_method(method)));
          },
          py::arg("method") = "lng", "the CLI's `recognize --json` output as a dict");

  m.def(
      "recognize",
      [](const qf::FeatureDatabase& db, const PyIndex& idx, const qf::FeatureMatrix& query, int k, int window,
         int s_max, bool allow_zero_step, int min_votes, double margin, bool lng, double radius,
         double path_radius, double gate_quantile, const std::string& exclude, int query_trial_index,
         const std::string& session, const std::string& subject) {
        auto o = recognizer_options(k, window, s_max, allow_zero_step, min_votes, margin, lng, radius,
                                    path_radius, gate_quantile);
        qr::QueryIdentity who;
        if (query_trial_index >= 0)
          who = qr::identity_of(db, query_trial_index);
        else
          who = {-1, session, subject};
        const qr::Exclude ex = qr::parse_exclude(exclude);
        PyRecognitionResult out;
        py::gil_scoped_release release;
        const rc::ClassMap classes = rc::class_map(db);
        const index::RowRanges rows = qr::excluded_rows(db, ex, who);
        set_gate(o, db, idx.index, classes, ex, rows);
        out.result = rc::recognize(db, idx.index, classes, query, o, rows);
        return out;
      },
      py::arg("db"), py::arg("index"), py::arg("query"), py::arg("k") = 256, py::arg("window") = 10,
      py::arg("s_max") = 3, py::arg("allow_zero_step") = rc::RecognizerOptions{}.allow_zero_step,
      py::arg("min_votes") = 1, py::arg("margin") = 0.0, py::arg("lng") = true, py::arg("radius") = 0.0,
      py::arg("path_radius") = 0.0, py::arg("gate_quantile") = 0.99, py::arg("exclude") = "none",
      py::arg("query_trial_index") = -1, py::arg("session") = "", py::arg("subject") = "",
      "Recognises every frame of `query` (a FeatureMatrix of db's feature set and rate) as `quadmotion "
      "recognize` "
      "does: the rows `exclude` removes for the query's identity are skipped and the distance gate is "
      "calibrated "
      "unless radius/path_radius are given or gate_quantile is 0.");

  m.def(
      "calibrate_gate",
      [](const qf::FeatureDatabase& db, const PyIndex& idx, int k, int window, int s_max,
         const std::string& by, double quantile, const py::object& hidden, int stride, int threads) {
        auto o = recognizer_options(k, window, s_max, false, 1, 0, true, 0, 0, quantile);
        const index::RowRanges h = row_ranges(hidden);
        py::gil_scoped_release release;
        const rc::GateRadii g = rc::calibrate_gate(db, idx.index, rc::class_map(db), o, qr::parse_exclude(by),
                                                   quantile, h, stride, threads);
        return std::make_pair(g.radius, g.path_radius);
      },
      py::arg("db"), py::arg("index"), py::arg("k") = 256, py::arg("window") = 10, py::arg("s_max") = 3,
      py::arg("by") = "same-subject", py::arg("quantile") = 0.99, py::arg("hidden") = py::none(),
      py::arg("stride") = 3, py::arg("threads") = 0,
      "The distance gate's (radius, path_radius) from the database alone (recognition.hpp, calibrate_gate).");

  py::class_<PyStream>(m, "StreamFeatures",
                       "Live marker frames at input_fps -> feature frames at feature_fps (backward "
                       "differences: the stream cannot see the next frame).")
      .def(py::init([](const std::string& markerset, const std::string& set, double input_fps,
                       double feature_fps) {
             const qf::FeatureSet fs = qf::parse_feature_set(set);
             return std::make_unique<PyStream>(
                 PyStream{rc::StreamFeatures(resolve_markerset(markerset), fs, input_fps, feature_fps),
                          qf::feature_dim(fs)});
           }),
           py::arg("markerset"), py::arg("set"), py::arg("input_fps"), py::arg("feature_fps"))
      .def_property_readonly(
          "columns", [](const PyStream& p) { return p.stream.columns(); },
          "floats per input frame: the marker set's markers x 3 (mm, Z up)")
      .def_property_readonly("marker_names", [](const PyStream& p) { return p.stream.marker_names(); })
      .def_property_readonly(
          "dim", [](const PyStream& p) { return p.dim; }, "floats per feature frame")
      .def(
          "add",
          [](PyStream& p, const py::object& frame) {
            rc::StreamFeatures& s = p.stream;
            const int fdim = p.dim;
            auto a = float32_array(frame, "StreamFeatures.add(frame)");
            if (a.size() != s.columns())
              throw InvalidArgument("StreamFeatures.add: expected " + std::to_string(s.columns()) +
                                    " values, found " + std::to_string(a.size()));
            py::list out;
            std::vector<std::vector<float>> emitted;
            std::vector<float> f(a.data(), a.data() + a.size());
            s.add(f, [&](const float* feature) { emitted.emplace_back(feature, feature + fdim); });
            for (auto& e : emitted) out.append(own(std::move(e), {fdim}));
            return out;
          },
          py::arg("frame"),
          "Adds the next marker frame (markers x 3 floats); returns the feature frames that became due.")
      .def_property_readonly("input_frames", [](const PyStream& p) { return p.stream.input_frames(); })
      .def_property_readonly("feature_frames", [](const PyStream& p) { return p.stream.feature_frames(); });

  m.def(
      "evaluate_recognition",
      [](const Database& db, const Database* test, const std::string& set, double fps,
         const std::string& markerset, const std::string& methods, const std::string& exclude, int k,
         int window, int s_max, int min_votes, double margin, double gate_quantile,
         std::vector<std::string> drop_classes, int threads) {
        rc::EvalOptions eo;
        eo.recognizer = recognizer_options(k, window, s_max, rc::RecognizerOptions{}.allow_zero_step,
                                           min_votes, margin, true, 0, 0, gate_quantile);
        eo.methods = rc::parse_methods(methods);
        eo.exclude = qr::parse_exclude(exclude);
        eo.drop_classes = std::move(drop_classes);
        std::string error;
        if (!eo.IsValid(&error)) throw InvalidArgument("evaluate_recognition: " + error);
        qf::FeatureOptions fo;
        fo.set = qf::parse_feature_set(set);
        fo.fps = fps;
        fo.markerset = markerset;
        std::string r;
        {
          py::gil_scoped_release release;
          const qf::FeatureDatabase fdb = qf::build_feature_database(db, fo);
          const index::KnnIndex index(fdb.values().data(), fdb.rows(), fdb.dim());
          qf::FeatureDatabase tdb;
          if (test) tdb = qf::build_feature_database(*test, fo);
          r = rc::evaluate(fdb, index, test ? &tdb : nullptr, eo, threads).to_json();
        }
        return json_loads(r);
      },
      py::arg("db"), py::arg("test") = nullptr, py::arg("set") = "vel", py::arg("fps") = 30.0,
      py::arg("markerset") = "", py::arg("methods") = "knn,lng", py::arg("exclude") = "same-trial",
      py::arg("k") = 256, py::arg("window") = 10, py::arg("s_max") = 3, py::arg("min_votes") = 1,
      py::arg("margin") = 0.0, py::arg("gate_quantile") = 0.99,
      py::arg("drop_classes") = std::vector<std::string>{}, py::arg("threads") = 0,
      "Recognition evaluation (`quadmotion eval recognition`): recognition.json as a dict "
      "(docs/recognition.md).");
}

}  // namespace quadmotion::python
