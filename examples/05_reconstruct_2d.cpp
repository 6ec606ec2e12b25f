// Example 5: 3D motion from one 2D view (the paper's section 6).
//
//   ./build/examples/05_reconstruct_2d
//
// The multi-view index holds the database's five feature points projected at many views
// (azimuth x elevation) at 30 Hz. A query trial the database does not hold is projected at
// one view the reconstructor is not told; per frame, the k nearest index entries give a local
// PCA prior of the full pose, and the pose minimising prior + 2D control + smoothness energy
// is the reconstruction. The query's own 3D motion is the truth the errors are measured on.
#include <cstdio>
#include <exception>

#include "example_data.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/reconstruction.hpp"

namespace qm = quadmotion;
namespace qr = quadmotion::reconstruction;

int main() try {
  const example::ExampleData data = example::load_example_data();
  example::print_source(data);
  const qm::MarkerSet& markerset = qm::builtin_markerset(data.markerset);

  qr::MultiViewOptions mo;  // 30 Hz
  // Every 20 degrees of azimuth, 0-60 degrees of elevation (90 views; the paper's grid has
  // 360, which `quadmotion reconstruct` uses by default): small enough for an example.
  mo.grid = qr::ViewGrid::parse("0:20:340", "0:15:60");
  const qr::MultiViewIndex mv = qr::MultiViewIndex::build(data.database, markerset, mo);
  std::printf("multi-view index: %lld entries (%d views), built in %.2f s\n",
              static_cast<long long>(mv.size()), mv.grid().size(), mv.build_seconds());

  qr::SyntheticInputOptions so;
  so.view = {100.0, 10.0};             // between two grid azimuths, a little above the horse
  so.frames = 150;                     // 5 s at 30 Hz
  const qr::ReconstructionOptions ro;  // defaults: k = 64, the view estimated and refined
  for (const qm::Motion* query : {&data.queries.front(), &data.queries.back()}) {
    const qr::Input2D input = qr::synthetic_input(*query, markerset, so);
    const qr::ReconstructionResult r = qr::reconstruct(mv, input, ro);
    const auto view = r.mean_view();
    std::printf(
        "%-34s (%s) from az %.0f el %.0f: estimated az %.1f el %.1f; mean error head+hooves %.2f cm "
        "(nearest neighbour %.2f, k-mean %.2f); %.1f frames/s\n",
        query->meta.name.c_str(), query->meta.label.c_str(), so.view.azimuth, so.view.elevation,
        view ? view->azimuth : -1.0, view ? view->elevation : -1.0, r.errors.at("full").at("head+hooves"),
        r.errors.at("nn").at("head+hooves"), r.errors.at("mean").at("head+hooves"),
        static_cast<double>(r.frames.size()) / r.seconds);
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "%s\n", e.what());
  return 1;
}
