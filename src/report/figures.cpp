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

}  // namespace

std::string stick_figure_script(const std::vector<StickPanel>& panels,
                                const std::vector<std::pair<std::string, std::string>>& edges,
                                const std::string& root) {
  if (panels.empty()) throw InvalidArgument("stick_figure_script: no panels");
  std::string s;
  s += "set multiplot layout " + std::to_string(panels.size()) + ",1\n";
  s += "unset key\nset border 0\nunset xtics\nunset ytics\nset size ratio -1\n";
  s += "set lmargin 1\nset rmargin 1\nset tmargin 1.6\nset bmargin 0.4\n";
  for (size_t p = 0; p < panels.size(); ++p) {
    const auto& panel = panels[p];
    const Motion* m = panel.motion;
    if (!m) throw InvalidArgument("stick_figure_script: panel without a motion");
    int r = root.empty() ? 0 : m->marker_index(root);
    if (r < 0) r = 0;
    // Horizontal extent of the figure relative to its root marker, for spacing.
    double lo = 1e300, hi = -1e300, ztop = 0;
    for (int64_t f : panel.frames) {
      if (f < 0 || f >= m->num_frames) throw InvalidArgument("stick_figure_script: frame out of range");
      for (int k = 0; k < m->num_markers(); ++k)
        if (m->present(f, k) && m->present(f, r)) {
          const double x = m->at(f, k)[0] - m->at(f, r)[0];
          lo = std::min(lo, x);
          hi = std::max(hi, x);
          ztop = std::max(ztop, static_cast<double>(m->at(f, k)[2]));
        }
    }
    if (lo > hi) lo = -1000, hi = 1000;
    const double spacing = panel.spacing_mm > 0 ? panel.spacing_mm : (hi - lo) + 350.0;
    std::string blocks[3];
    std::string points;
    for (size_t i = 0; i < panel.frames.size(); ++i) {
      const int64_t f = panel.frames[i];
      const double shift = static_cast<double>(i) * spacing - (m->present(f, r) ? m->at(f, r)[0] : 0.0);
      for (const auto& [a, b] : edges) {
        const int ia = m->marker_index(a), ib = m->marker_index(b);
        if (ia < 0 || ib < 0 || !m->present(f, ia) || !m->present(f, ib)) continue;
        Side sd = side_of(a);
        if (sd == Side::kMid) sd = side_of(b);
        auto& blk = blocks[static_cast<int>(sd)];
        blk += fmt::format("{:.1f} {:.1f}\n{:.1f} {:.1f}\n\n", m->at(f, ia)[0] + shift, m->at(f, ia)[2],
                           m->at(f, ib)[0] + shift, m->at(f, ib)[2]);
      }
      for (int k = 0; k < m->num_markers(); ++k)
        if (m->present(f, k))
          points += fmt::format("{:.1f} {:.1f}\n", m->at(f, k)[0] + shift, m->at(f, k)[2]);
    }
    const double x0 = lo - 150,
                 x1 = (panel.frames.empty() ? 0 : (panel.frames.size() - 1) * spacing) + hi + 150;
    const std::string tag = std::to_string(p);
    const char* names[3] = {"M", "L", "R"};
    for (int k = 0; k < 3; ++k) s += "$e" + tag + names[k] + " << EOD\n" + blocks[k] + "0 0\n0 0\nEOD\n";
    s += "$p" + tag + " << EOD\n" + points + "EOD\n";
    s += "set title '" + gp_text(panel.title) + "'\n";
    s += fmt::format("set xrange [{:.0f}:{:.0f}]\nset yrange [-60:{:.0f}]\n", x0, x1, ztop + 120);
    s += fmt::format("unset arrow\nset arrow 1 from {:.0f},0 to {:.0f},0 nohead lc rgb '#999999' lw 1\n", x0,
                     x1);
    // Far (left) side light and behind, near (right) side dark and in front.
    s += "plot $e" + tag + "L with lines lc rgb '#7fa7d4' lw 2.5, $e" + tag +
         "M with lines lc rgb '#222222' lw 3, $e" + tag + "R with lines lc rgb '#a3241e' lw 2.5, $p" + tag +
         " with points pt 7 ps 0.45 lc rgb '#000000'\n";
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
