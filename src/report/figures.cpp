// gnuplot scripts for figures of motion: side-view stick figures and Hildebrand gait graphs.
// The scripts carry their data inline (datablocks), so report::gnuplot can render them to
// SVG and PNG without temporary data files.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "quadmotion/error.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::report {
namespace {

// A label for a single-quoted gnuplot string in enhanced text mode: quotes doubled, and the
// enhanced-mode control characters escaped so that trial names like H1_walk_1 print as written.
std::string gp_text(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\'')
      out += "''";
    else if (c == '_' || c == '^' || c == '{' || c == '}' || c == '@' || c == '&' || c == '~')
      out += std::string("\\") + c;
    else
      out += c;
  }
  return out;
}

enum class Side { kMid, kLeft, kRight };

Side side_of(const std::string& name) {
  auto ends = [&](const char* suf) {
    const size_t n = std::char_traits<char>::length(suf);
    return name.size() >= n && name.compare(name.size() - n, n, suf) == 0;
  };
  if (name.find("FL") != std::string::npos || name.find("HL") != std::string::npos || ends("L") ||
      name.find("Left") != std::string::npos)
    return Side::kLeft;
  if (name.find("FR") != std::string::npos || name.find("HR") != std::string::npos || ends("R") ||
      name.find("Right") != std::string::npos)
    return Side::kRight;
  return Side::kMid;
}

// Where one frame goes on the page: x_page = sign * (x - centre) + offset.
struct Placement {
  double centre = 0, sign = 1, offset = 0;
  double x(const float* p) const { return sign * (p[0] - centre) + offset; }
};

// The frame's root marker X, or the centroid of its present markers without one (a 2D input).
double frame_centre(const Motion& m, int64_t f, int root) {
  if (root >= 0 && m.present(f, root)) return m.at(f, root)[0];
  double sum = 0;
  int n = 0;
  for (int k = 0; k < m.num_markers(); ++k)
    if (m.present(f, k)) {
      sum += m.at(f, k)[0];
      ++n;
    }
  return n ? sum / n : 0.0;
}

// The edges of one frame as gnuplot line segments into blocks[side] (side_of the edge).
void frame_edges(const Motion& m, int64_t f, const Placement& at,
                 const std::vector<std::pair<std::string, std::string>>& edges, std::string blocks[3]) {
  for (const auto& [a, b] : edges) {
    const int ia = m.marker_index(a), ib = m.marker_index(b);
    if (ia < 0 || ib < 0 || !m.present(f, ia) || !m.present(f, ib)) continue;
    Side sd = side_of(a);
    if (sd == Side::kMid) sd = side_of(b);
    blocks[static_cast<int>(sd)] += fmt::format("{:.1f} {:.1f}\n{:.1f} {:.1f}\n\n", at.x(m.at(f, ia)),
                                                m.at(f, ia)[2], at.x(m.at(f, ib)), m.at(f, ib)[2]);
  }
}

// A datablock; an empty one gets a segment far outside every range, so that its line still
// has a legend entry but draws nothing (a point at the origin would be a stray mark).
std::string datablock(const std::string& name, const std::string& data) {
  return "$" + name + " << EOD\n" + (data.empty() ? std::string("1e9 1e9\n1e9 1e9\n") : data) + "EOD\n";
}

}  // namespace

