// Cross-validation of the recognition defaults on the stand-ins for data from elsewhere
// (docs/recognition.md, "Stand-ins for data from elsewhere"). Not a timing benchmark: it
// prints one table row per (condition, configuration) with the frames correct, unknown and
// wrong per method, and for open-set conditions the dropped class's unknown rate.
//
// Conditions (each a query never sees its own trial, session, subject or clip):
//   vhdc      one VHDC session as the database, the other as queries, both directions
//   dog       the MANN dog joint clips, leave one clip out (walk, run, turn, pace, trot)
//   synth     the synthetic default (5 horses, walk + trot), leave one horse out
//   six       six synthetic gaits, leave one horse out
//   open-G    six gaits, G dropped from the database (its frames should be unknown)
// Each may be time-scaled (suffix @0.8: the query plays 0.8x as fast, i.e. a slower walk of
// the same poses; @1.25 faster), which stands for a new animal or session at another speed.
//
// Usage: recognition_cv [--conditions vhdc,dog,...] [--configs NAME,...] [--threads N]
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "quadmotion/eval/recognition.hpp"
#include "quadmotion/features.hpp"
#include "quadmotion/import.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/recognition.hpp"
#include "quadmotion/synth.hpp"

namespace qm = quadmotion;
using qm::eval::RecognitionEvaluation;
using qm::eval::RecognitionOptions;
using qm::features::FeatureDatabase;
using qm::recognition::Method;

namespace {

const std::filesystem::path kShared = QUADMOTION_SHARED_DATA;

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

struct Source {
  std::vector<qm::Motion> motions;
  qm::MarkerSet markerset;
  qm::retrieval::Exclude exclude = qm::retrieval::Exclude::kSameSession;
};

Source vhdc() {
  Source s;
  const auto dir = kShared / "horse-vhdc";
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".csv" && e.path().stem().string().find("_kinematics") != std::string::npos)
      files.push_back(e.path());
  std::sort(files.begin(), files.end());
  qm::db::ImportOptions io;
  io.markerset = "horse-vhdc";
  io.meta_from_name = "{subject}_{session}_{label}{take}_kinematics";
  io.fix_swaps = true;
  for (const auto& f : files) s.motions.push_back(qm::db::prepare_file(f, io).motion);
  s.markerset = qm::builtin_markerset("horse-vhdc");
  s.exclude = qm::retrieval::Exclude::kSameSession;
  return s;
}

// The dog clips; the subject is the clip name, so that leaving the subject out leaves the
// clip out (the clips hold one dog; its session is empty, as an import would leave it).
Source dog() {
  Source s;
  const auto dir = kShared / "dog-mann" / "joints";
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    // The walk, run and turn clips, as `db import --meta-from-name dog_{label}{take}_joint_pos`
    // takes them (dog_pace and dog_trot have no take number).
    if (e.path().string().ends_with("_joint_pos.txt") &&
        std::isdigit(
            static_cast<unsigned char>(e.path().stem().string()[e.path().stem().string().size() - 11])))
      files.push_back(e.path());
  std::sort(files.begin(), files.end());
  qm::db::ImportOptions io;
  io.markerset = "dog-mann";
  for (const auto& f : files) {
    // dog_<label><take>_joint_pos: the label is the name without its digits (dog_pace has none).
    std::string label = f.stem().string().substr(4);
    label = label.substr(0, label.find("_joint_pos"));
    while (!label.empty() && std::isdigit(static_cast<unsigned char>(label.back()))) label.pop_back();
    io.label = label;
    qm::Motion m = qm::db::prepare_file(f, io).motion;
    m.meta.subject = f.stem().string();
    s.motions.push_back(std::move(m));
  }
  s.markerset = qm::builtin_markerset("dog-mann");
  s.exclude = qm::retrieval::Exclude::kSameSubject;
  return s;
}

Source synthetic(bool six) {
  Source s;
  qm::synth::SynthOptions o;
  if (six) o.gaits = qm::synth::all_gaits();
  for (int h = 0; h < o.horses; ++h)
    for (qm::synth::Gait g : o.gaits)
      for (int take = 1; take <= o.trials; ++take)
        s.motions.push_back(qm::synth::generate_trial(o, h, g, take).motion);
  // One session per horse, so that the gate's calibration (which leaves sessions out for a
  // test database) leaves horses out, as `eval recognition --split subject` does.
  for (auto& m : s.motions) m.meta.session = m.meta.subject;
  s.markerset = qm::builtin_markerset(o.markerset);
  s.exclude = qm::retrieval::Exclude::kSameSubject;
  return s;
}

