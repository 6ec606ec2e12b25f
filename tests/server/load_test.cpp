// Load test of `quadmotion serve` on loopback, bounded in count and time (CTest
// `server.load`): the real CLI serves the default synthetic database (36,000 frames, as
// `quadmotion demo` makes it); 16 client threads, each with its own keep-alive connection,
// send 20,000 mixed requests (binary trial frames, pose kNN, LNG motion search, drawn by a
// fixed seed). It fails unless every request gets 200, the server's resident memory stays flat
// (the largest sample of the second half of the run within 5% + 8 MB of the sample at its
// middle), 40 clients that hang up mid-response and one that never finishes its request
// disturb nobody, and SIGINT stops the server with exit code 0. It prints p50/p99 per route
// (client-side wall time per request) and writes them to load-test.json in the working folder.
//   usage: test_server_load CLI [REQUESTS]
#include <arpa/inet.h>
#include <httplib.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kClients = 16;
constexpr int kDeadlineSeconds = 240;

int failures = 0;
void check(bool ok, const std::string& what) {
  std::printf("%s %s\n", ok ? "ok:  " : "FAIL:", what.c_str());
  if (!ok) ++failures;
}

long rss_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

struct Server {
  pid_t pid = -1;
  int port = 0;
  int err_fd = -1;
};

