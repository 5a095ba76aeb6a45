#pragma once
/// `form2fit inspect`'s HTTP server (Debian's cpp-httplib, seen only by server.cc): the page and its
/// assets compiled into the binary (assets.h), GET /api/... answered by an Inspector, GET
/// /files/ROOT/... the given folders' files through ResolveUnder. Loopback by default; every
/// request is checked before routing (GET or HEAD only, a bounded target without NUL bytes, dot
/// segments or encoded separators, the Host header of the address served), and whatever a
/// handler throws becomes a 500 answer: the server keeps serving.

#include <memory>
#include <string>

#include "form2fit/inspect/inspector.h"

namespace form2fit::inspect {

struct ServeOptions {
  std::string host = "127.0.0.1";  ///< another address only with `form2fit inspect --host` (it warns).
  int port = 8765;                 ///< 0: any free port (tests).
  int threads = 8;                 ///< requests answered at once.
  int read_timeout_s = 5;          ///< a client that sends nothing for this long is dropped.
};

class Server {
 public:
  /// `inspector` must outlive the server.
  Server(Inspector& inspector, ServeOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;
  /// Binds the address; returns the port. @throws InputError "--port: ..." when it cannot.
  int Bind();
  /// Serves until Stop() (from another thread or a signal handler's thread). Bind() first.
  void Listen();
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Whether `host` is a loopback address ("127.0.0.1", "::1", "localhost").
bool IsLoopback(const std::string& host);

}  // namespace form2fit::inspect
