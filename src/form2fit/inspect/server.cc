#include "form2fit/inspect/server.h"

#include <httplib.h>

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/common/json.h"
#include "form2fit/inspect/assets.h"
#include "form2fit/inspect/safe_path.h"

namespace form2fit::inspect {

namespace {

/// The longest request target served (a click's query is under 100 bytes).
constexpr size_t kMaxTarget = 2048;

void SendJsonError(httplib::Response& res, int status, const std::string& message) {
  res.status = status;
  res.set_content(Json{{"error", message}}.dump(-1, ' ', false, Json::error_handler_t::replace), "application/json");
}

/// What the raw target (before decoding) must not hold: NUL, dot segments, encoded dots, slashes,
/// backslashes and NULs (a second decoding anywhere would turn them into a traversal).
std::string TargetProblem(const std::string& target) {
  if (target.size() > kMaxTarget) return fmt::format("the request target is longer than {} bytes", kMaxTarget);
  if (target.empty() || target[0] != '/') return "the request target must start with '/'";
  std::string lower;
  for (char c : target) {
    if (c == '\0' || static_cast<unsigned char>(c) < 0x20) return "a control character in the request target";
    lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  for (const char* bad : {"%00", "%2e", "%2f", "%5c", "\\"})
    if (lower.find(bad) != std::string::npos) return fmt::format("'{}' in the request target", bad);
  const std::string path = lower.substr(0, lower.find('?'));
  auto ends_with = [&](const std::string& tail) { return path.size() >= tail.size() && path.compare(path.size() - tail.size(), tail.size(), tail) == 0; };
  if (path.find("/../") != std::string::npos || path.find("/./") != std::string::npos || ends_with("/..") || ends_with("/."))
    return "a '.' or '..' segment in the request path";
  return "";
}

}  // namespace

bool IsLoopback(const std::string& host) { return host == "127.0.0.1" || host == "::1" || host == "localhost"; }

struct Server::Impl {
  Inspector& inspector;
  ServeOptions options;
  httplib::Server http;
  int port = -1;

  Impl(Inspector& i, ServeOptions o) : inspector(i), options(std::move(o)) {
    const int threads = std::max(1, options.threads);
    http.new_task_queue = [threads] { return new httplib::ThreadPool(static_cast<size_t>(threads)); };
    http.set_read_timeout(options.read_timeout_s, 0);
    http.set_write_timeout(options.read_timeout_s, 0);
    http.set_payload_max_length(16 * 1024);
    http.set_keep_alive_max_count(100);
    // SO_REUSEADDR alone: httplib's default also sets SO_REUSEPORT, with which a second inspector
    // on the same port would bind too and take half of the requests.
    http.set_socket_options([](socket_t sock) {
      int yes = 1;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<const void*>(&yes), sizeof(yes));
    });
    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      res.set_header("X-Content-Type-Options", "nosniff");
      res.set_header("Cache-Control", "no-store");
      res.set_header("Content-Security-Policy", "default-src 'self'; img-src 'self' data:; style-src 'self'; script-src 'self'");
      if (req.method != "GET" && req.method != "HEAD") {
        SendJsonError(res, 405, fmt::format("{}: only GET is served", req.method.substr(0, 20)));
        return httplib::Server::HandlerResponse::Handled;
      }
      if (req.has_header("Transfer-Encoding") || req.get_header_value<uint64_t>("Content-Length") > 0) {
        SendJsonError(res, 413, "the inspector takes no request bodies");
        return httplib::Server::HandlerResponse::Handled;
      }
      const std::string problem = TargetProblem(req.target);
      if (!problem.empty()) {
        SendJsonError(res, 400, problem);
        return httplib::Server::HandlerResponse::Handled;
      }
      if (IsLoopback(options.host)) {  // a page of another site cannot reach the server through a name that points here
        const std::string host = req.get_header_value("Host");
        const std::string name = host.substr(0, host.rfind(':'));
        if (!host.empty() && !IsLoopback(name) && name != "[::1]") {
          SendJsonError(res, 403, fmt::format("Host '{}': the inspector answers only requests to the loopback address", host.substr(0, 80)));
          return httplib::Server::HandlerResponse::Handled;
        }
      }
      return httplib::Server::HandlerResponse::Unhandled;
    });
    http.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
      std::string what = "unknown error";
      try {
        if (ep) std::rethrow_exception(ep);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      SendJsonError(res, 500, fmt::format("internal error: {}", what));
    });
    http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (res.body.empty()) SendJsonError(res, res.status, fmt::format("{}: not served (status {})", req.path.substr(0, 200), res.status));
    });
    auto serve_asset = [](const std::string& name, httplib::Response& res) {
      const Asset* a = FindAsset(name);
      if (!a) return SendJsonError(res, 404, fmt::format("no asset '{}'", name.substr(0, 80)));
      res.set_content(std::string(a->bytes), ContentTypeOf(name).c_str());
    };
    http.Get("/", [serve_asset](const httplib::Request&, httplib::Response& res) { serve_asset("index.html", res); });
    http.Get(R"(/assets/([A-Za-z0-9_.-]+))",
             [serve_asset](const httplib::Request& req, httplib::Response& res) { serve_asset(req.matches[1].str(), res); });
    http.Get(R"(/api/([a-z0-9_./-]+))", [this](const httplib::Request& req, httplib::Response& res) {
      Params params;
      for (const auto& [key, value] : req.params) params[key] = value;
      const Reply r = inspector.Api(req.matches[1].str(), params);
      res.status = r.status;
      res.set_content(r.body, r.content_type.c_str());
    });
    http.Get(R"(/files/([a-z]+)/(.+))", [this](const httplib::Request& req, httplib::Response& res) {
      const Reply r = inspector.File(req.matches[1].str(), req.matches[2].str());
      res.status = r.status;
      res.set_content(r.body, r.content_type.c_str());
    });
  }
};

Server::Server(Inspector& inspector, ServeOptions options) : impl_(std::make_unique<Impl>(inspector, std::move(options))) {}

Server::~Server() { Stop(); }

int Server::Bind() {
  const ServeOptions& o = impl_->options;
  if (o.port < 0 || o.port > 65535) throw InputError(fmt::format("--port: {} is not a port (0-65535)", o.port));
  if (o.port == 0) {
    impl_->port = impl_->http.bind_to_any_port(o.host);
  } else {
    impl_->port = impl_->http.bind_to_port(o.host, o.port) ? o.port : -1;
  }
  if (impl_->port <= 0)
    throw InputError(fmt::format("--port: cannot listen on {}:{} (in use, or the address is not this machine's)", o.host, o.port));
  return impl_->port;
}

void Server::Listen() { impl_->http.listen_after_bind(); }

void Server::Stop() {
  if (impl_->http.is_running()) impl_->http.stop();
}

}  // namespace form2fit::inspect