struct Config {
  std::string name;
  std::function<void(RecognitionOptions&)> apply;
};

// The configurations compared (docs/recognition.md, "Decisions"); each changes
// one setting of the defaults (or sets it to an absolute value: warp*, w*), except "paper"
// (the one-sided gate without zero steps or time-warp bound) and the combinations.
std::vector<Config> configs() {
  using O = RecognitionOptions;
  return {
      {"defaults", [](O&) {}},
      {"paper",
       [](O& o) {
         o.recognizer.gate_novel_quantile = 0;
         o.recognizer.graph.allow_zero_step = false;
         o.recognizer.max_warp = 0;
       }},
      {"nowarp", [](O& o) { o.recognizer.max_warp = 0; }},
      {"onesided", [](O& o) { o.recognizer.gate_novel_quantile = 0; }},
      {"nozero", [](O& o) { o.recognizer.graph.allow_zero_step = false; }},
      {"nogate", [](O& o) { o.recognizer.gate_quantile = 0; }},
      {"gap1", [](O& o) { o.recognizer.graph.max_gap = 1; }},
      {"gap2", [](O& o) { o.recognizer.graph.max_gap = 2; }},
      {"distinct", [](O& o) { o.recognizer.distinct_paths = true; }},
      {"gap2-distinct",
       [](O& o) {
         o.recognizer.graph.max_gap = 2;
         o.recognizer.distinct_paths = true;
       }},
      {"frac0.5", [](O& o) { o.recognizer.path_fraction = 0.5; }},
      {"mix0.3", [](O& o) { o.recognizer.gate_mix = 0.3; }},
      {"mix0.7", [](O& o) { o.recognizer.gate_mix = 0.7; }},
      {"nq0.05", [](O& o) { o.recognizer.gate_novel_quantile = 0.05; }},
      {"nq0.25", [](O& o) { o.recognizer.gate_novel_quantile = 0.25; }},
      {"k512", [](O& o) { o.recognizer.k = 512; }},
      {"warp1.4", [](O& o) { o.recognizer.max_warp = 1.4; }},
      {"warp1.6", [](O& o) { o.recognizer.max_warp = 1.6; }},
      {"warp2", [](O& o) { o.recognizer.max_warp = 2.0; }},
      {"warp1.3", [](O& o) { o.recognizer.max_warp = 1.3; }},
      {"w15-warp1.6",
       [](O& o) {
         o.recognizer.graph.window = 15;
         o.recognizer.max_warp = 1.6;
       }},
      {"w20-warp1.6",
       [](O& o) {
         o.recognizer.graph.window = 20;
         o.recognizer.max_warp = 1.6;
       }},
      {"w20", [](O& o) { o.recognizer.graph.window = 20; }},
      {"warp1.6-distinct",
       [](O& o) {
         o.recognizer.max_warp = 1.6;
         o.recognizer.distinct_paths = true;
       }},
      {"warp1.6-gap2-distinct",
       [](O& o) {
         o.recognizer.max_warp = 1.6;
         o.recognizer.graph.max_gap = 2;
         o.recognizer.distinct_paths = true;
       }},
      {"warp1.3-gap2-distinct",
       [](O& o) {
         o.recognizer.max_warp = 1.3;
         o.recognizer.graph.max_gap = 2;
         o.recognizer.distinct_paths = true;
       }},
      {"warp1.6-gap1",
       [](O& o) {
         o.recognizer.max_warp = 1.6;
         o.recognizer.graph.max_gap = 1;
       }},
      {"slack0.1", [](O& o) { o.recognizer.path_slack = 0.1; }},
      {"slack0.25", [](O& o) { o.recognizer.path_slack = 0.25; }},
      {"slack0.5", [](O& o) { o.recognizer.path_slack = 0.5; }},
  };
}

