// Mutation smoke test of the C3D reader: thousands of damaged inputs (byte flips, random
// values in header words and parameter records, truncations) made from a written file and,
// when the shared data is there, from real DEC, MIPS and truncated Intel files. Each input
// must either read or throw quadmotion::Error; a crash, another exception type or (under
// the sanitizers) an out-of-bounds read fails the test.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <random>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "test_support.hpp"

namespace quadmotion::io {
namespace {

namespace fs = std::filesystem;

std::vector<std::byte> load(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::vector<char> c((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::vector<std::byte> b(c.size());
  if (!c.empty()) std::memcpy(b.data(), c.data(), c.size());
  return b;
}

std::vector<std::byte> written_seed() {
  std::vector<std::string> names;
  for (int k = 0; k < 6; ++k)
    names.push_back(std::string("M") += std::to_string(k));  // GCC 12: "M" + ... -Wrestrict
  Motion m(30, names, 100.0);
  for (size_t i = 0; i < m.xyz.size(); ++i) m.xyz[i] = static_cast<float>(i % 97) * 3.5f;
  for (int a = 0; a < 3; ++a) m.at(4, 2)[a] = kMissing;
  // Analog channels, a force platform and events, so that their parameters get damaged too.
  m.analog.rate = 200.0;
  m.analog.names = {"Fz", "EMG"};
  m.analog.units = {"N", "V"};
  m.analog.num_samples = 60;
  m.analog.samples.assign(120, 1.5f);
  ForcePlatform fp;
  fp.type = 2;
  fp.channels = {1, 2};
  m.analog.platforms.push_back(fp);
  m.events = {{"Foot Strike", "Left", "hoof lf", "", 0.05}, {"Foot Off", "Right", "hoof rf", "", 0.21}};
  const auto dir = quadmotion::testing::temp_dir("c3d-mutation");
  write_c3d(m, dir / "seed.c3d");
  auto b = load(dir / "seed.c3d");
  fs::remove_all(dir);
  return b;
}

struct Tally {
  int read = 0, rejected = 0;
};

void run_one(const std::vector<std::byte>& input, Tally& t, const std::string& what) {
  try {
    Warnings w;
    const Motion m = read_c3d_bytes(input, "mutant.c3d", &w);
    ASSERT_EQ(m.xyz.size(), static_cast<size_t>(m.num_frames) * m.markers.size() * 3) << what;
    ++t.read;
  } catch (const quadmotion::Error& e) {
    const std::string msg = e.what();
    ASSERT_EQ(msg.find('\n'), std::string::npos) << what << ": " << msg;
    ++t.rejected;
  } catch (const std::exception& e) {
    FAIL() << what << ": unexpected exception " << e.what();
  }
}

void mutate_seed(const std::vector<std::byte>& seed, int count, unsigned rng_seed, Tally& t) {
  std::mt19937 rng(rng_seed);
  const size_t n = seed.size();
  // the first bytes hold the header and parameters, where damage changes the layout
  const size_t head = std::min<size_t>(n, 8192);
  auto pick = [&](size_t limit) { return std::uniform_int_distribution<size_t>(0, limit - 1)(rng); };
  std::vector<std::byte> b;  // reused: fresh 100 KB buffers per mutant are slow under ASan
  b.reserve(n);
  for (int i = 0; i < count; ++i) {
    b.assign(seed.begin(), seed.end());
    const int kind = static_cast<int>(rng() % 5);
    std::string what =
        "seed " + std::to_string(rng_seed) + " mutant " + std::to_string(i) + " kind " + std::to_string(kind);
    if (kind == 0) {  // flip random bytes, mostly in the header and parameters
      const int flips = 1 + static_cast<int>(rng() % 8);
      for (int k = 0; k < flips; ++k) b[pick(rng() % 4 ? head : n)] ^= std::byte(1u << (rng() % 8));
    } else if (kind == 1) {  // a random value in a header word
      const size_t w = pick(12) * 2;
      const uint16_t v = static_cast<uint16_t>(rng() % 3 == 0 ? 0xffff * (rng() % 2) : rng());
      b[w] = std::byte(v & 0xff);
      b[w + 1] = std::byte(v >> 8);
    } else if (kind == 2) {  // random 16-bit values into the parameter section
      const int writes = 1 + static_cast<int>(rng() % 4);
      for (int k = 0; k < writes && head > 514; ++k) {
        const size_t o = 512 + pick(head - 513);
        b[o] = std::byte(rng() & 0xff);
        b[o + 1] = std::byte(rng() & 0xff);
      }
    } else if (kind == 3) {  // truncation at a random length
      b.resize(rng() % 2 ? pick(n + 1) : pick(head + 1));
    } else {  // a flip and a truncation together
      b[pick(head)] = std::byte(rng() & 0xff);
      b.resize(n / 2 + pick(n / 2 + 1));
    }
    run_one(b, t, what);
    if (::testing::Test::HasFatalFailure()) return;
  }
}

TEST(C3dMutation, DamagedInputsReadOrThrowQuadmotionError) {
  std::vector<std::pair<std::string, std::vector<std::byte>>> seeds = {{"written", written_seed()}};
  for (const char* rel : {"c3d/c3d-org/sample_02/dec_int.c3d", "c3d/c3d-org/sample_02/sgi_real.c3d",
                          "c3d/ezc3d/Optotrak.c3d"}) {
    const auto p = quadmotion::testing::shared_path(rel);
    if (!p.empty()) seeds.emplace_back(rel, load(p));
  }
  if (seeds.size() == 1) std::cerr << "shared data not found: mutating the written seed only\n";
  Tally total;
  const int per_seed = 3200 / static_cast<int>(seeds.size());
  for (size_t s = 0; s < seeds.size(); ++s) {
    // the unmutated seed itself reads
    Tally t;
    run_one(seeds[s].second, t, seeds[s].first);
    ASSERT_EQ(t.read, 1) << seeds[s].first;
    mutate_seed(seeds[s].second, per_seed, static_cast<unsigned>(1000 + s), total);
    if (HasFatalFailure()) return;
  }
  std::cerr << "c3d mutants: " << total.read << " read, " << total.rejected << " rejected\n";
  EXPECT_EQ(total.read + total.rejected, per_seed * static_cast<int>(seeds.size()));
  // both outcomes occur: damage is detected, and harmless damage (data bytes) still reads
  EXPECT_GT(total.rejected, 100);
  EXPECT_GT(total.read, 100);
}

}  // namespace
}  // namespace quadmotion::io
