// The report module: aligned text tables, the HTML page and gnuplot figures (SVG and PNG).
#include "quadmotion/report.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "quadmotion/error.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace rp = quadmotion::report;
namespace fs = std::filesystem;

static std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(Table, AlignsColumnsAndRightAlignsNumbers) {
  rp::Table t;
  t.title = "gaits";
  t.header = {"gait", "duty", "Hz"};
  t.rows = {{"walk", "0.63", "0.91"}, {"tölt", "0.4", "12.50"}};
  EXPECT_EQ(t.to_text(),
            "gaits\n"
            "gait  duty     Hz\n"
            "-----------------\n"
            "walk  0.63   0.91\n"
            "tölt   0.4  12.50\n");
}

TEST(Table, RaggedRowsAndEmptyTable) {
  rp::Table t;
  t.header = {"a", "b"};
  t.rows = {{"x"}, {"yy", "text", "extra"}};
  EXPECT_EQ(t.to_text(), "a   b\n---------------\nx\nyy  text  extra\n");
  EXPECT_EQ(rp::Table{}.to_text(), "");
}

TEST(Html, EscapesTextAndReferencesFigures) {
  auto dir = quadmotion::testing::temp_dir("report-html");
  rp::HtmlReport r("demo <1>");
  r.add_heading("A & B");
  r.add_paragraph("x < y");
  rp::Table t;
  t.header = {"k"};
  t.rows = {{"<v>"}};
  r.add_table(t);
  r.add_figure("figures/a.svg", "caption \"q\"");
  r.write(dir / "sub" / "report.html");
  const std::string html = slurp(dir / "sub" / "report.html");
  EXPECT_NE(html.find("<title>demo &lt;1&gt;</title>"), std::string::npos);
  EXPECT_NE(html.find("<h2>A &amp; B</h2>"), std::string::npos);
  EXPECT_NE(html.find("<p>x &lt; y</p>"), std::string::npos);
  EXPECT_NE(html.find("<td>&lt;v&gt;</td>"), std::string::npos);
  EXPECT_NE(html.find("<img src=\"figures/a.svg\""), std::string::npos);
  EXPECT_NE(html.find("caption &quot;q&quot;"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "sub" / "report.html.partial"));
  fs::remove_all(dir);
}

