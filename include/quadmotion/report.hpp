// Figures and the HTML report for people. Figures are drawn by gnuplot (Debian package
// gnuplot-nox) from a script plus inline data, and saved as SVG and PNG side by side.
// The HTML report is a single self-contained page: headline table, figures, notes.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "quadmotion/motion.hpp"

namespace quadmotion::report {

// Runs gnuplot on `script` (which must not set a terminal or output; both are set here)
// and writes `<stem>.svg` and `<stem>.png` at width x height pixels. Throws Error with
// gnuplot's message if it fails or is not installed.
void gnuplot(const std::string& script, const std::filesystem::path& stem, int width = 900, int height = 600);

struct Table {
  std::string title;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  // Plain-text rendering with aligned columns (for stdout).
  std::string to_text() const;
};

class HtmlReport {
 public:
  explicit HtmlReport(std::string title);
  void add_heading(const std::string& text);
  void add_paragraph(const std::string& text);  // text is HTML-escaped
  void add_table(const Table& table);
  // `file` relative to the report's folder (e.g. "figures/gaits.svg").
  void add_figure(const std::string& file, const std::string& caption);
  void write(const std::filesystem::path& path) const;

 private:
  std::string title_;
  std::vector<std::string> body_;
};

// ---- Figures of motion (added by the synth/report module) ----

// One row of a stick-figure figure: the given frames of a motion drawn side by side in a
// side view (X to the right, Z up, millimetres), each frame shifted right by `spacing_mm`
// (0 = automatic) and relative to its own root marker position.
struct StickPanel {
  std::string title;
  const Motion* motion = nullptr;
  std::vector<int64_t> frames;
  double spacing_mm = 0;
};

// gnuplot script (for gnuplot() above) drawing the panels as a multiplot, one row each.
// `edges` are marker-name pairs; an edge touching a left marker (name ending in "L" or
// containing "FL"/"HL") is drawn dark, a right one light, the rest black. `root` names the
// marker each frame is centred on horizontally ("" = first marker).
std::string stick_figure_script(const std::vector<StickPanel>& panels,
                                const std::vector<std::pair<std::string, std::string>>& edges,
                                const std::string& root = "Withers");

// A Hildebrand gait graph: stance of each hoof (LF, RF, LH, RH) as horizontal bars over
// time; rows from top LH, LF, RF, RH as in Hildebrand (1965). Times in any unit (the demo
// uses strides from a left-hind strike).
struct Footfall {
  std::string title;
  std::array<std::vector<std::pair<double, double>>, 4> stances;  // [start, end] per hoof
  double t0 = 0, t1 = 1;
  std::string x_label = "stride";
};
std::string footfall_script(const std::vector<Footfall>& panels);

}  // namespace quadmotion::report
