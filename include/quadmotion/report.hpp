// Figures and the HTML report for people. Figures are drawn by gnuplot (Debian package
// gnuplot-nox) from a script plus inline data, and saved as SVG and PNG side by side.
// The HTML report is a single self-contained page: headline table, figures, notes.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace quadmotion::report {

// Runs gnuplot on `script` (which must not set a terminal or output; both are set here)
// and writes `<stem>.svg` and `<stem>.png` at width x height pixels. Throws Error with
// gnuplot's message if it fails or is not installed.
void gnuplot(const std::string& script, const std::filesystem::path& stem, int width = 900,
             int height = 600);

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

}  // namespace quadmotion::report
