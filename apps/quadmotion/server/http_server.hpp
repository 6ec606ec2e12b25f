// The HTTP side of `quadmotion serve`: cpp-httplib (Debian's libcpp-httplib-dev) in front of
// Api::handle() and the viewer's static files. Kept free of httplib types so that serve.cpp
// and the tests include only this.
//
// Safety: binds the given host (the CLI's default is 127.0.0.1); bodies above
// max_body_bytes get 413 before they are read; read and write timeouts bound a slow client;
// static paths are resolved by static_relative_path() and then checked to stay inside the
// viewer folder (404 otherwise); only GET, HEAD and POST are routed.
#pragma once

#include <atomic>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "server/api.hpp"

namespace quadmotion::server {

struct HttpOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                   // 0 = any free port (port() tells which)
  std::filesystem::path viewer_dir;  // the bundled viewer (index.html, viewer.js); empty = API only
  size_t max_body_bytes = 8u << 20;
  int read_timeout_seconds = 10;
  int write_timeout_seconds = 10;
  int keep_alive_seconds = 5;
  int threads = 32;  // worker threads (each keep-alive connection holds one while open)
  bool IsValid(std::string* error) const;
};

class HttpServer {
 public:
  HttpServer(const Api& api, const HttpOptions& options);
  ~HttpServer();
  // Binds; throws InvalidArgument("quadmotion: serve: cannot listen on HOST:PORT") on failure.
  void bind();
  int port() const;
  // Serves until stop() (from any thread). Returns when every worker has finished.
  void run();
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace quadmotion::server
