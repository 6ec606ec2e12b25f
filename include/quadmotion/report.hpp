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
// side view (Z up, millimetres), each frame shifted right by `spacing_mm` (0 = automatic)
// and relative to its own root marker position (the centroid of its markers when the
// motion has no root marker). Each frame is labelled "frame N" (N = frames[i] +
// frame_offset).
struct StickPanel {
  std::string title;
  const Motion* motion = nullptr;
  std::vector<int64_t> frames;
  double spacing_mm = 0;
  // Seen from the horse's left (near) side: +X (the horse's forward) points to the left of
  // the page and the left limbs are drawn in front. false: from the right (off) side, +X to
  // the right, right limbs in front. A 2D input is drawn as its image (x right): false.
  bool from_left = false;
  // Optional ground truth with the same frame numbering, drawn dashed grey behind the
  // motion and shifted like it (same root, so both should be in one normalised frame).
  const Motion* truth = nullptr;
  int64_t frame_offset = 0;
};

// gnuplot script (for gnuplot() above) drawing the panels as a multiplot, one row each,
// with a colour legend above the first row. `edges` are marker-name pairs; an edge touching
// a left marker (name containing "FL", "HL", "Left" or ending in "L") is drawn red, a right
// one blue, the rest (trunk, head) black; a name a motion lacks is skipped. `root` names the
// marker each frame is centred on horizontally.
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
