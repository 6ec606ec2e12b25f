// The data every example runs on: the Vienna Horse Data Collection beside the checkout
// (../shared/data/horse-vhdc: one horse, session M1 at 60 Hz and M2 at 120 Hz, walk and trot)
// when it is there, else the built-in synthetic horse generator (horses 1-4 as the database,
// horse 5 as the query, so a query never comes from a database animal either way).
#pragma once
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "quadmotion/io.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/motion.hpp"
#include "quadmotion/prepare.hpp"
#include "quadmotion/synth.hpp"

namespace example {

namespace fs = std::filesystem;
namespace qm = quadmotion;

struct ExampleData {
  std::string source;                // what the numbers were measured on
  std::string markerset;             // built-in marker set of every motion
  std::vector<qm::Motion> database;  // labelled trials
  std::vector<qm::Motion> queries;   // other session (VHDC) or another horse (synthetic)
  int swaps_fixed = 0;               // left/right label swaps repaired on reading (VHDC)
};

// Horse1_M1_walk1_kinematics.csv -> subject Horse1, session M1, label walk, take 1.
inline void label_vhdc(qm::Motion& m) {
  const std::string stem = fs::path(m.meta.source).stem().string();
  const auto a = stem.find('_'), b = stem.find('_', a + 1), c = stem.find('_', b + 1);
  m.meta.subject = stem.substr(0, a);
  m.meta.session = stem.substr(a + 1, b - a - 1);
  const std::string gait_take = stem.substr(b + 1, c - b - 1);  // "walk1"
  m.meta.label = gait_take.substr(0, gait_take.size() - 1);
  m.meta.take = gait_take.substr(gait_take.size() - 1);
}

inline ExampleData load_example_data() {
  ExampleData data;
  const fs::path vhdc = fs::path(QUADMOTION_SHARED_DATA) / "horse-vhdc";
  if (fs::is_directory(vhdc)) {
    data.source = "VHDC " + vhdc.string() + " (database M1, queries M2)";
    data.markerset = "horse-vhdc";
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(vhdc))
      if (e.path().extension() == ".csv") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      qm::Motion m = qm::io::read_motion(f);  // marker CSV: rate from the Time column, mm, Z up
      label_vhdc(m);
      // Horse1_M2_trot2 has its fore hoof labels exchanged over the whole trial; the quality
      // check finds such swaps and fix_swaps repairs them (`quadmotion db import --fix-swaps`).
      const auto swaps = qm::prepare::check_quality(m, qm::builtin_markerset(data.markerset)).swaps;
      qm::prepare::fix_swaps(m, swaps);
      data.swaps_fixed += static_cast<int>(swaps.size());
      (m.meta.session == "M1" ? data.database : data.queries).push_back(std::move(m));
    }
    return data;
  }
  data.source = "synthetic horses (database horses 1-4, queries horse 5; seed 1)";
  data.markerset = "horse-vhdc";
  qm::synth::SynthOptions o;
  o.markerset = data.markerset;
  o.seconds = 10.0;
  o.fps = 60.0;
  for (int horse = 0; horse < o.horses; ++horse)
    for (qm::synth::Gait gait : o.gaits)
      for (int take = 1; take <= 2; ++take)
        (horse < 4 ? data.database : data.queries)
            .push_back(qm::synth::generate_trial(o, horse, gait, take).motion);
  return data;
}

inline void print_source(const ExampleData& data) {
  std::printf("data: %s, %zu database trials, %zu query trials, %d left/right label swaps fixed\n",
              data.source.c_str(), data.database.size(), data.queries.size(), data.swaps_fixed);
}

}  // namespace example
