// `quadmotion demo [--out DIR]`: creates the default synthetic database (the paper's
// DB_quad), runs every experiment the project has as a list of steps, writes their figures
// and report.html into DIR and prints the headline table. See demo.hpp to add a step.
#include "demo.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "commands.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"

namespace quadmotion::cli {
namespace fs = std::filesystem;

namespace {

struct DemoStep {
  const char* name;
  void (*run)(DemoContext&);
};

// The experiments, in order. Add a line here for a new step (see demo.hpp).
const DemoStep kDemoSteps[] = {
    {"synthetic database", demo_step_database},
    {"gaits", demo_step_gaits},
    {"synthetic versus VHDC", demo_step_vhdc},
    {"retrieval", demo_step_retrieval},
    {"recognition", demo_step_recognition},
    {"reconstruction", demo_step_reconstruction},
    {"video", demo_step_video},
};

std::string f2(double v) { return fmt::format("{:.2f}", v); }
std::string f0(double v) { return fmt::format("{:.0f}", v); }

// Frames of one stride starting at the first left-hind strike after one second.
std::vector<int64_t> stride_frames(const synth::GaitMeasurement& g, double fps, int count) {
  const auto& lh = g.contacts[2].strikes;
  for (size_t k = 0; k + 1 < lh.size(); ++k)
    if (lh[k] >= static_cast<int64_t>(fps)) {
      std::vector<int64_t> f;
      const double len = static_cast<double>(lh[k + 1] - lh[k]);
      for (int i = 0; i < count; ++i) f.push_back(lh[k] + static_cast<int64_t>(len * i / count));
      return f;
    }
  return {0};
}

// Stance intervals of two strides from a left-hind strike, in strides.
report::Footfall footfall(const std::string& title, const synth::GaitMeasurement& g) {
  report::Footfall fp;
  fp.title = title;
  fp.t0 = 0;
  fp.t1 = 2;
  fp.x_label = "strides from a left-hind strike";
  const auto& lh = g.contacts[2].strikes;
  if (lh.size() < 4) return fp;
  const int64_t s0 = lh[1];
  const double len = static_cast<double>(lh[3] - lh[1]) / 2.0;
  for (int h = 0; h < 4; ++h)
    for (const auto& [a, b] : g.contacts[h].stances)
      fp.stances[h].push_back({(a - s0) / len, (b + 1 - s0) / len});
  return fp;
}

// Canter and gallop come with either lead; express a right-lead measurement as the mirror
// left-lead one (LF <-> RF, LH <-> RH, phases re-referenced to the new LH) so that phases
// can be averaged. Left lead <=> the right hind lands in the second half of the stride.
bool mirror_to_left_lead(synth::GaitMeasurement& g) {
  if (!(g.phase[3] < 0.5)) return false;
  const auto p = g.phase;
  const auto d = g.duty;
  g.phase = {p[1], p[0], p[3], p[2]};
  g.duty = {d[1], d[0], d[3], d[2]};
  const double ref = g.phase[2];
  for (double& ph : g.phase) ph = ph - ref - std::floor(ph - ref);
  return true;
}

struct Mean {
  double sum = 0;
  int n = 0;
  void add(double v) {
    if (std::isfinite(v)) sum += v, ++n;
  }
  double get() const { return n ? sum / n : std::nan(""); }
};

// Mean stride frequency, hoof lift, head and withers amplitude over measurements.
struct Profile {
  Mean freq, lift_fore, lift_hind, head, withers, duty_fore, duty_hind, speed;
  void add(const synth::GaitMeasurement& g) {
    freq.add(g.stride_frequency_hz);
    lift_fore.add(0.5 * (g.lift_mm[0] + g.lift_mm[1]));
    lift_hind.add(0.5 * (g.lift_mm[2] + g.lift_mm[3]));
    head.add(g.head_amplitude_mm);
    withers.add(g.withers_amplitude_mm);
    duty_fore.add(0.5 * (g.duty[0] + g.duty[1]));
    duty_hind.add(0.5 * (g.duty[2] + g.duty[3]));
    speed.add(g.speed_mm_s / 1000.0);
  }
  std::vector<std::string> row(const std::string& what) const {
    return {what,           f2(freq.get()),    f0(lift_fore.get()), f0(lift_hind.get()),
            f0(head.get()), f0(withers.get()), f2(duty_fore.get()), f2(duty_hind.get()),
            f2(speed.get())};
  }
};

}  // namespace

void demo_step_database(DemoContext& ctx) {
  ctx.database = ctx.out / "db_quad.qmdb";
  const auto sum = synth::create_database(ctx.db_options, ctx.database, true, true);
  const auto& o = ctx.db_options;
  ctx.html->add_heading("The default synthetic database (DB_quad)");
  ctx.html->add_paragraph(fmt::format(
      "{} horses x {} gaits (walk, trot) x {} trials x {:g} s at {:g} Hz, seed {}, marker set {}: {} trials, "
      "{} frames, generated and stored in SQLite in {:.2f} s ({:.0f} frames/s; generation alone {:.2f} s; "
      "{:.0f} frames per CPU second).",
      o.horses, o.gaits.size(), o.trials, o.seconds, o.fps, o.seed, o.markerset, sum.trials, sum.frames,
      sum.seconds, sum.frames_per_second, sum.generate_seconds, sum.frames_per_cpu_second));
  ctx.add_headline("synth", "trials", std::to_string(sum.trials));
  ctx.add_headline("synth", "frames", std::to_string(sum.frames));
  ctx.add_headline("synth", "generated + stored (frames/s)", f0(sum.frames_per_second));
  ctx.add_headline("synth", "generated + stored (frames/CPU s)", f0(sum.frames_per_cpu_second));
}

void demo_step_gaits(DemoContext& ctx) {
  // One 10 s trial per gait and horse; figures from horse H2, numbers averaged over horses,
  // all measured from the marker trajectories.
  synth::SynthOptions o;
  o.seed = ctx.db_options.seed;
  std::vector<synth::SynthTrial> shown;
  std::vector<synth::GaitMeasurement> shown_g;
  report::Table table;
  table.title = "Footfall pattern per gait, measured from the trajectories (mean over 5 horses)";
  table.header = {"gait",     "duty LF",  "duty RF",    "duty LH",   "duty RH",  "phase LF",
                  "phase RF", "phase RH", "suspension", "stride Hz", "speed m/s"};
  for (synth::Gait gait : synth::all_gaits()) {
    std::array<Mean, 4> duty, phase;
    Mean susp, freq, speed;
    int right_leads = 0;
    for (int horse = 0; horse < o.horses; ++horse) {
      auto trial = synth::generate_trial(o, horse, gait, 1);
      auto g = synth::measure_gait(trial.motion);
      auto gm = g;
      if (gait == synth::Gait::kCanter || gait == synth::Gait::kGallop)
        right_leads += mirror_to_left_lead(gm);
      for (int h = 0; h < 4; ++h) duty[h].add(gm.duty[h]), phase[h].add(gm.phase[h]);
      susp.add(g.suspension);
      freq.add(g.stride_frequency_hz);
      speed.add(g.speed_mm_s / 1000.0);
      if (horse == 1) {
        shown.push_back(std::move(trial));
        shown_g.push_back(g);
      }
    }
    std::string name = synth::gait_name(gait);
    if (gait == synth::Gait::kCanter || gait == synth::Gait::kGallop)
      name += fmt::format(" ({} of {} right lead, mirrored)", right_leads, o.horses);
    table.rows.push_back({name, f2(duty[0].get()), f2(duty[1].get()), f2(duty[2].get()), f2(duty[3].get()),
                          f2(phase[0].get()), f2(phase[1].get()), f2(phase[3].get()), f2(susp.get()),
                          f2(freq.get()), f2(speed.get())});
    name = synth::gait_name(gait);
    ctx.add_headline(
        "gait " + name, "duty fore/hind",
        f2(0.5 * (duty[0].get() + duty[1].get())) + " / " + f2(0.5 * (duty[2].get() + duty[3].get())));
    ctx.add_headline("gait " + name, "phase LF, RF, RH (LH = 0)",
                     f2(phase[0].get()) + ", " + f2(phase[1].get()) + ", " + f2(phase[3].get()));
    ctx.add_headline("gait " + name, "suspension", f2(susp.get()));
  }

  std::vector<report::StickPanel> panels;
  std::vector<report::Footfall> falls;
  for (size_t i = 0; i < shown.size(); ++i) {
    const auto& m = shown[i].motion;
    panels.push_back({fmt::format("{} ({}, {:.1f} m/s, {:.2f} Hz): one stride", m.meta.label, m.meta.subject,
                                  shown[i].speed_mm_s / 1000.0, shown_g[i].stride_frequency_hz),
                      &m, stride_frames(shown_g[i], m.fps, 6), 0});
    panels.back().from_left = true;  // the near side, as a horse is shown
    falls.push_back(footfall(m.meta.label, shown_g[i]));
  }
  const auto edges = synth::stick_edges("horse14");
  report::gnuplot(report::stick_figure_script(panels, edges), ctx.figures / "gaits_stick", 1400, 1500);
  report::gnuplot(report::footfall_script(falls), ctx.figures / "gaits_footfall", 900, 1300);

  ctx.html->add_heading("Six gaits of the synthetic horse");
  ctx.html->add_paragraph(
      "Walk (four-beat lateral sequence), trot (diagonal pairs), pace (lateral pairs), canter (three-beat "
      "with a "
      "lead), transverse gallop (four-beat with suspension) and tölt (four-beat, no suspension). Phases are "
      "the "
      "strike times of each hoof as a fraction of the stride after the left hind strike; duty factor = "
      "stance "
      "fraction. Everything is measured from the marker trajectories (hoof near its floor height and moving "
      "with "
      "the belt).");
  ctx.html->add_table(table);
  ctx.html->add_figure(
      ctx.figure_ref("gaits_stick"),
      "Side view from the horse's left (near) side, one stride per gait (horse H2, horse14 markers): red: "
      "left limbs (near side, in front), blue: right limbs (off side), black: trunk, neck and head.");
  ctx.html->add_figure(ctx.figure_ref("gaits_footfall"),
                       "Hildebrand gait graphs: stance of each hoof (black) over two strides.");
}

void demo_step_vhdc(DemoContext& ctx) {
  fs::path dir;
  if (const char* env = std::getenv("QUADMOTION_SHARED_DATA")) dir = fs::path(env) / "horse-vhdc";
  if (dir.empty() || !fs::exists(dir)) dir = fs::path("..") / "shared" / "data" / "horse-vhdc";
  ctx.html->add_heading("Synthetic versus real (VHDC)");
  if (!fs::exists(dir)) {
    ctx.html->add_paragraph("The VHDC recordings were not found (" + dir.string() + "); comparison skipped.");
    ctx.add_headline("vhdc", "comparison", "skipped (no data)");
    return;
  }
  report::Table table;
  table.title = "Stride frequency (Hz), hoof lift (mm), head and withers vertical range per stride (mm)";
  table.header = {"data",    "stride Hz", "lift fore", "lift hind", "head",
                  "withers", "duty fore", "duty hind", "speed m/s"};
  synth::GaitMeasureOptions real_opt;
  real_opt.height_tolerance_mm = 20.0;  // real hooves roll over the toe in stance
  for (const char* gait : {"walk", "trot"}) {
    Profile real, syn;
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string n = e.path().filename().string();
      if (n.find(std::string("_") + gait) == std::string::npos || e.path().extension() != ".csv") continue;
      real.add(synth::measure_gait(io::read_marker_csv(e.path()), real_opt));
    }
    synth::SynthOptions o;
    o.markerset = "horse-vhdc";
    o.seed = ctx.db_options.seed;
    for (int horse = 0; horse < o.horses; ++horse)
      for (int take = 1; take <= 3; ++take)
        syn.add(synth::measure_gait(synth::generate_trial(o, horse, synth::parse_gait(gait), take).motion,
                                    real_opt));
    table.rows.push_back(
        real.row(std::string("VHDC ") + gait + " (" + std::to_string(real.freq.n) + " trials)"));
    table.rows.push_back(
        syn.row(std::string("synth ") + gait + " (" + std::to_string(syn.freq.n) + " trials)"));
    ctx.add_headline(std::string("vhdc ") + gait, "stride Hz real / synth",
                     f2(real.freq.get()) + " / " + f2(syn.freq.get()));
    ctx.add_headline(std::string("vhdc ") + gait, "fore lift mm real / synth",
                     f0(real.lift_fore.get()) + " / " + f0(syn.lift_fore.get()));
    ctx.add_headline(std::string("vhdc ") + gait, "head range mm real / synth",
                     f0(real.head.get()) + " / " + f0(syn.head.get()));
  }
  ctx.html->add_paragraph(
      "The same measurement applied to the real Vienna Horse Data Collection trials (one horse, withers "
      "marker "
      "about 1.3 m) and to synthetic walk and trot of the five synthetic horses (1.35-1.75 m) with the "
      "horse-vhdc "
      "markers.");
  ctx.html->add_table(table);
}