TEST(Gnuplot, WritesSvgAndPng) {
  auto dir = quadmotion::testing::temp_dir("report-gp");
  rp::gnuplot("$d << EOD\n0 0\n1 1\nEOD\nplot $d with lines title 'it''s'\n", dir / "fig", 320, 240);
  const std::string svg = slurp(dir / "fig.svg");
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("width=\"320\""), std::string::npos);
  const std::string png = slurp(dir / "fig.png");
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  // A broken script gives gnuplot's message in one line.
  try {
    rp::gnuplot("plot $nothing with lines\n", dir / "bad", 320, 240);
    FAIL() << "expected an error";
  } catch (const quadmotion::Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("gnuplot failed"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
  EXPECT_THROW(rp::gnuplot("plot x", dir / "small", 0, 10), quadmotion::InvalidArgument);
  fs::remove_all(dir);
}

TEST(Figures, StickFigureAndFootfallScriptsRender) {
  auto dir = quadmotion::testing::temp_dir("report-fig");
  auto trial = quadmotion::synth::generate_trial({}, 0, quadmotion::synth::Gait::kTrot, 1);
  rp::StickPanel panel{"trot", &trial.motion, {0, 20, 40}, 0};
  const std::string script = rp::stick_figure_script({panel}, quadmotion::synth::stick_edges("horse14"));
  // Three frames x 16 edges, each edge two points and a blank line, in three datablocks.
  size_t lines = 0;
  for (char c : script) lines += c == '\n';
  EXPECT_GT(lines, 3u * 16u * 3u);
  EXPECT_NE(script.find("set multiplot layout 1,1"), std::string::npos);
  rp::gnuplot(script, dir / "stick", 800, 300);
  EXPECT_GT(fs::file_size(dir / "stick.png"), 1000u);
  rp::Footfall fp;
  fp.title = "trot";
  fp.stances[0] = {{0.5, 0.9}};
  fp.stances[2] = {{-0.1, 0.4}, {0.9, 1.4}};
  fp.t0 = 0;
  fp.t1 = 1;
  const std::string fs_script = rp::footfall_script({fp});
  // The LH stance before 0 is clipped, the one beyond 1 too; LF is on row 3, LH on row 4.
  EXPECT_NE(fs_script.find("0.5000 0.9000 3"), std::string::npos) << fs_script;
  EXPECT_NE(fs_script.find("0.0000 0.4000 4"), std::string::npos) << fs_script;
  EXPECT_NE(fs_script.find("0.9000 1.0000 4"), std::string::npos) << fs_script;
  rp::gnuplot(fs_script, dir / "footfall", 600, 300);
  EXPECT_TRUE(fs::exists(dir / "footfall.svg"));
  // The legend names the colours; every frame carries its number.
  EXPECT_NE(script.find("title 'left limbs (near side)'"), std::string::npos);
  EXPECT_NE(script.find("title 'right limbs (off side)'"), std::string::npos);
  for (const char* f : {"'frame 0'", "'frame 20'", "'frame 40'"})
    EXPECT_NE(script.find(f), std::string::npos) << f;
  EXPECT_EQ(script.find("ground truth"), std::string::npos);  // no truth given
  EXPECT_THROW(rp::stick_figure_script({}, {}), quadmotion::InvalidArgument);
  rp::StickPanel bad{"x", &trial.motion, {999999}, 0};
  EXPECT_THROW(rp::stick_figure_script({bad}, {}), quadmotion::InvalidArgument);
  fs::remove_all(dir);
}

// A three-marker horse: the side a panel is seen from mirrors X, the legend names the sides,
// the ground truth is a dashed series of its own, and nothing is drawn at the origin.
TEST(Figures, StickFigureSideTruthAndNoStrayPoint) {
  quadmotion::Motion m(1, {"Withers", "Head", "HFL"}, 30.0);
  const float pts[3][3] = {{0, 0, 1500}, {600, 0, 1600}, {300, 100, 0}};
  for (int k = 0; k < 3; ++k)
    for (int a = 0; a < 3; ++a) m.at(0, k)[a] = pts[k][a];
  quadmotion::Motion truth = m;
  truth.at(0, 1)[0] = 650;
  const std::vector<std::pair<std::string, std::string>> edges = {{"Head", "Withers"}, {"Withers", "HFL"}};
  rp::StickPanel right{"from the right", &m, {0}, 0};
  const std::string from_right = rp::stick_figure_script({right}, edges);
  EXPECT_NE(from_right.find("600.0 1600.0\n0.0 1500.0"), std::string::npos) << from_right;
  rp::StickPanel left = right;
  left.from_left = true;
  left.truth = &truth;
  left.frame_offset = 100;
  const std::string from_left = rp::stick_figure_script({left}, edges);
  // Seen from the horse's left its forward (+X) points left: the head at -600.
  EXPECT_NE(from_left.find("-600.0 1600.0\n0.0 1500.0"), std::string::npos) << from_left;
  EXPECT_NE(from_left.find("$t0 << EOD\n-650.0 1600.0"), std::string::npos) << from_left;
  EXPECT_NE(from_left.find("title 'ground truth'"), std::string::npos);
  EXPECT_NE(from_left.find("'frame 100'"), std::string::npos);
  // The near (left) side is drawn last, in front; from the right the right side is.
  EXPECT_GT(from_left.find("$e0L with"), from_left.find("$e0R with"));
  EXPECT_LT(from_right.find("$e0L with"), from_right.find("$e0R with"));
  // The empty right-limb block holds a segment far outside the ranges, not a point at 0, 0.
  EXPECT_EQ(from_left.find("\n0 0\n"), std::string::npos);
  EXPECT_NE(from_left.find("$e0R << EOD\n1e9 1e9\n1e9 1e9\nEOD"), std::string::npos) << from_left;
  // A motion without the root marker is centred on its markers' centroid (x 300 here).
  quadmotion::Motion flat(1, {"2D Head", "2D HFL"}, 30.0);
  flat.at(0, 0)[0] = 100;
  flat.at(0, 1)[0] = 500;
  flat.at(0, 0)[1] = flat.at(0, 1)[1] = 0;
  flat.at(0, 0)[2] = 900;
  flat.at(0, 1)[2] = 0;
  rp::StickPanel image{"2D", &flat, {0}, 0};
  const std::string centred = rp::stick_figure_script({image}, {{"2D Head", "2D HFL"}});
  EXPECT_NE(centred.find("-200.0 900.0\n200.0 0.0"), std::string::npos) << centred;
  const auto dir = quadmotion::testing::temp_dir("report-fig-side");
  rp::gnuplot(from_left, dir / "left", 600, 400);
  const std::string svg = slurp(dir / "left.svg");
  EXPECT_NE(svg.find("ground truth"), std::string::npos);
  EXPECT_NE(svg.find("left limbs (near side)"), std::string::npos);
  EXPECT_NE(svg.find("frame 100"), std::string::npos);
  fs::remove_all(dir);
}