// Starts `CLI serve DB --port 0` with stdout and stderr piped; reads the port from its URL line.
Server start(const std::string& cli, const fs::path& db) {
  int out[2], err[2];
  if (pipe(out) != 0 || pipe(err) != 0) return {};
  Server s;
  s.pid = fork();
  if (s.pid == 0) {
    dup2(out[1], 1);
    dup2(err[1], 2);
    close(out[0]);
    close(err[0]);
    execl(cli.c_str(), cli.c_str(), "serve", db.c_str(), "--port", "0", "--viewer", "",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  close(out[1]);
  close(err[1]);
  s.err_fd = err[0];
  std::string text;
  char buf[512];
  const auto t0 = Clock::now();
  while (Clock::now() - t0 < std::chrono::seconds(60)) {
    const ssize_t n = read(out[0], buf, sizeof buf);
    if (n <= 0) break;
    text.append(buf, static_cast<size_t>(n));
    const size_t at = text.find("http://127.0.0.1:");
    if (at != std::string::npos && text.find('/', at + 17) != std::string::npos) {
      s.port = std::stoi(text.substr(at + 17));
      break;
    }
  }
  close(out[0]);
  return s;
}

int raw_connect(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

struct Route {
  std::string name, path;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s CLI [REQUESTS]\n", argv[0]);
    return 2;
  }
  signal(SIGPIPE, SIG_IGN);
  const std::string cli = argv[1];
  const int requests = argc > 2 ? std::stoi(argv[2]) : 20000;
  const fs::path dir = fs::temp_directory_path() / ("quadmotion-load-" + std::to_string(getpid()));
  fs::create_directories(dir);
  const fs::path db = dir / "demo.qmdb";
  if (std::system((cli + " synth -o " + db.string() + " --force > /dev/null").c_str()) != 0) {
    std::fprintf(stderr, "quadmotion synth failed\n");
    return 1;
  }
  const Server server = start(cli, db);
  if (server.port <= 0) {
    std::fprintf(stderr, "quadmotion serve did not print its URL\n");
    if (server.pid > 0) kill(server.pid, SIGKILL);
    return 1;
  }
  const auto started = Clock::now();
  auto out_of_time = [&] { return Clock::now() - started > std::chrono::seconds(kDeadlineSeconds); };

  httplib::Client probe("127.0.0.1", server.port);
  auto listing = probe.Get("/api/trials");
  std::vector<std::pair<int64_t, int64_t>> trials;  // id, frames
  int64_t total = 0;
  const nlohmann::json listed =
      listing && listing->status == 200 ? nlohmann::json::parse(listing->body) : nlohmann::json();
  if (listed.contains("trials"))
    for (const auto& t : listed["trials"]) {
      trials.emplace_back(t["id"].get<int64_t>(), t["frames"].get<int64_t>());
      total += t["frames"].get<int64_t>();
    }
  check(total == 36000,
        "the database has 36,000 frames (found " + std::to_string(total) + "; " +
            (listing ? "status " + std::to_string(listing->status) : httplib::to_string(listing.error())) +
            ")");
  if (trials.empty()) {
    kill(server.pid, SIGKILL);
    return 1;
  }

  // The requests, fixed by the seed: 40% frames, 45% pose search, 15% motion search.
  std::mt19937_64 rng(16);
  std::vector<Route> routes;
  const int warmup = 2000;
  for (int i = 0; i < warmup + requests; ++i) {
    const auto& [id, frames] = trials[rng() % trials.size()];
    const double u = std::uniform_real_distribution<double>(0, 1)(rng);
    const std::string t = std::to_string(id);
    if (u < 0.4) {
      routes.push_back({"frames (f32)", "/api/trials/" + t + "/frames?format=f32"});
    } else if (u < 0.85) {
      routes.push_back({"pose search (k 16)", "/api/search/pose?trial=" + t +
                                                  "&frame=" + std::to_string(rng() % frames) +
                                                  "&k=16&exclude=same-trial"});
    } else {
      const int64_t first = static_cast<int64_t>(rng() % static_cast<uint64_t>(frames - 60));
      routes.push_back({"motion search (60 frames, k 64)",
                        "/api/search/motion?trial=" + t + "&first=" + std::to_string(first) +
                            "&last=" + std::to_string(first + 59) + "&k=64&top=5&exclude=same-trial"});
    }
  }

  struct Sample {
    int route;  // index into names
    double ms;
    int status;
  };
  std::vector<std::string> names = {"frames (f32)", "pose search (k 16)", "motion search (60 frames, k 64)"};
  std::vector<Sample> samples;
  std::mutex samples_mutex;
  std::atomic<size_t> cursor{0};
  std::atomic<size_t> done{0};
  auto run = [&](size_t first, size_t last, bool keep) {
    cursor = first;
    std::vector<std::thread> threads;
    for (int c = 0; c < kClients; ++c)
      threads.emplace_back([&, last, keep] {
        httplib::Client client("127.0.0.1", server.port);
        client.set_keep_alive(true);
        client.set_read_timeout(30, 0);
        std::vector<Sample> mine;
        for (size_t i = cursor++; i < last && !out_of_time(); i = cursor++) {
          const auto t0 = Clock::now();
          auto r = client.Get(routes[i].path.c_str());
          const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
          const int route =
              static_cast<int>(std::find(names.begin(), names.end(), routes[i].name) - names.begin());
          mine.push_back({route, ms, r ? r->status : -1});
          ++done;
        }
        if (keep) {
          std::lock_guard<std::mutex> lock(samples_mutex);
          samples.insert(samples.end(), mine.begin(), mine.end());
        }
      });
    for (auto& t : threads) t.join();
  };
  run(0, warmup, false);

  // The measured run, with memory sampled every 250 ms and the rude clients beside it.
  std::vector<std::pair<size_t, long>> rss;  // (requests done, kB)
  std::atomic<bool> measuring{true};
  done = 0;
  std::thread sampler([&] {
    while (measuring) {
      rss.emplace_back(done.load(), rss_kb(server.pid));
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
  });
  int rude_ok = 0;
  std::thread rude([&] {
    // One request that never completes (a worker waits out the read timeout), then 40
    // clients that ask for a large JSON answer and hang up after its first bytes.
    const int half = raw_connect(server.port);
    const std::string partial =
        "POST /api/search/pose HTTP/1.1\r\nHost: x\r\nContent-Length: 100\r\n\r\n{\"fe";
    if (half >= 0) (void)!write(half, partial.data(), partial.size());
    for (int i = 0; i < 40 && !out_of_time(); ++i) {
      const int fd = raw_connect(server.port);
      if (fd < 0) continue;
      const std::string req = "GET /api/trials/" +
                              std::to_string(trials[static_cast<size_t>(i) % trials.size()].first) +
                              "/frames?format=json HTTP/1.1\r\nHost: x\r\n\r\n";
      (void)!write(fd, req.data(), req.size());
      char buf[256];
      if (read(fd, buf, sizeof buf) > 0) ++rude_ok;
      close(fd);  // mid-response: the answer is hundreds of kB
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (half >= 0) close(half);
  });
  const auto t0 = Clock::now();
  run(warmup, routes.size(), true);
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  rude.join();
  measuring = false;
  sampler.join();

  // Results per route.
  nlohmann::ordered_json j;
  j["database"] = "quadmotion synth (default: 30 trials, 36,000 frames at 120 Hz)";
  j["clients"] = kClients;
  j["requests"] = samples.size();
  j["seconds"] = seconds;
  j["requests_per_second"] = static_cast<double>(samples.size()) / seconds;
  int errors = 0;
  for (const auto& s : samples) errors += s.status == 200 ? 0 : 1;
  j["errors"] = errors;
  std::printf("%zu requests from %d clients in %.1f s (%.0f/s), %d errors\n", samples.size(), kClients,
              seconds, static_cast<double>(samples.size()) / seconds, errors);
  std::printf("| route | requests | p50 ms | p99 ms | max ms |\n|---|---|---|---|---|\n");
  double pose_p99 = 0;
  for (size_t r = 0; r < names.size(); ++r) {
    std::vector<double> ms;
    for (const auto& s : samples)
      if (s.route == static_cast<int>(r)) ms.push_back(s.ms);
    if (ms.empty()) continue;
    std::sort(ms.begin(), ms.end());
    auto pct = [&](double p) {
      return ms[std::min(ms.size() - 1, static_cast<size_t>(p / 100 * static_cast<double>(ms.size())))];
    };
    j["routes"][names[r]] = {
        {"requests", ms.size()}, {"p50_ms", pct(50)}, {"p99_ms", pct(99)}, {"max_ms", ms.back()}};
    std::printf("| %s | %zu | %.2f | %.2f | %.1f |\n", names[r].c_str(), ms.size(), pct(50), pct(99),
                ms.back());
    if (r == 1) pose_p99 = pct(99);
  }
  // One client alone, 1,000 requests of the same mix: the cost of a request without queueing.
  {
    httplib::Client client("127.0.0.1", server.port);
    client.set_keep_alive(true);
    std::map<std::string, std::vector<double>> alone;
    for (size_t i = 0; i < 1000 && !out_of_time(); ++i) {
      const auto t = Clock::now();
      auto r = client.Get(routes[i].path.c_str());
      alone[routes[i].name].push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
      if (!r || r->status != 200) ++errors;
    }
    std::printf("one client alone:\n| route | requests | p50 ms | p99 ms |\n|---|---|---|---|\n");
    for (auto& [name, ms] : alone) {
      std::sort(ms.begin(), ms.end());
      const double p50 = ms[ms.size() / 2], p99 = ms[std::min(ms.size() - 1, ms.size() * 99 / 100)];
      j["one_client"][name] = {{"requests", ms.size()}, {"p50_ms", p50}, {"p99_ms", p99}};
      std::printf("| %s | %zu | %.3f | %.3f |\n", name.c_str(), ms.size(), p50, p99);
    }
  }
  // Memory: flat means the second half never grows past the middle by more than 5% + 8 MB.
  long mid = -1, late_max = -1, first_kb = rss.empty() ? -1 : rss.front().second;
  for (const auto& [n, kb] : rss) {
    if (mid < 0 && n >= static_cast<size_t>(requests) / 2) mid = kb;
    if (n >= static_cast<size_t>(requests) / 2) late_max = std::max(late_max, kb);
  }
  j["rss_kb"] = {{"start", first_kb}, {"middle", mid}, {"second_half_max", late_max}};
  j["pose_search_p99_ms"] = pose_p99;
  std::printf("server RSS: %.1f MB at the start, %.1f MB at the middle, at most %.1f MB in the second half\n",
              static_cast<double>(first_kb) / 1024, static_cast<double>(mid) / 1024,
              static_cast<double>(late_max) / 1024);
  std::ofstream("load-test.json") << j.dump(2) << "\n";

  check(
      static_cast<int>(samples.size()) == requests,
      "all " + std::to_string(requests) + " requests sent within " + std::to_string(kDeadlineSeconds) + " s");
  check(errors == 0, std::to_string(errors) + " requests failed");
  check(mid > 0 && late_max <= static_cast<long>(static_cast<double>(mid) * 1.05) + 8192, "memory flat");
  check(rude_ok >= 30, std::to_string(rude_ok) + " of 40 rude clients got the first bytes before hanging up");
  auto after = probe.Get("/api/info");
  check(after && after->status == 200, "the server answers after the run");

  // SIGINT: exit code 0 within 10 s, and the stop line on stderr.
  kill(server.pid, SIGINT);
  int status = -1;
  const auto s0 = Clock::now();
  while (waitpid(server.pid, &status, WNOHANG) == 0) {
    if (Clock::now() - s0 > std::chrono::seconds(10)) {
      kill(server.pid, SIGKILL);
      waitpid(server.pid, &status, 0);
      check(false, "serve stops within 10 s of SIGINT");
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::string err;
  char buf[4096];
  ssize_t n;
  while ((n = read(server.err_fd, buf, sizeof buf)) > 0) err.append(buf, static_cast<size_t>(n));
  check(WIFEXITED(status) && WEXITSTATUS(status) == 0, "serve exits with code 0 on SIGINT");
  check(err.find("stopped (SIGINT)") != std::string::npos, "serve says it stopped: " + err.substr(0, 200));
  fs::remove_all(dir);
  std::printf("%d passed, %d failed\n", failures == 0 ? 1 : 0, failures == 0 ? 0 : 1);
  return failures == 0 ? 0 : 1;
}
