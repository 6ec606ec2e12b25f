// `quadmotion demo`: the shared state of its steps. Each experiment of the project is one
// step: a function that reads the default synthetic database (or anything else it needs),
// writes its figures into `figures`, adds a section to `html` and its headline numbers to
// `headline`. To add an experiment, write `void demo_step_<name>(DemoContext&)` (in its own
// apps/quadmotion/demo_<name>.cpp if it is long), declare it below and add one line to
// kDemoSteps in demo.cpp. Steps call the library; no algorithms here.
#pragma once

#include <filesystem>
#include <string>

#include "quadmotion/report.hpp"
#include "quadmotion/synth.hpp"

namespace quadmotion::cli {

struct DemoContext {
  std::filesystem::path out;       // report folder (report.html lives here)
  std::filesystem::path figures;   // out / "figures"; figure files go here
  std::filesystem::path database;  // the default synthetic database (DB_quad), made by step 1
  synth::SynthOptions db_options;  // the options it was made with
  report::HtmlReport* html = nullptr;
  report::Table* headline = nullptr;  // columns: experiment, quantity, value

  void add_headline(const std::string& experiment, const std::string& quantity, const std::string& value) {
    headline->rows.push_back({experiment, quantity, value});
  }
  // Figure path relative to `out`, for HtmlReport::add_figure; `stem` without extension.
  std::string figure_ref(const std::string& stem, const char* ext = ".svg") const {
    return "figures/" + stem + ext;
  }
};

// Steps of the demo, in order (demo.cpp).
void demo_step_database(DemoContext& ctx);        // creates DB_quad
void demo_step_gaits(DemoContext& ctx);           // six gaits: stick figures, footfalls, patterns
void demo_step_vhdc(DemoContext& ctx);            // synthetic versus the real VHDC trials
void demo_step_recognition(DemoContext& ctx);     // kNN and LNG voting (demo_recognition.cpp)
void demo_step_retrieval(DemoContext& ctx);       // precision-recall and logical search (demo_retrieval.cpp)
void demo_step_reconstruction(DemoContext& ctx);  // reconstruction from 2D, Fig. 6 (demo_reconstruction.cpp)
void demo_step_video(DemoContext& ctx);           // a tracked synthetic video (demo_video.cpp)

}  // namespace quadmotion::cli
