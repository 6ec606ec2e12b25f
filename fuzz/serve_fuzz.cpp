// libFuzzer target for the JSON API's request parsing (`quadmotion serve`): the input is
// "METHOD\nPATH\nQUERY\nBODY" (missing parts empty); every request must get a JSON answer
// with a documented status (200, 400, 403, 404, 405, 413, 422), never a crash, a 500 or a
// hang. The database is a small synthetic one made once in the temporary folder.
//   make fuzz && ./build-fuzz/fuzz/fuzz_serve fuzz/serve_corpus -max_total_time=120
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "quadmotion/synth.hpp"
#include "server/api.hpp"

namespace {

const quadmotion::server::Api& api() {
  static std::unique_ptr<quadmotion::server::Api> a = [] {
    const auto path = std::filesystem::temp_directory_path() / "quadmotion-fuzz-serve.qmdb";
    quadmotion::synth::SynthOptions o;
    o.horses = 2;
    o.trials = 1;
    o.seconds = 2;
    o.fps = 30;
    quadmotion::synth::create_database(o, path, true, false);
    quadmotion::server::ApiOptions ao;
    ao.database = path;
    ao.max_body_bytes = 64 * 1024;
    return std::make_unique<quadmotion::server::Api>(ao);
  }();
  return *a;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string in(reinterpret_cast<const char*>(data), size);
  std::string part[4];
  size_t pos = 0;
  for (int i = 0; i < 4; ++i) {
    const size_t nl = i < 3 ? in.find('\n', pos) : std::string::npos;
    part[i] = pos <= in.size() ? in.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos) : "";
    pos = nl == std::string::npos ? in.size() + 1 : nl + 1;
  }
  quadmotion::server::ApiRequest r{part[0], part[1], part[2], part[3]};
  const quadmotion::server::ApiResponse a = api().handle(r);
  const int s = a.status;
  if (!(s == 200 || s == 400 || s == 403 || s == 404 || s == 405 || s == 413 || s == 422)) std::abort();
  return 0;
}
