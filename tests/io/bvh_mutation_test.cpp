// Mutation smoke test of the BVH reader: a few thousand damaged texts (tokens deleted,
// numbers changed, lines dropped or repeated, truncation) must each either read or throw
// quadmotion::Error; never crash, hang or throw anything else.
#include <gtest/gtest.h>

#include <chrono>
#include <random>
#include <string>
#include <vector>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "test_support.hpp"

namespace quadmotion::io {
namespace {

const char* kSmall =
    "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
    "Yrotation\n"
    "  JOINT Spine\n  {\n    OFFSET 0 0.2 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    End Site\n    {\n      OFFSET 0 0.1 0\n    }\n  }\n"
    "  JOINT Leg\n  {\n    OFFSET 0.1 -0.1 0\n    CHANNELS 3 Yrotation Xrotation Zrotation\n"
    "    End Site\n    {\n      OFFSET 0 -0.4 0\n    }\n  }\n}\n"
    "MOTION\nFrames: 3\nFrame Time: 0.0333333\n"
    "0 1 0 0 0 0 10 20 30 1 2 3\n0.1 1 0 5 0 0 11 21 31 1 2 3\n0.2 1 0 10 0 0 12 22 32 1 2 3\n";

// The hierarchy and the first `frames` frames of a real file, with "Frames:" rewritten.
std::string shortened(const std::string& text, int frames) {
  const size_t motion = text.find("MOTION");
  const size_t time = text.find("Frame Time", motion);
  if (motion == std::string::npos || time == std::string::npos) return text;
  size_t end = text.find('\n', time);
  for (int i = 0; i < frames && end != std::string::npos; ++i) end = text.find('\n', end + 1);
  std::string head = text.substr(0, motion) + "MOTION\nFrames: " + std::to_string(frames) + "\n" +
                     text.substr(time, (end == std::string::npos ? text.size() : end + 1) - time);
  return head;
}

std::vector<std::string> tokens_of(const std::string& s) {
  std::vector<std::string> t;
  size_t i = 0;
  while (i < s.size()) {
    const size_t j = s.find_first_of(" \t\r\n", i);
    const size_t end = j == std::string::npos ? s.size() : j;
    t.push_back(s.substr(i, end - i));
    if (j == std::string::npos) break;
    t.back() += s[j];
    i = j + 1;
  }
  return t;
}

std::string mutate(const std::string& seed, std::mt19937& rng) {
  std::vector<std::string> tok = tokens_of(seed);
  auto pick = [&](size_t n) { return std::uniform_int_distribution<size_t>(0, n - 1)(rng); };
  static const char* kReplacements[] = {
      "-1", "0", "7",     "1e308", "-1e308", "nan",     "inf",      "999999999999", "{", "}",
      "",   "x", "JOINT", "End",   "MOTION", "Frames:", "CHANNELS", "OFFSET",       "-", "."};
  const int kind = static_cast<int>(pick(6));
  const int edits = 1 + static_cast<int>(pick(3));
  for (int e = 0; e < edits && !tok.empty(); ++e) {
    const size_t i = pick(tok.size());
    switch (kind) {
      case 0:  // delete a token
        tok.erase(tok.begin() + static_cast<long>(i));
        break;
      case 1:  // replace a token (keeping its trailing blank)
        tok[i] = std::string(kReplacements[pick(std::size(kReplacements))]) +
                 (tok[i].empty() ? "" : tok[i].substr(tok[i].size() - 1));
        break;
      case 2:  // duplicate a token
        tok.insert(tok.begin() + static_cast<long>(i), tok[i]);
        break;
      case 3: {  // change a digit
        std::string& t = tok[i];
        const size_t d = t.find_first_of("0123456789");
        if (d != std::string::npos) t[d] = static_cast<char>('0' + pick(10));
        break;
      }
      default:
        break;
    }
  }
  std::string out;
  for (const auto& t : tok) out += t;
  if (kind == 4) out.resize(pick(out.size() + 1));                                      // truncate
  if (kind == 5 && !out.empty()) out[pick(out.size())] = static_cast<char>(pick(256));  // random byte
  return out;
}

TEST(BvhMutation, DamagedTextsReadOrThrowError) {
  std::vector<std::string> seeds = {kSmall};
  for (const char* rel : {"dog-mann/bvh/D1_010_KAN01_002.bvh", "human-cmu-bvh/131_03.bvh"}) {
    const auto p = testing::shared_path(rel);
    if (p.empty()) continue;
    std::string text;
    if (FILE* f = std::fopen(p.c_str(), "rb")) {
      char buf[65536];
      size_t n;
      while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
      std::fclose(f);
    }
    seeds.push_back(shortened(text, 4));
  }
  std::mt19937 rng(20141124);
  int read = 0, rejected = 0;
  const auto start = std::chrono::steady_clock::now();
  constexpr int kMutants = 4000;
  for (int i = 0; i < kMutants; ++i) {
    const std::string& seed = seeds[static_cast<size_t>(i) % seeds.size()];
    const std::string text = mutate(seed, rng);
    try {
      const Motion m = read_bvh_text(text, "mutant.bvh");
      m.validate();
      ++read;
    } catch (const Error&) {
      ++rejected;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "mutant " << i << " threw a non-quadmotion exception: " << e.what() << "\n"
                    << text.substr(0, 2000);
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(read + rejected, kMutants);
  // Most mutants are broken; some stay valid (a changed digit). Both kinds must occur.
  EXPECT_GT(rejected, kMutants / 4);
  EXPECT_GT(read, 50);
  std::printf("%d mutants: %d read, %d rejected, %.2f s\n", kMutants, read, rejected, seconds);
}

}  // namespace
}  // namespace quadmotion::io
