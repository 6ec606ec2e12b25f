// Speed of video tracking at 1280x720 (goal: at least 25 frames/s, real time): the whole
// pipeline on an mp4v file (decode, detection, Lucas-Kanade flow, assignment), the same on
// frames in memory, and detection alone per detector. Counters: frames_per_second (frames per
// wall second), and per frame the milliseconds of decode, detect, flow and assign as the
// tracker measures them. The test video (a 3 s synthetic trot) is rendered once, at start-up,
// into a temporary folder.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

#include "quadmotion/synth.hpp"
#include "quadmotion/video.hpp"

namespace qv = quadmotion::video;

namespace {

struct Fixture {
  std::filesystem::path dir, video;
  qv::GroundTruth truth;
  std::vector<qv::GrayImage> frames;
  std::vector<qv::KeyFrame> keys;
  Fixture() {
    dir = std::filesystem::temp_directory_path() / ("quadmotion-bench-video-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    qv::RenderOptions ro;
    ro.width = 1280, ro.height = 720;
    quadmotion::synth::SynthOptions so;
    so.markerset = "horse-vhdc";
    const auto motion = quadmotion::synth::video_motion(so, 2, quadmotion::synth::Gait::kTrot, 1, 3.0, ro);
    video = dir / "trot720.mp4";
    truth = qv::render_video(motion, ro, video);
    qv::render_frames(motion, ro, &frames);
    keys = truth.first_keyframes();
  }
  ~Fixture() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void set_counters(benchmark::State& state, const qv::TrackSummary& s, int64_t frames, double score) {
  state.counters["frames_per_second"] =
      benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  const double n = static_cast<double>(s.frames);
  state.counters["decode_ms"] = 1e3 * s.decode_seconds / n;
  state.counters["detect_ms"] = 1e3 * s.detect_seconds / n;
  state.counters["flow_ms"] = 1e3 * s.flow_seconds / n;
  state.counters["assign_ms"] = 1e3 * s.assign_seconds / n;
  state.counters["within_2px"] = score;
}

void BM_TrackVideo(benchmark::State& state) {
  auto& f = fixture();
  qv::TrackOptions o;
  o.detect.detector = state.range(0) ? qv::Detector::kMser : qv::Detector::kBlob;
  int64_t frames = 0;
  qv::TrackResult res;
  for (auto _ : state) {
    res = qv::track_video(f.video, o, f.keys);
    frames += res.summary.frames;
  }
  set_counters(state, res.summary, frames, qv::score_tracks(res.roles, f.truth).within_fraction);
  state.SetLabel(std::string("1280x720 mp4v, ") + qv::detector_name(o.detect.detector));
}
BENCHMARK(BM_TrackVideo)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

void BM_TrackFrames(benchmark::State& state) {
  auto& f = fixture();
  int64_t frames = 0;
  qv::TrackResult res;
  for (auto _ : state) {
    res = qv::track_frames(f.frames, 30.0, {}, f.keys);
    frames += res.summary.frames;
  }
  set_counters(state, res.summary, frames, qv::score_tracks(res.roles, f.truth).within_fraction);
  state.SetLabel("1280x720 in memory, blob");
}
BENCHMARK(BM_TrackFrames)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

void BM_Detect(benchmark::State& state) {
  auto& f = fixture();
  qv::DetectOptions o;
  o.detector = state.range(0) ? qv::Detector::kMser : qv::Detector::kBlob;
  int64_t frames = 0;
  size_t i = 0;
  for (auto _ : state) {
    auto d = qv::detect_markers(f.frames[i++ % f.frames.size()], o);
    benchmark::DoNotOptimize(d.data());
    ++frames;
  }
  state.counters["frames_per_second"] =
      benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.SetLabel(std::string("1280x720, ") + qv::detector_name(o.detector));
}
BENCHMARK(BM_Detect)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