void add_demo_command(CLI::App& app) {
  auto out = std::make_shared<std::string>("quadmotion-demo");
  auto* cmd = app.add_subcommand("demo",
                                 "Create the default synthetic database, run every experiment, write "
                                 "figures and report.html");
  cmd->add_option("--out", *out, "Output folder")->capture_default_str();
  cmd->callback([out] {
    const auto t0 = std::chrono::steady_clock::now();
    DemoContext ctx;
    ctx.out = *out;
    ctx.figures = ctx.out / "figures";
    fs::create_directories(ctx.figures);
    report::HtmlReport html("quadmotion demo");
    report::Table headline;
    headline.title = "quadmotion demo: headline numbers";
    headline.header = {"experiment", "quantity", "value"};
    ctx.html = &html;
    ctx.headline = &headline;
    html.add_paragraph(
        "Retrieval, recognition and reconstruction of quadruped motion (after Krüger, Yasin, Zsoldos and "
        "Weber "
        "2014) on the embedded synthetic horse data set. Each section below is one step of `quadmotion "
        "demo`.");
    for (const auto& step : kDemoSteps) {
      const auto s0 = std::chrono::steady_clock::now();
      std::fprintf(stderr, "demo: %s ...\n", step.name);
      step.run(ctx);
      std::fprintf(stderr, "demo: %s done in %.1f s\n", step.name,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - s0).count());
    }
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ctx.add_headline("demo", "total time (s)", fmt::format("{:.1f}", total));
    html.add_heading("Headline numbers");
    html.add_table(headline);
    html.write(ctx.out / "report.html");
    std::printf("%s", headline.to_text().c_str());
    std::printf("report: %s\n", (ctx.out / "report.html").string().c_str());
    // The next thing a user does: watch the database in the browser (docs/server.md).
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    fs::path shown_exe = ec ? fs::path("quadmotion") : fs::relative(exe, ec);
    if (shown_exe.empty()) shown_exe = exe;
    std::printf("browse it: %s%s serve %s   (then open http://127.0.0.1:8080/)\n",
                shown_exe.has_parent_path() && shown_exe.is_relative() ? "./" : "",
                shown_exe.string().c_str(), ctx.database.string().c_str());
  });
}

}  // namespace quadmotion::cli
