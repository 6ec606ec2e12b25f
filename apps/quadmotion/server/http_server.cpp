#include "server/http_server.hpp"

#include <httplib.h>

#include <fstream>
#include <map>
#include <sstream>

#include "quadmotion/error.hpp"
#include "server/params.hpp"

namespace quadmotion::server {
namespace {

namespace fs = std::filesystem;

std::string content_type_of(const std::string& rel) {
  const std::string ext = fs::path(rel).extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".ico") return "image/x-icon";
  return "application/octet-stream";
}

// Every regular file below the viewer folder, read once at start: a request can then only
// ever see these bytes (no path reaches the disk, symbolic links are not followed out).
std::map<std::string, std::string> load_viewer(const fs::path& dir) {
  std::map<std::string, std::string> files;
  if (dir.empty()) return files;
  if (!fs::is_directory(dir))
    throw InvalidArgument("quadmotion: serve: the viewer folder " + dir.string() +
                          " does not exist (build the viewer: cmake --build build --target viewer)");
  size_t total = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file() || e.is_symlink()) continue;
    const std::string rel = fs::relative(e.path(), dir).generic_string();
    if (!static_relative_path("/" + rel)) continue;  // hidden files and odd names are not served
    std::ifstream in(e.path(), std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    total += ss.str().size();
    if (total > (size_t{256} << 20))
      throw InvalidArgument("quadmotion: serve: the viewer folder " + dir.string() +
                            " holds more than 256 MB");
    files[rel] = ss.str();
  }
  return files;
}

void put(httplib::Response& res, const ApiResponse& r) {
  res.status = r.status;
  for (const auto& [k, v] : r.headers) res.set_header(k, v);
  res.set_header("Cache-Control", "no-store");
  res.set_content(r.body, r.content_type.c_str());
}

}  // namespace

bool HttpOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (host.empty()) return fail("--host is empty");
  if (port < 0 || port > 65535) return fail("--port must lie in [0, 65535], found " + std::to_string(port));
  if (threads < 1 || threads > 1024)
    return fail("--threads must lie in [1, 1024], found " + std::to_string(threads));
  if (read_timeout_seconds < 1 || write_timeout_seconds < 1 || keep_alive_seconds < 1)
    return fail("timeouts must be at least 1 s");
  if (max_body_bytes < 1024) return fail("the upload limit must be at least 1 KiB");
  return true;
}

struct HttpServer::Impl {
  const Api& api;
  HttpOptions options;
  httplib::Server server;
  std::map<std::string, std::string> files;
  int port = -1;

  Impl(const Api& a, const HttpOptions& o) : api(a), options(o) {}

  void serve_static(const httplib::Request& req, httplib::Response& res) const {
    // req.path is percent-decoded by httplib; the raw target is checked too, so that an
    // encoded separator or dot segment ("%2F", "%2e%2e") cannot slip past either form.
    const std::string raw = req.target.substr(0, req.target.find('?'));
    const auto rel = static_relative_path(req.path);
    if (!rel || raw.find("..") != std::string::npos || raw.find('\\') != std::string::npos) {
      put(res, error_response(400, "quadmotion: serve: the path " + req.path.substr(0, 100) +
                                       " leaves the viewer folder or is not a plain relative path"));
      return;
    }
    const auto it = files.find(*rel);
    if (it == files.end()) {
      put(res, error_response(404, "quadmotion: serve: no file " + rel->substr(0, 100) + " in the viewer"));
      return;
    }
    res.status = 200;
    res.set_header("Cache-Control", "no-cache");
    res.set_content(it->second, content_type_of(*rel).c_str());
  }

