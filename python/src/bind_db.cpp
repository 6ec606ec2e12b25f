// The database (database.hpp), importing files (import.hpp) and the synthetic generator
// (synth.hpp). A Database is one SQLite connection: use it from one thread at a time.
#include <filesystem>

#include "common.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/import.hpp"
#include "quadmotion/synth.hpp"

namespace quadmotion::python {

namespace {

py::dict summary_dict(const db::ImportSummary& s) {
  py::dict d;
  d["file"] = s.file;
  d["trial"] = s.trial;
  d["name"] = s.name;
  d["markerset"] = s.markerset;
  d["subject"] = s.meta.subject;
  d["session"] = s.meta.session;
  d["label"] = s.meta.label;
  d["take"] = s.meta.take;
  d["frames"] = s.frames;
  d["fps"] = s.fps;
  d["source_fps"] = s.source_fps;
  d["markers"] = s.markers;
  d["warnings"] = s.warnings;
  d["gaps_filled"] = s.gaps_filled;
  d["gaps_left"] = s.gaps_left;
  d["samples_filled"] = s.samples_filled;
  d["swaps_fixed"] = s.swaps_fixed;
  d["missing_fraction"] = s.missing_fraction;
  return d;
}

}  // namespace

// Over 80 lines: the module's registrations, one per bound name, read as a table.
void bind_db(py::module_& m) {
  py::class_<TrialInfo>(m, "TrialInfo", "One stored trial's metadata.")
      .def_readonly("id", &TrialInfo::id)
      .def_readonly("name", &TrialInfo::name)
      .def_readonly("subject", &TrialInfo::subject)
      .def_readonly("session", &TrialInfo::session)
      .def_readonly("label", &TrialInfo::label)
      .def_readonly("take", &TrialInfo::take)
      .def_readonly("fps", &TrialInfo::fps)
      .def_readonly("frames", &TrialInfo::frames)
      .def_readonly("markerset", &TrialInfo::markerset)
      .def_readonly("source", &TrialInfo::source)
      .def_readonly("imported_at", &TrialInfo::imported_at)
      .def_readonly("markers", &TrialInfo::markers)
      .def("to_dict",
           [](const TrialInfo& t) {
             py::dict d;
             d["id"] = t.id, d["name"] = t.name, d["subject"] = t.subject, d["session"] = t.session;
             d["label"] = t.label, d["take"] = t.take, d["fps"] = t.fps, d["frames"] = t.frames;
             d["markerset"] = t.markerset, d["source"] = t.source, d["imported_at"] = t.imported_at;
             d["markers"] = t.markers;
             return d;
           })
      .def("__repr__", [](const TrialInfo& t) {
        return "TrialInfo(id=" + std::to_string(t.id) + ", name='" + t.name + "', label='" + t.label + "')";
      });

  py::class_<Annotation>(
      m, "Annotation",
      "Frames [first, last] (inclusive) of one trial: kind cycle, contact, strike, class, ...")
      .def(py::init([](int64_t trial, int64_t first, int64_t last, std::string kind, std::string label,
                       std::string source) {
             Annotation a;
             a.trial = trial, a.first = first, a.last = last;
             a.kind = std::move(kind), a.label = std::move(label), a.source = std::move(source);
             return a;
           }),
           py::arg("trial"), py::arg("first"), py::arg("last"), py::arg("kind"), py::arg("label") = "",
           py::arg("source") = "user")
      .def_readonly("id", &Annotation::id)
      .def_readwrite("trial", &Annotation::trial)
      .def_readwrite("first", &Annotation::first)
      .def_readwrite("last", &Annotation::last)
      .def_readwrite("kind", &Annotation::kind)
      .def_readwrite("label", &Annotation::label)
      .def_readwrite("source", &Annotation::source)
      .def("__repr__", [](const Annotation& a) {
        return "Annotation(trial=" + std::to_string(a.trial) + ", " + std::to_string(a.first) + "-" +
               std::to_string(a.last) + ", kind='" + a.kind + "', label='" + a.label + "')";
      });

  py::class_<Database>(m, "Database",
                       "The motion database: one SQLite file of trials, motion data and annotations. One "
                       "connection: use it from one thread at a time.")
      .def_static(
          "create", [](const std::string& p, bool overwrite) { return Database::create(p, overwrite); },
          py::arg("path"), py::arg("overwrite") = false, "Creates a new database file.")
      .def_static(
          "open", [](const std::string& p, bool read_only) { return Database::open(p, read_only); },
          py::arg("path"), py::arg("read_only") = false, "Opens an existing database file.")
      .def_property_readonly("path", [](const Database& d) { return d.path().string(); })
      .def("add_trial", &Database::add_trial, py::arg("motion"), py::arg("markerset"),
           "Adds a motion as a trial (its own transaction); returns the trial id.")
      .def("update_trial_data", &Database::update_trial_data, py::arg("id"), py::arg("motion"))
      .def("remove_trial", &Database::remove_trial, py::arg("id"))
      .def("trials", &Database::trials, "every trial's TrialInfo, in id order")
      .def("trial", &Database::trial, py::arg("id"))
      .def("find_trial", &Database::find_trial, py::arg("id_or_name"), "TrialInfo by id or name, or None")
      .def("load", &Database::load, py::arg("id"), GilRelease(), "the trial's Motion")
      .def("total_frames", &Database::total_frames)
      .def("add_annotations", &Database::add_annotations, py::arg("annotations"))
      .def("annotations", &Database::annotations, py::arg("trial"), py::arg("kind") = "")
      .def("all_annotations", &Database::all_annotations, py::arg("kind") = "")
      .def("remove_annotations", &Database::remove_annotations, py::arg("trial"), py::arg("kind"),
           py::arg("source") = "")
      .def("set_meta", &Database::set_meta, py::arg("key"), py::arg("value"))
      .def("meta", &Database::meta, py::arg("key"))
      .def("__enter__", [](py::object self) { return self; })
      .def("__exit__", [](Database&, py::args) { return false; })
      .def("__len__", [](const Database& d) { return d.trials().size(); })
      .def("__repr__", [](const Database& d) { return "Database('" + d.path().string() + "')"; });

  m.def(
      "import_files",
      [](Database& db, const std::vector<std::string>& files, const std::string& markerset,
         const std::string& meta_from_name, const std::string& format, double fps, double resample_hz,
         double max_gap_seconds, bool fix_swaps, const std::string& subject, const std::string& session,
         const std::string& label, const std::string& take) {
        db::ImportOptions o;
        o.format = io::parse_format(format);
        o.markerset = markerset;
        o.meta_from_name = meta_from_name;
        o.fps = fps;
        o.resample_hz = resample_hz;
        o.max_gap_seconds = max_gap_seconds;
        o.fix_swaps = fix_swaps;
        o.subject = subject, o.session = session, o.label = label, o.take = take;
        std::string error;
        if (!o.IsValid(&error)) throw InvalidArgument("import: " + error);
        std::vector<std::filesystem::path> paths(files.begin(), files.end());
        std::vector<db::ImportSummary> s;
        {
          py::gil_scoped_release release;
          s = db::import_files(db, paths, o);
        }
        py::list out;
        for (const auto& x : s) out.append(summary_dict(x));
        return out;
      },
      py::arg("db"), py::arg("files"), py::arg("markerset") = "", py::arg("meta_from_name") = "",
      py::arg("format") = "auto", py::arg("fps") = 0.0, py::arg("resample_hz") = 0.0,
      py::arg("max_gap_seconds") = 0.1, py::arg("fix_swaps") = false, py::arg("subject") = "",
      py::arg("session") = "", py::arg("label") = "", py::arg("take") = "",
      "Imports files in one transaction (all or nothing), as `quadmotion db import`; returns one summary "
      "dict per "
      "file. `meta_from_name` is a template such as '{subject}_{session}_{label}{take}_kinematics'.");

  m.def(
      "synth_database",
      [](const std::string& path, int horses, std::vector<std::string> gaits, int trials, double seconds,
         double fps, uint64_t seed, const std::string& markerset, double noise_mm, double gaps,
         const std::string& session, bool overwrite) {
        synth::SynthOptions o;
        o.horses = horses;
        o.gaits.clear();
        for (const auto& g : gaits) o.gaits.push_back(synth::parse_gait(g));
        o.trials = trials, o.seconds = seconds, o.fps = fps, o.seed = seed, o.markerset = markerset;
        o.noise_mm = noise_mm, o.gaps = gaps, o.session = session;
        std::string error;
        if (!o.IsValid(&error)) throw InvalidArgument("synth: " + error);
        synth::SynthSummary s;
        {
          py::gil_scoped_release release;
          s = synth::create_database(o, path, overwrite, false);
        }
        return json_loads(s.to_json());
      },
      py::arg("path"), py::arg("horses") = 5, py::arg("gaits") = std::vector<std::string>{"walk", "trot"},
      py::arg("trials") = 3, py::arg("seconds") = 10.0, py::arg("fps") = 120.0, py::arg("seed") = 1,
      py::arg("markerset") = "horse14", py::arg("noise_mm") = 0.0, py::arg("gaps") = 0.0,
      py::arg("session") = "S1", py::arg("overwrite") = false,
      "Creates a synthetic database (as `quadmotion synth`); returns the summary dict.");
  m.def(
      "synth_trial",
      [](int horse, const std::string& gait, int take, double seconds, double fps, uint64_t seed,
         const std::string& markerset) {
        synth::SynthOptions o;
        o.seconds = seconds, o.fps = fps, o.seed = seed, o.markerset = markerset;
        return synth::generate_trial(o, horse, synth::parse_gait(gait), take).motion;
      },
      py::arg("horse") = 0, py::arg("gait") = "walk", py::arg("take") = 1, py::arg("seconds") = 10.0,
      py::arg("fps") = 120.0, py::arg("seed") = 1, py::arg("markerset") = "horse14", GilRelease(),
      "One synthetic trial's Motion (horse 0-based, take 1-based).");
}

}  // namespace quadmotion::python
