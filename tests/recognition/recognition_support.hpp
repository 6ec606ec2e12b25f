// Databases for the recognition tests: synthetic ones built in memory (no SQLite) and the
// VHDC sessions read from the shared CSVs.
#pragma once

#include <filesystem>
#include <regex>
#include <string>
#include <vector>

#include "quadmotion/features.hpp"
#include "quadmotion/io.hpp"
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

// The twelve VHDC trials (Horse1_<session>_<gait><take>_kinematics.csv) with subject,
// session, label and take from the file name; empty when the folder has none.
inline features::FeatureDatabase vhdc_features(const std::filesystem::path& dir, double fps = 30.0,
                                               features::FeatureSet set = features::FeatureSet::kPos) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".csv") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  const std::regex pattern("([^_]+)_([^_]+)_([a-z]+)([0-9]+)_kinematics");
  std::vector<Motion> motions;
  for (const auto& f : files) {
    std::smatch m;
    const std::string stem = f.stem().string();
    if (!std::regex_match(stem, m, pattern)) continue;
    Motion motion = io::read_marker_csv(f);
    motion.meta.name = stem;
    motion.meta.subject = m[1];
    motion.meta.session = m[2];
    motion.meta.label = m[3];
    motion.meta.take = m[4];
    motions.push_back(std::move(motion));
  }
  features::FeatureOptions fo;
  fo.set = set;
  fo.fps = fps;
  return features::build_feature_database(motions, builtin_markerset("horse-vhdc"), fo);
}

}  // namespace quadmotion::testing