void run(const std::string& condition, const Config& config, int threads) {
  std::string base = condition;
  double scale = 1.0;
  if (auto at = condition.find('@'); at != std::string::npos) {
    base = condition.substr(0, at);
    scale = std::stod(condition.substr(at + 1));
  }
  std::string dropped;
  if (base.starts_with("open-")) dropped = base.substr(5);
  static std::map<std::string, Source> cache;
  const std::string src_name = base.starts_with("open-") ? "six" : base;
  if (!cache.count(src_name)) {
    if (src_name == "vhdc")
      cache[src_name] = vhdc();
    else if (src_name == "dog")
      cache[src_name] = dog();
    else if (src_name == "synth")
      cache[src_name] = synthetic(false);
    else if (src_name == "six")
      cache[src_name] = synthetic(true);
    else {
      std::fprintf(stderr, "unknown condition %s\n", condition.c_str());
      return;
    }
  }
  const Source& src = cache[src_name];
  qm::features::FeatureOptions fo;
  fo.set = qm::features::FeatureSet::kVel;
  fo.fps = 30.0;
  const FeatureDatabase db = qm::features::build_feature_database(src.motions, src.markerset, fo);
  std::vector<qm::Motion> scaled = src.motions;
  for (auto& m : scaled) m.fps *= scale;
  const FeatureDatabase test = qm::features::build_feature_database(scaled, src.markerset, fo);
  const qm::index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  RecognitionOptions o;
  o.exclude = src.exclude;
  if (!dropped.empty()) o.drop_classes = {dropped};
  config.apply(o);
  // A test database is searched with its session or subject left out (it holds the same
  // recordings); the gate then leaves out sessions, as `recognize` does for a new session.
  const RecognitionEvaluation r = qm::eval::evaluate_recognition(db, index, &test, o, threads);
  for (const auto& me : r.methods) {
    std::printf("%-14s %-10s %-4s known %6.2f%% unk %6.2f%% wrong %6.2f%%", condition.c_str(),
                config.name.c_str(), qm::recognition::method_name(me.method).c_str(),
                100 * me.known.accuracy(), 100 * me.known.unknown_rate(),
                me.known.frames ? 100.0 * me.known.wrong / me.known.frames : 0.0);
    if (me.novel.frames) std::printf("  novel-unknown %6.2f%%", 100 * me.novel.unknown_rate());
    // The worst query group (held-out horse, clip or session direction).
    double worst = 1;
    std::string worst_group;
    for (const auto& [g, s] : me.groups)
      if (s.frames && s.accuracy() < worst) worst = s.accuracy(), worst_group = g;
    std::printf("  worst %s %.2f%%", worst_group.c_str(), 100 * worst);
    // Per class of the queries (known classes).
    for (size_t c = 0; c < r.query_classes.size(); ++c)
      if (me.per_class[c].frames)
        std::printf(
            "  %s %.1f", r.query_classes[c].c_str(),
            100 * (c < r.classes.size() ? me.per_class[c].accuracy() : me.per_class[c].unknown_rate()));
    std::printf("  voters %.1f\n", me.mean_voters);
    if (std::getenv("CV_CONFUSION"))
      for (size_t c = 0; c < r.query_classes.size(); ++c) {
        std::printf("      %-8s ->", r.query_classes[c].c_str());
        for (size_t d = 0; d < me.confusion[c].size(); ++d)
          std::printf(" %s %lld", d < r.classes.size() ? r.classes[d].c_str() : "unknown",
                      static_cast<long long>(me.confusion[c][d]));
        std::printf("\n");
      }
  }
  for (const auto& [g, rad] : r.radius) {
    const auto& gs = r.gates.at(g);
    std::printf("    gate %s: knn %.1f (known %.1f novel %.1f), path %.1f (known %.1f novel %.1f)\n",
                g.c_str(), gs.radius, gs.known_radius, gs.novel_radius, rad, gs.known_path_radius,
                gs.novel_path_radius);
  }
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> conditions = {"vhdc",    "vhdc@0.8",  "vhdc@1.25", "dog",
                                         "dog@0.8", "dog@1.25",  "synth",     "synth@0.8",
                                         "six",     "open-tolt", "open-walk", "open-trot"};
  std::vector<std::string> config_names;
  int threads = 2;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--conditions") && i + 1 < argc)
      conditions = split(argv[++i]);
    else if (!std::strcmp(argv[i], "--configs") && i + 1 < argc)
      config_names = split(argv[++i]);
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      threads = std::stoi(argv[++i]);
  }
  const auto all = configs();
  for (const auto& c : conditions)
    for (const auto& cfg : all)
      if (config_names.empty() ||
          std::find(config_names.begin(), config_names.end(), cfg.name) != config_names.end())
        run(c, cfg, threads);
}
