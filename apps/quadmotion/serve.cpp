// `quadmotion serve DB [--host 127.0.0.1] [--port 8080] [--writable]`: the viewer and the JSON
// API over one database (server/api.hpp, server/http_server.hpp; routes in docs/server.md).
// SIGINT and SIGTERM stop it cleanly: both are blocked in every thread and taken by one
// thread with sigwait(), which stops the server; run() returns once the workers are done.
#include <fmt/format.h>
#include <malloc.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <mutex>
#include <thread>

#include "commands.hpp"
#include "quadmotion/error.hpp"
#include "server/api.hpp"
#include "server/http_server.hpp"

namespace quadmotion::cli {
namespace {

namespace fs = std::filesystem;

// Seconds a stop signal waits for the requests in flight.
constexpr int kGraceSeconds = 5;

struct ServeArgs {
  std::string db, host = "127.0.0.1", viewer;
  int port = 8080, threads = 32;
  double max_upload_mb = 8;
  bool writable = false;
};

// The bundled viewer beside the executable (the build writes it to <build>/viewer).
fs::path default_viewer_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path("viewer") : exe.parent_path() / "viewer";
}

bool is_loopback(const std::string& host) {
  return host == "127.0.0.1" || host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

void run_serve(const ServeArgs& a) {
  // glibc gives each request thread its own malloc arena, and the pool's arenas grow one by
  // one under load (the load test: 150 -> 167 MB over its second half with the default,
  // flat at 118.5 MB with 4 arenas): two arenas per core keep the server's memory flat.
  if (!std::getenv("MALLOC_ARENA_MAX"))
    mallopt(M_ARENA_MAX, 2 * static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  if (!(a.max_upload_mb > 0 && a.max_upload_mb <= 1024))
    throw InvalidArgument(
        fmt::format("quadmotion: serve: --max-upload-mb must lie in (0, 1024], found {:g}", a.max_upload_mb));
  server::ApiOptions ao;
  ao.database = a.db;
  ao.writable = a.writable;
  ao.max_body_bytes = static_cast<size_t>(a.max_upload_mb * 1024 * 1024);
  server::HttpOptions ho;
  ho.host = a.host;
  ho.port = a.port;
  ho.threads = a.threads;
  ho.max_body_bytes = ao.max_body_bytes;
  ho.viewer_dir = a.viewer.empty() ? default_viewer_dir() : fs::path(a.viewer);
  if (a.viewer.empty() && !fs::is_directory(ho.viewer_dir)) {
    std::fprintf(
        stderr,
        "quadmotion: serve: warning: no viewer at %s (build the `viewer` target): serving the API only\n",
        ho.viewer_dir.c_str());
    ho.viewer_dir.clear();
  }

  // Block the stop signals before any thread exists, so that only the waiter sees them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGUSR1);  // from run()'s thread when the server ends on its own
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  // A client that goes away mid-response must not kill the process.
  signal(SIGPIPE, SIG_IGN);

  const server::Api api(ao);
  server::HttpServer http(api, ho);
  http.bind();
  if (!is_loopback(a.host))
    std::fprintf(stderr,
                 "quadmotion: serve: warning: listening on %s: the API has no authentication; anyone who can "
                 "reach this address can read the database%s\n",
                 a.host.c_str(), a.writable ? " and write to it" : "");
  const std::string shown_host = a.host.find(':') != std::string::npos ? "[" + a.host + "]" : a.host;
  std::printf("quadmotion serve: http://%s:%d/ (%zu trials, %lld frames from %s, %s)\n", shown_host.c_str(),
              http.port(), api.trials(), static_cast<long long>(api.frames()), a.db.c_str(),
              a.writable ? "writable" : "read-only");
  std::fflush(stdout);

  std::atomic<int> received{0};
  std::mutex mutex;
  std::condition_variable finished_cv;
  bool finished = false;
  std::thread waiter([&] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    received = sig;
    if (sig == SIGUSR1) return;  // run() ended on its own
    http.stop();
    // Requests in flight finish within kGraceSeconds (a search takes milliseconds); a long
    // reconstruction is not waited for: the database is only read, or written in SQLite
    // transactions that an exit leaves as they were.
    std::unique_lock<std::mutex> lock(mutex);
    if (!finished_cv.wait_for(lock, std::chrono::seconds(kGraceSeconds), [&] { return finished; })) {
      std::fprintf(stderr, "quadmotion: serve: stopped (%s) with requests still running after %d s\n",
                   sig == SIGINT ? "SIGINT" : "SIGTERM", kGraceSeconds);
      std::fflush(stderr);
      std::_Exit(0);
    }
  });
  http.run();
  {
    std::lock_guard<std::mutex> lock(mutex);
    finished = true;
  }
  finished_cv.notify_all();
  if (received == 0) pthread_kill(waiter.native_handle(), SIGUSR1);
  waiter.join();
  if (received == SIGUSR1 || received == 0)
    throw InvalidArgument("quadmotion: serve: the server stopped unexpectedly");
  std::fprintf(stderr, "quadmotion: serve: stopped (%s)\n", received == SIGINT ? "SIGINT" : "SIGTERM");
}

}  // namespace

void add_serve_command(CLI::App& app) {
  auto a = std::make_shared<ServeArgs>();
  auto* cmd = app.add_subcommand("serve", "the 3D viewer in the browser and a JSON API over a database");
  cmd->add_option("db", a->db, "database file (.qmdb)")->required();
  cmd->add_option("--host", a->host, "address to listen on (anything but loopback warns: no authentication)")
      ->capture_default_str();
  cmd->add_option("--port", a->port, "port (0 = any free port)")->capture_default_str();
  cmd->add_flag("--writable", a->writable,
                "open the database read-write (POST /api/trials/ID/cycles stores)");
  cmd->add_option("--viewer", a->viewer,
                  "folder of the bundled viewer (default: viewer/ beside the executable)");
  cmd->add_option("--max-upload-mb", a->max_upload_mb, "largest POST body, MiB (larger: 413)")
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "worker threads")->capture_default_str();
  cmd->callback([a] { run_serve(*a); });
}

}  // namespace quadmotion::cli