// One multiplot row per panel: the frames' horizontal extent sets the spacing, then the
// datablocks (edges by side, the truth, the markers), frame labels, and one plot command
// whose colours the legend above the first row names. Long because the extent must be known
// before any frame is placed and the plot line depends on the panel's side and truth.
std::string stick_figure_script(const std::vector<StickPanel>& panels,
                                const std::vector<std::pair<std::string, std::string>>& edges,
                                const std::string& root) {
  if (panels.empty()) throw InvalidArgument("stick_figure_script: no panels");
  // The legend sits above the first row, so it lists the truth when any row has one.
  bool any_truth = false;
  for (const auto& panel : panels) any_truth = any_truth || panel.truth;
  std::string s;
  s += "set multiplot layout " + std::to_string(panels.size()) + ",1\n";
  s += "unset key\nset border 0\nunset xtics\nunset ytics\nset size ratio -1\n";
  s += "set lmargin 1\nset rmargin 1\nset tmargin 2.6\nset bmargin 0.4\n";
  for (size_t p = 0; p < panels.size(); ++p) {
    const auto& panel = panels[p];
    const Motion* m = panel.motion;
    if (!m) throw InvalidArgument("stick_figure_script: panel without a motion");
    const Motion* truth = panel.truth;
    if (truth && truth->num_frames < m->num_frames)
      throw InvalidArgument("stick_figure_script: the ground truth has fewer frames than the motion");
    const int r = m->marker_index(root);
    const double sign = panel.from_left ? -1.0 : 1.0;
    // Horizontal extent of the figure relative to its centre, for spacing.
    double lo = 1e300, hi = -1e300, ztop = 0;
    for (int64_t f : panel.frames) {
      if (f < 0 || f >= m->num_frames) throw InvalidArgument("stick_figure_script: frame out of range");
      const Placement at{frame_centre(*m, f, r), sign, 0};
      for (const Motion* mm : {m, truth}) {
        if (!mm) continue;
        for (int k = 0; k < mm->num_markers(); ++k)
          if (mm->present(f, k)) {
            lo = std::min(lo, at.x(mm->at(f, k)));
            hi = std::max(hi, at.x(mm->at(f, k)));
            ztop = std::max(ztop, static_cast<double>(mm->at(f, k)[2]));
          }
      }
    }
    if (lo > hi) lo = -1000, hi = 1000;
    const double spacing = panel.spacing_mm > 0 ? panel.spacing_mm : (hi - lo) + 350.0;
    // Room above the tallest marker for the frame labels, clear of the drawing.
    const double headroom = std::max(150.0, 0.25 * ztop);
    std::string blocks[3], truth_block, points, labels;
    for (size_t i = 0; i < panel.frames.size(); ++i) {
      const int64_t f = panel.frames[i];
      const Placement at{frame_centre(*m, f, r), sign, static_cast<double>(i) * spacing};
      frame_edges(*m, f, at, edges, blocks);
      if (truth) {
        std::string tb[3];
        frame_edges(*truth, f, at, edges, tb);
        truth_block += tb[0] + tb[1] + tb[2];
      }
      for (int k = 0; k < m->num_markers(); ++k)
        if (m->present(f, k)) points += fmt::format("{:.1f} {:.1f}\n", at.x(m->at(f, k)), m->at(f, k)[2]);
      labels += fmt::format("set label {} 'frame {}' at {:.0f},{:.0f} center\n", i + 1,
                            f + panel.frame_offset, at.offset + 0.5 * (lo + hi), ztop + headroom / 2);
    }
    const double x0 = lo - 150,
                 x1 = (panel.frames.empty() ? 0 : (panel.frames.size() - 1) * spacing) + hi + 150;
    const std::string tag = std::to_string(p);
    const char* names[3] = {"M", "L", "R"};
    for (int k = 0; k < 3; ++k) s += datablock("e" + tag + names[k], blocks[k]);
    s += datablock("p" + tag, points);
    if (any_truth) s += datablock("t" + tag, truth_block);
    s += "set title '" + gp_text(panel.title) + "'\n";
    s += fmt::format("set xrange [{:.0f}:{:.0f}]\nset yrange [-60:{:.0f}]\n", x0, x1, ztop + headroom);
    s += "unset label\n" + labels;
    s += fmt::format("unset arrow\nset arrow 1 from {:.0f},0 to {:.0f},0 nohead lc rgb '#999999' lw 1\n", x0,
                     x1);
    // The legend once, above the first row, from key entries (independent of the row's data:
    // gnuplot leaves out the entry of a series without a point in range); later rows use the
    // same colours.
    s += p == 0 ? "set key outside top center horizontal samplen 3 spacing 1.1\nset tmargin 4\n"
                : "unset key\nset tmargin 2.6\n";
    const char *kLeft = "lc rgb '#c0392b' lw 2.5", *kRight = "lc rgb '#2e6fba' lw 2.5",
               *kMid = "lc rgb '#222222' lw 3", *kTruth = "lc rgb '#8c8c8c' lw 2 dt 2";
    // The side facing the viewer is drawn last (in front).
    const std::string left = "$e" + tag + "L with lines " + kLeft + " notitle";
    const std::string right = "$e" + tag + "R with lines " + kRight + " notitle";
    const std::string mid = "$e" + tag + "M with lines " + kMid + " notitle";
    std::string plot = "plot ";
    if (any_truth) plot += "$t" + tag + " with lines " + kTruth + " notitle, ";
    plot += (panel.from_left ? right : left) + ", " + mid + ", " + (panel.from_left ? left : right);
    plot += ", $p" + tag + " with points pt 7 ps 0.45 lc rgb '#000000' notitle";
    if (p == 0) {
      plot += fmt::format(
          ", keyentry with lines {} title 'left limbs (near side)', keyentry with lines {} title 'trunk, "
          "neck, head', keyentry with lines {} title 'right limbs (off side)'",
          kLeft, kMid, kRight);
      if (any_truth) plot += fmt::format(", keyentry with lines {} title 'ground truth'", kTruth);
    }
    plot += "\n";
    s += plot;
  }
  s += "unset multiplot\n";
  return s;
}

std::string footfall_script(const std::vector<Footfall>& panels) {
  if (panels.empty()) throw InvalidArgument("footfall_script: no panels");
  std::string s;
  s += "set multiplot layout " + std::to_string(panels.size()) + ",1\n";
  s += "unset key\nset ytics ('LH' 4, 'LF' 3, 'RF' 2, 'RH' 1) scale 0\nset yrange [0.4:4.6]\n";
  s += "set grid xtics lc rgb '#cccccc'\nset style fill solid 1.0 noborder\n";
  // Row of each hoof (LF, RF, LH, RH) in Hildebrand's order LH, LF, RF, RH from the top.
  const int row[4] = {3, 2, 4, 1};
  for (size_t p = 0; p < panels.size(); ++p) {
    const auto& fp = panels[p];
    if (!(fp.t1 > fp.t0)) throw InvalidArgument("footfall_script: empty time range");
    const std::string tag = std::to_string(p);
    std::string data;
    for (int h = 0; h < 4; ++h)
      for (const auto& [a, b] : fp.stances[h]) {
        const double lo = std::max(a, fp.t0), hi = std::min(b, fp.t1);
        if (hi <= lo) continue;
        data += fmt::format("{:.4f} {:.4f} {}\n", lo, hi, row[h]);
      }
    if (data.empty()) data = fmt::format("{:.4f} {:.4f} 0\n", fp.t0, fp.t0);
    s += "$f" + tag + " << EOD\n" + data + "EOD\n";
    s += "set title '" + gp_text(fp.title) + "'\n";
    s += "set xlabel '" + gp_text(fp.x_label) + "'\n";
    s += fmt::format("set xrange [{:.4f}:{:.4f}]\n", fp.t0, fp.t1);
    s += "plot $f" + tag + " using (($1+$2)/2):3:1:2:($3-0.3):($3+0.3) with boxxyerror lc rgb '#202020'\n";
  }
  s += "unset multiplot\n";
  return s;
}

}  // namespace quadmotion::report
