// Databases for the recognition tests: synthetic ones built in memory (no SQLite) and the
// VHDC sessions read from the shared CSVs through the import pipeline.
#pragma once

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>
#include <vector>

#include "quadmotion/features.hpp"
#include "quadmotion/import.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/synth.hpp"

namespace quadmotion::testing {

// Every trial of `options` (horse-major, then gait, then take), as the synthetic database
// would hold them, turned into features at `fps`.
inline features::FeatureDatabase synthetic_features(const synth::SynthOptions& options, double fps = 30.0,
                                                    features::FeatureSet set = features::FeatureSet::kPos) {
  std::vector<Motion> motions;
  for (int h = 0; h < options.horses; ++h)
    for (synth::Gait g : options.gaits)
      for (int take = 1; take <= options.trials; ++take)
        motions.push_back(synth::generate_trial(options, h, g, take).motion);
  features::FeatureOptions fo;
  fo.set = set;
  fo.fps = fps;
  return features::build_feature_database(motions, builtin_markerset(options.markerset), fo);
}

// The twelve VHDC trials (Horse1_<session>_<gait><take>_kinematics.csv) prepared as
// `quadmotion db import --markerset horse-vhdc --meta-from-name
// {subject}_{session}_{label}{take}_kinematics [--fix-swaps]` would store them, turned
// into features at `fps`. Horse1_M2_trot2 has its fore hooves labelled left for right;
// fix_swaps repairs that.
inline features::FeatureDatabase vhdc_features(const std::filesystem::path& dir, double fps = 30.0,
                                               features::FeatureSet set = features::FeatureSet::kPos,
                                               bool fix_swaps = true) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".csv" && e.path().stem().string().find("_kinematics") != std::string::npos)
      files.push_back(e.path());
  std::sort(files.begin(), files.end());
  db::ImportOptions io;
  io.markerset = "horse-vhdc";
  io.meta_from_name = "{subject}_{session}_{label}{take}_kinematics";
  io.fix_swaps = fix_swaps;
  std::vector<Motion> motions;
  for (const auto& f : files) motions.push_back(db::prepare_file(f, io).motion);
  features::FeatureOptions fo;
  fo.set = set;
  fo.fps = fps;
  return features::build_feature_database(motions, builtin_markerset("horse-vhdc"), fo);
}

// The MANN dog's walk, run and turn joint clips (dog_<label><take>_joint_pos.txt, 60 fps), as
// `db import --markerset dog-mann --meta-from-name dog_{label}{take}_joint_pos` stores them
// (dog_pace and dog_trot have no take number and are left out, as that template leaves
// them). Each clip's subject is its name, so that leaving the subject out leaves the clip out.
inline std::vector<Motion> dog_clips(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string stem = e.path().stem().string();
    if (stem.starts_with("dog_") && stem.ends_with("_joint_pos") && stem.size() > 14 &&
        std::isdigit(static_cast<unsigned char>(stem[stem.size() - 11])))
      files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  db::ImportOptions io;
  io.markerset = "dog-mann";
  io.meta_from_name = "dog_{label}{take}_joint_pos";
  std::vector<Motion> motions;
  for (const auto& f : files) {
    Motion m = db::prepare_file(f, io).motion;
    m.meta.subject = f.stem().string();
    motions.push_back(std::move(m));
  }
  return motions;
}

// The same motions played `scale` times as fast (0.8: the same poses over 1.25 x the time,
// a slower walk), for a new animal or session at another speed.
inline std::vector<Motion> time_scaled(std::vector<Motion> motions, double scale) {
  for (auto& m : motions) m.fps *= scale;
  return motions;
}

// Every trial of `options` as motions (horse-major, then gait, then take); the session is
// the horse's name, so that a test database's calibration, which leaves sessions out,
// leaves horses out.
inline std::vector<Motion> synthetic_motions(const synth::SynthOptions& options) {
  std::vector<Motion> motions;
  for (int h = 0; h < options.horses; ++h)
    for (synth::Gait g : options.gaits)
      for (int take = 1; take <= options.trials; ++take) {
        motions.push_back(synth::generate_trial(options, h, g, take).motion);
        motions.back().meta.session = motions.back().meta.subject;
      }
  return motions;
}

}  // namespace quadmotion::testing
