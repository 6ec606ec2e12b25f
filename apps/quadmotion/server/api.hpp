// The JSON API of `quadmotion serve` over one database, free of any HTTP library: a request
// (method, decoded path, raw query string, body) goes in, a response (status, content type,
// body) comes out. The HTTP layer (http_server.hpp), the tests, the load test and the fuzz
// target all call handle(). Routes and their JSON are documented in docs/server.md.
//
// Everything a request reads is loaded at construction and immutable afterwards (trials,
// motions, annotations, the pose feature database and its index), so handle() is safe to
// call from many threads at once. The recognition database (vel features at 30 Hz, its
// index and calibrated distance gate) and the multi-view index for reconstruction are built
// on first use, once, under std::call_once. Writes (only with `writable`) go through one
// mutex-guarded Database connection.
#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace quadmotion::server {

struct ApiRequest {
  std::string method = "GET";  // GET or POST
  std::string path;            // decoded, e.g. "/api/trials/3/frames"
  std::string query;           // raw query string without '?', e.g. "format=f32&fps=30"
  std::string body;            // POST body (already bounded by the HTTP layer)
};

struct ApiResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
};

struct ApiOptions {
  std::filesystem::path database;
  bool writable = false;  // open the database read-write (POST .../cycles may store)
  // Largest accepted POST body; larger bodies get 413 (the HTTP layer enforces it before
  // reading, handle() again for callers that skip that layer).
  size_t max_body_bytes = 8u << 20;
  bool IsValid(std::string* error) const;
};

class Api {
 public:
  // Opens and loads the database; throws quadmotion::Error (DatabaseError, InvalidArgument)
  // with the CLI's one-line message when it cannot.
  explicit Api(const ApiOptions& options);
  Api(const Api&) = delete;
  Api& operator=(const Api&) = delete;
  ~Api();

  // Never throws: errors become JSON {"status": code, "error": "quadmotion: ..."}.
  ApiResponse handle(const ApiRequest& request) const;

  // For the startup line: trials and frames loaded.
  size_t trials() const;
  int64_t frames() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// The JSON error body for a status and message.
ApiResponse error_response(int status, const std::string& message);

}  // namespace quadmotion::server
