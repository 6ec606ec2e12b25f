// Heat maps of the reconstruction error per view (the paper's figure 6). Kept apart from the
// evaluation so that code which never draws does not need gnuplot.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "quadmotion/eval/reconstruction.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::eval {

namespace {

// Azimuth on x, elevation on y, error as colour from blue (low) to red (high) on a colour
// range shared by the three methods of one gait, so the panels compare directly.
std::string heat_map_script(const ReconstructionEvalResult& r, const std::vector<double>& values,
                            const std::string& title, double lo, double hi) {
  std::string s;
  char buf[256];
  s += "set title \"" + title + "\" noenhanced\n";
  s += "set xlabel \"azimuth (deg; 0 = front, 90 = left side, 180 = back)\"\n";
  s += "set ylabel \"elevation (deg)\"\nset cblabel \"mean error, head and hooves (cm)\"\n";
  s += "set palette defined (0 \"#2c3fd1\", 0.35 \"#4fc3f7\", 0.5 \"#fff176\", 0.75 \"#ff9800\", 1 "
       "\"#d32f2f\")\n";
  const double da = r.views.azimuths.size() > 1 ? r.views.azimuths[1] - r.views.azimuths[0] : 10;
  const double de = r.views.elevations.size() > 1 ? r.views.elevations[1] - r.views.elevations[0] : 10;
  std::snprintf(buf, sizeof buf, "set xrange [%g:%g]\nset yrange [%g:%g]\nset cbrange [%g:%g]\n",
                r.views.azimuths.front() - da / 2, r.views.azimuths.back() + da / 2,
                r.views.elevations.front() - de / 2, r.views.elevations.back() + de / 2, lo,
                hi > lo ? hi : lo + 1);
  s += buf;
  // Tics on the cell centres (the grid's own angles), every n-th so that at most 12 show.
  auto tics = [&](const char* axis, const std::vector<double>& v, double step) {
    const size_t every = (v.size() + 11) / 12;
    std::snprintf(buf, sizeof buf, "set %s %g,%g,%g\n", axis, v.front(), step * static_cast<double>(every),
                  v.back());
    s += buf;
  };
  tics("xtics", r.views.azimuths, da);
  tics("ytics", r.views.elevations, de);
  s += "unset key\nplot '-' using 1:2:3 with image\n";
  const size_t ne = r.views.elevations.size();
  for (size_t a = 0; a < r.views.azimuths.size(); ++a) {
    for (size_t e = 0; e < ne; ++e) {
      const double v = values[a * ne + e];
      std::snprintf(buf, sizeof buf, "%g %g %g\n", r.views.azimuths[a], r.views.elevations[e],
                    std::isfinite(v) ? v : lo);
      s += buf;
    }
  }
  s += "e\n";
  return s;
}

}  // namespace

void write_reconstruction_figures(ReconstructionEvalResult& result, const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  result.figures.clear();
  std::vector<std::string> classes = result.classes;
  classes.push_back("all");
  const std::map<std::string, std::string> names = {
      {"full", "full method"}, {"nn", "nearest neighbour"}, {"mean", "mean of the k neighbours"}};
  for (const std::string& c : classes) {
    double lo = 1e300, hi = -1e300;
    for (const auto& [m, per] : result.error_cm) {
      if (m == "oracle") continue;  // not drawn; the colour range is the drawn methods'
      auto it = per.find(c);
      if (it == per.end()) continue;
      for (double v : it->second)
        if (std::isfinite(v)) {
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
    }
    if (lo > hi) continue;
    for (const char* m : {"full", "mean", "nn"}) {
      auto mit = result.error_cm.find(m);
      if (mit == result.error_cm.end() || !mit->second.count(c)) continue;
      const std::string stem = "fig6_" + c + "_" + m;
      report::gnuplot(heat_map_script(result, mit->second.at(c),
                                      "Reconstruction error, " + c + ", " + names.at(m), lo, hi),
                      dir / stem, 800, 420);
      result.figures.push_back(stem + ".svg");
    }
  }
}

}  // namespace quadmotion::eval
