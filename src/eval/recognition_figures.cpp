// The per-frame vote figures of the recognition evaluation (the paper's figures 4 and 5).
// Kept apart from the evaluation so that code which never draws does not need gnuplot.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "quadmotion/eval/recognition.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::eval {

using recognition::Method;
using recognition::Votes;

namespace {

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

// Frames on x, classes on y, votes as grey from white (0) to black (the most votes a frame
// gave one class once paths span the whole window; the first w - 1 frames vote through
// shorter paths, up to k like plain kNN, and show black. LNG voting has far fewer voters
// than k later on, so a k scale would leave its figure nearly blank); the number of voters
// (neighbours or LNG paths) as a red line on the right axis, scaled to its maximum. The plot
// ends at 80 % of the width so that the right axis label and the colour bar do not overlap.
std::string vote_figure_script(const QueryTrace& trace, const std::vector<std::string>& classes, Method m,
                               int k, int window) {
  const int n = static_cast<int>(trace.frames.size());
  const int c = static_cast<int>(classes.size());
  const recognition::MethodInfo& info = recognition::method_info(m);
  const int full_from = info.uses_graph && window > 1 && n >= window ? window - 1 : 0;
  int most_votes = 1, most_voters = 1;
  for (int f = 0; f < n; ++f) {
    const Votes& v = trace.frames[static_cast<size_t>(f)].votes(m);
    if (f >= full_from)
      for (int count : v.counts) most_votes = std::max(most_votes, static_cast<int>(count));
    most_voters = std::max(most_voters, static_cast<int>(v.voters));
  }
  std::string s;
  char buf[256];
  const std::string what = std::string(info.title) + " voting (k = " + std::to_string(k) +
                           (info.uses_graph ? ", w = " + std::to_string(window) : std::string()) + ")";
  s += "set title " + quoted(what + ": " + trace.label + " query " + trace.trial) + " noenhanced\n";
  s += "set xlabel \"frame\"\nset ylabel \"class\"\nset cblabel \"votes\"\n";
  std::snprintf(buf, sizeof buf, "set xrange [-0.5:%g]\nset yrange [-0.5:%g]\nset cbrange [0:%d]\n", n - 0.5,
                c - 0.5, most_votes);
  s += buf;
  s += "set palette defined (0 \"white\", 1 \"black\")\nset ytics (";
  for (int i = 0; i < c; ++i)
    s += (i ? ", " : "") + quoted(classes[static_cast<size_t>(i)]) + " " + std::to_string(i);
  s += ")\nset y2label \"voters (red line)\" textcolor rgb \"#d62728\"\nset y2tics\n";
  std::snprintf(buf, sizeof buf, "set y2range [0:%d]\n", static_cast<int>(std::ceil(most_voters * 1.1)));
  s += buf;
  s += "set lmargin at screen 0.1\nset rmargin at screen 0.8\n";
  s += "set colorbox user origin screen 0.885,0.2 size screen 0.018,0.62\n";
  s += "unset key\n";
  s += "plot '-' using 1:2:3 with image notitle, '-' using 1:2 axes x1y2 with lines lw 2 lc rgb \"#d62728\" "
       "notitle\n";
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

void write_recognition_figures(RecognitionEvaluation& result, const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  result.figures.clear();
  for (const QueryTrace& t : result.traces) {
    if (t.frames.empty()) continue;
    for (const MethodEval& me : result.methods) {
      const recognition::MethodInfo& info = recognition::method_info(me.method);
      const std::string stem = std::string(info.figure) + "_" + info.name + "_" + t.label;
      report::gnuplot(vote_figure_script(t, result.classes, me.method, result.recognizer.k,
                                         result.recognizer.graph.window),
                      dir / stem, 900, 360);
      result.figures.push_back(stem + ".svg");
    }
  }
}

}  // namespace quadmotion::eval
