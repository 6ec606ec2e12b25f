// Links the installed quadmotion: generates a synthetic walk, computes its F_M15 pose
// features, builds the kNN index and checks its 5 nearest neighbours of a few frames
// against a brute-force scan. Exit code 0 only when every answer agrees.
#include <cstdio>

#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/synth.hpp"

namespace qm = quadmotion;

int main() {
  qm::synth::SynthOptions synth;
  synth.markerset = "horse-vhdc";
  synth.seconds = 4.0;
  synth.fps = 30.0;
  const auto trial = qm::synth::generate_trial(synth, 0, qm::synth::Gait::kWalk, 1);
  const auto features = qm::features::compute_features(trial.motion, qm::builtin_markerset("horse-vhdc"),
                                                       qm::features::FeatureSet::kPos);
  const qm::index::KnnIndex index(features.values.data(), features.frames, features.dim());

  int checked = 0;
  for (int64_t f = 0; f < features.frames; f += 17) {
    const auto fast = index.knn(features.row(f), 5);
    const auto slow = qm::index::brute_force_knn(features.values.data(), features.frames, features.dim(),
                                                 features.row(f), 5);
    if (fast.size() != 5 || fast.size() != slow.size()) return 1;
    for (size_t i = 0; i < fast.size(); ++i)
      if (fast[i].row != slow[i].row || fast[i].distance != slow[i].distance) {
        std::fprintf(stderr, "consumer: frame %lld neighbour %zu differs\n", static_cast<long long>(f), i);
        return 1;
      }
    ++checked;
  }
  std::printf("consumer: %lld frames of %s, %d kNN queries agree with the brute force\n",
              static_cast<long long>(features.frames), trial.motion.meta.name.c_str(), checked);
  return checked > 0 ? 0 : 1;
}
