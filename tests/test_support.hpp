// Helpers shared by the tests: where the shared real data lives, and running the CLI.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace quadmotion::testing {

inline std::filesystem::path shared_data() { return QUADMOTION_SHARED_DATA; }

// Path below ../shared/data; empty when it does not exist (the caller skips).
inline std::filesystem::path shared_path(const std::string& rel) {
  auto p = shared_data() / rel;
  return std::filesystem::exists(p) ? p : std::filesystem::path{};
}

// A fresh, empty temporary directory for one test.
inline std::filesystem::path temp_dir(const std::string& name) {
  auto p =
      std::filesystem::temp_directory_path() / ("quadmotion-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs the quadmotion CLI with the given argument string (shell-quoted by the caller).
inline CommandResult run_cli(const std::string& args, const std::string& stdin_file = "") {
  auto dir = std::filesystem::temp_directory_path();
  static int counter = 0;
  std::string tag = std::to_string(::getpid()) + "-" + std::to_string(counter++);
  auto out = dir / ("qm-out-" + tag), err = dir / ("qm-err-" + tag);
  std::string cmd = std::string(QUADMOTION_CLI) + " " + args + " >" + out.string() + " 2>" + err.string();
  if (!stdin_file.empty()) cmd += " <" + stdin_file;
  int rc = std::system(cmd.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  auto slurp = [](const std::filesystem::path& p) {
    std::string s;
    if (FILE* f = std::fopen(p.c_str(), "rb")) {
      char buf[4096];
      size_t n;
      while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
      std::fclose(f);
    }
    return s;
  };
  r.out = slurp(out);
  r.err = slurp(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

}  // namespace quadmotion::testing

#define QM_SHARED_OR_SKIP(var, rel)                         \
  const auto var = ::quadmotion::testing::shared_path(rel); \
  if (var.empty()) GTEST_SKIP() << "shared data not found: " << (::quadmotion::testing::shared_data() / rel)
