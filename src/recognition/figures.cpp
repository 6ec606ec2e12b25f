// The per-frame vote figures (the paper's figures 4 and 5) and the demo's report step. Kept
// apart from the evaluation so that code which never draws does not need gnuplot.
#include <cstdio>
#include <fstream>

#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/recognition.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::recognition {

namespace {

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

// Frames on x, classes on y, votes as grey from white (0) to black (k); the number of
// voters (neighbours or LNG paths) as a line on the right axis.
std::string vote_figure_script(const QueryTrace& trace, const std::vector<std::string>& classes, Method m,
                               int k, int window) {
  const int n = static_cast<int>(trace.frames.size());
  const int c = static_cast<int>(classes.size());
  std::string s;
  char buf[256];
  const std::string what =
      m == Method::kKnn ? "kNN voting (k = " + std::to_string(k) + ")"
                        : "LNG voting (k = " + std::to_string(k) + ", w = " + std::to_string(window) + ")";
  s += "set title " + quoted(what + ": " + trace.label + " query " + trace.trial) + " noenhanced\n";
  s += "set xlabel \"frame\"\nset ylabel \"class\"\nset cblabel \"votes\"\n";
  std::snprintf(buf, sizeof buf, "set xrange [-0.5:%g]\nset yrange [-0.5:%g]\nset cbrange [0:%d]\n", n - 0.5,
                c - 0.5, k);
  s += buf;
  s += "set palette defined (0 \"white\", 1 \"black\")\nset ytics (";
  for (int i = 0; i < c; ++i)
    s += (i ? ", " : "") + quoted(classes[static_cast<size_t>(i)]) + " " + std::to_string(i);
  s += ")\nset y2label \"voters\"\nset y2tics\n";
  std::snprintf(buf, sizeof buf, "set y2range [0:%d]\nset colorbox user origin 0.9,0.15 size 0.02,0.7\n", k);
  s += buf;
  s += "set rmargin 16\nset key top left opaque\n";
  s += "plot '-' using 1:2:3 with image notitle, '-' using 1:2 axes x1y2 with lines lw 2 lc rgb \"#d62728\" "
       "title \"voters\"\n";
  for (int f = 0; f < n; ++f) {
    const Votes& v = trace.frames[static_cast<size_t>(f)].votes(m);
    for (int i = 0; i < c; ++i) {
      const int count = i < static_cast<int>(v.counts.size()) ? v.counts[static_cast<size_t>(i)] : 0;
      s += std::to_string(f) + " " + std::to_string(i) + " " + std::to_string(count) + "\n";
    }
  }
  s += "e\n";
  for (int f = 0; f < n; ++f)
    s +=
        std::to_string(f) + " " + std::to_string(trace.frames[static_cast<size_t>(f)].votes(m).voters) + "\n";
  s += "e\n";
  return s;
}

}  // namespace

void write_figures(EvalResult& result, const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  result.figures.clear();
  for (const QueryTrace& t : result.traces) {
    if (t.frames.empty()) continue;
    for (const MethodEval& me : result.methods) {
      const std::string stem = std::string(me.method == Method::kKnn ? "fig4_knn_" : "fig5_lng_") + t.label;
      report::gnuplot(
          vote_figure_script(t, result.classes, me.method, result.recognizer.k, result.recognizer.window),
          dir / stem, 900, 360);
      result.figures.push_back(stem + ".svg");
    }
  }
}

EvalResult run_demo_evaluation(const Database& db, const std::filesystem::path& dir,
                               const std::string& figure_prefix, report::HtmlReport& report,
                               const EvalOptions& options) {
  features::FeatureOptions fo;
  fo.set = features::FeatureSet::kVel;  // the recognition default (docs/recognition.md)
  fo.fps = 30.0;
  const features::FeatureDatabase fdb = features::build_feature_database(db, fo);
  const index::KnnIndex index(fdb.values().data(), fdb.rows(), fdb.dim());
  EvalResult result = evaluate(fdb, index, nullptr, options, 0);
  write_figures(result, dir);
  {
    std::ofstream json(dir / "recognition.json");
    json << result.to_json() << "\n";
    if (!json) throw Error("quadmotion: cannot write " + (dir / "recognition.json").string());
  }
  report.add_heading("Action recognition");
  report.add_paragraph(
      "Per-frame gait recognition (the paper's section 7.2): kNN voting lets the k nearest database frames "
      "vote for their trial's class; LNG voting counts only the end poses of lazy-neighbourhood-graph paths "
      "that reach back over the window. Queries never see their own " +
      std::string(result.split == "subject" ? "horse" : result.split) + ".");
  const auto tables = result.tables();
  if (!tables.empty()) report.add_table(tables.front());
  if (tables.size() > 1) report.add_table(tables[1]);
  for (const std::string& f : result.figures)
    report.add_figure(
        figure_prefix + f,
        f.rfind("fig4", 0) == 0
            ? "kNN voting per frame (white = no vote, black = k votes), like the paper's figure 4"
            : "LNG voting per frame, like the paper's figure 5; the line is the number of voting paths");
  return result;
}

}  // namespace quadmotion::recognition
