// The demo's recognition step: kNN and LNG voting leave-one-horse-out on the default
// synthetic database, figures like the paper's 4 and 5, headline rows.
#include <cstdio>

#include "demo.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/recognition.hpp"

namespace quadmotion::cli {

void demo_step_recognition(DemoContext& ctx) {
  const Database db = Database::open(ctx.database, /*read_only=*/true);
  recognition::EvalOptions options;
  options.exclude = retrieval::Exclude::kSameSubject;
  const recognition::EvalResult r = recognition::run_demo_evaluation(
      db, ctx.figures / "recognition", "figures/recognition/", *ctx.html, options);
  for (const auto& me : r.methods) {
    char value[64];
    std::snprintf(value, sizeof value, "%.2f%% (%lld frames)", 100 * me.known.accuracy(),
                  static_cast<long long>(me.known.frames));
    ctx.add_headline("recognition, leave-one-horse-out",
                     recognition::method_name(me.method) + " voting: frames correct", value);
  }
}

}  // namespace quadmotion::cli