  void route(const httplib::Request& req, httplib::Response& res) const {
    if (req.path.rfind("/api/", 0) == 0 || req.path == "/api") {
      ApiRequest ar;
      ar.method = req.method;
      ar.path = req.path;
      const size_t q = req.target.find('?');
      ar.query = q == std::string::npos ? "" : req.target.substr(q + 1);
      ar.body = req.body;
      put(res, api.handle(ar));
      return;
    }
    if (req.method != "GET" && req.method != "HEAD") {
      put(res, error_response(405, "quadmotion: serve: static files take GET"));
      return;
    }
    serve_static(req, res);
  }
};

HttpServer::HttpServer(const Api& api, const HttpOptions& options)
    : impl_(std::make_unique<Impl>(api, options)) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: serve: " + error);
  impl_->files = load_viewer(options.viewer_dir);
  auto& s = impl_->server;
  const int threads = options.threads;
  s.new_task_queue = [threads] { return new httplib::ThreadPool(static_cast<size_t>(threads)); };
  s.set_payload_max_length(options.max_body_bytes);
  s.set_read_timeout(options.read_timeout_seconds, 0);
  s.set_write_timeout(options.write_timeout_seconds, 0);
  s.set_keep_alive_timeout(options.keep_alive_seconds);
  s.set_keep_alive_max_count(1000);
  // httplib writes the header and the body separately; with Nagle's algorithm a small body
  // then waits for the client's delayed ACK (measured: pose search p50 44 ms instead of
  // 0.3 ms from an httplib client without TCP_NODELAY).
  s.set_tcp_nodelay(true);
  Impl* impl = impl_.get();
  auto handler = [impl](const httplib::Request& req, httplib::Response& res) { impl->route(req, res); };
  s.Get(".*", handler);
  s.Post(".*", handler);
  auto not_allowed = [](const httplib::Request& req, httplib::Response& res) {
    put(res, error_response(405, "quadmotion: serve: method " + req.method.substr(0, 10) +
                                     " is not allowed (GET or POST)"));
  };
  s.Put(".*", not_allowed);
  s.Delete(".*", not_allowed);
  s.Patch(".*", not_allowed);
  s.Options(".*", not_allowed);
  // Errors httplib answers itself (a body over the limit: 413; a malformed request: 400).
  const size_t limit = options.max_body_bytes;
  s.set_error_handler([limit](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;  // an API error body is already there
    std::string message =
        "quadmotion: serve: the request failed with HTTP status " + std::to_string(res.status);
    if (res.status == 400) message = "quadmotion: serve: malformed HTTP request";
    if (res.status == 413) {
      message = "quadmotion: serve: the body is larger than the upload limit of " + std::to_string(limit) +
                " bytes";
      // httplib caps form-encoded bodies on its own (CPPHTTPLIB_FORM_URL_ENCODED_PAYLOAD_MAX_LENGTH).
      if (req.get_header_value("Content-Type") == "application/x-www-form-urlencoded")
        message = "quadmotion: serve: a form-encoded body may hold at most " +
                  std::to_string(CPPHTTPLIB_FORM_URL_ENCODED_PAYLOAD_MAX_LENGTH) +
                  " bytes: send files as text/csv or application/octet-stream";
    }
    res.set_content(error_response(res.status, message).body, "application/json");
  });
  s.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    std::string what = "unknown";
    try {
      std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    put(res, error_response(500, "quadmotion: serve: internal error: " + what));
  });
}

HttpServer::~HttpServer() = default;

void HttpServer::bind() {
  auto& s = impl_->server;
  if (impl_->options.port == 0)
    impl_->port = s.bind_to_any_port(impl_->options.host);
  else
    impl_->port = s.bind_to_port(impl_->options.host, impl_->options.port) ? impl_->options.port : -1;
  if (impl_->port < 0)
    throw InvalidArgument("quadmotion: serve: cannot listen on " + impl_->options.host + ":" +
                          std::to_string(impl_->options.port) +
                          " (in use, or not an address of this machine)");
}

int HttpServer::port() const { return impl_->port; }
void HttpServer::run() { impl_->server.listen_after_bind(); }
void HttpServer::stop() { impl_->server.stop(); }

}  // namespace quadmotion::server
