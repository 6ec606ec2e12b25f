// Example 4: online recognition of the gait, one marker frame at a time (the paper's section 5).
//
//   ./build/examples/04_stream_recognition
//
// StreamFeatures turns live marker frames at the recording's rate into F_M15 feature frames at
// 30 Hz (interpolating and normalising as they arrive); the Recognizer then costs one kNN
// search plus an update of the LNG window per frame. Only paths that reach back over the
// window (w = 10 frames) vote for their trial's class; kNN votes come along for comparison.
#include <cstdio>
#include <exception>
#include <map>
#include <span>
#include <string>

#include "example_data.hpp"
#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/recognition.hpp"

namespace qm = quadmotion;
namespace qr = quadmotion::recognition;

int main() try {
  const example::ExampleData data = example::load_example_data();
  example::print_source(data);
  const qm::MarkerSet& markerset = qm::builtin_markerset(data.markerset);

  qm::features::FeatureOptions fo;
  fo.set = qm::features::FeatureSet::kVel;  // F_M15vel, mm/s: the recognition default of the CLI
  fo.fps = 30.0;
  const qm::features::FeatureDatabase db = qm::features::build_feature_database(data.database, markerset, fo);
  const qm::index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  const qr::ClassMap classes = qr::class_map(db);  // the trials' labels: walk, trot

  // Default options (k = 256, w = 10, LNG voting); no distance gate in this example, so
  // every frame gets a class (evaluate() and the CLI calibrate one to answer "unknown").
  const qr::RecognizerOptions options;
  for (const qm::Motion& query : data.queries) {
    qr::Recognizer recognizer(db, index, classes, options);
    qr::StreamFeatures stream(markerset, fo.set, query.fps, fo.fps);
    std::map<std::string, int> lng_counts, knn_counts;
    int frames = 0;
    // The stream's columns are the marker set's markers in its order (x, y, z each).
    std::vector<float> frame(stream.columns());
    std::vector<int> column_marker;
    for (const auto& name : stream.marker_names()) column_marker.push_back(query.marker_index(name));
    for (int64_t f = 0; f < query.num_frames; ++f) {
      for (size_t i = 0; i < column_marker.size(); ++i)
        for (int a = 0; a < 3; ++a) frame[3 * i + a] = query.at(f, column_marker[i])[a];
      stream.add(frame, [&](const float* feature) {
        const qr::FrameResult& r = recognizer.push(feature);
        const qr::Votes& lng = r.votes(qr::Method::kLng);
        const qr::Votes& knn = r.votes(qr::Method::kKnn);
        ++lng_counts[lng.label < 0 ? "unknown" : classes.names[lng.label]];
        ++knn_counts[knn.label < 0 ? "unknown" : classes.names[knn.label]];
        ++frames;
      });
    }
    std::printf("%-34s truth %-5s %3d frames at 30 Hz; LNG:", query.meta.name.c_str(),
                query.meta.label.c_str(), frames);
    for (const auto& [label, n] : lng_counts) std::printf(" %s %.1f%%", label.c_str(), 100.0 * n / frames);
    std::printf("; kNN:");
    for (const auto& [label, n] : knn_counts) std::printf(" %s %.1f%%", label.c_str(), 100.0 * n / frames);
    std::printf("\n");
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "%s\n", e.what());
  return 1;
}
