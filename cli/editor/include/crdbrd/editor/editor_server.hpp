#pragma once
/// \file editor_server.hpp
/// The design editor's HTTP server: carries requests to an EditorService. Loopback by default;
/// a Host that is not the server's own address is refused (421, DNS rebinding), a request that
/// changes something must carry X-Crdbrd-Client and JSON and come from no other origin (403,
/// 415), bodies are capped (413), connections too (503). Boost.Beast lives only in
/// editor_server.cpp.
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "crdbrd/editor/editor_service.hpp"

namespace crdbrd::editor {

struct ServerOptions {
  std::string host = "127.0.0.1";  ///< an IP address (or localhost)
  unsigned short port = 0;         ///< 0: any free port (see EditorServer::port)
  std::uint64_t body_limit = 1 << 20;  ///< bytes of a request body (a plan request is small)
  int max_connections = 8;             ///< more at once are answered 503 and closed
  int threads = 2;                     ///< I/O threads (planning is the service's own thread)
  std::chrono::milliseconds idle_timeout{30'000};  ///< a read that gets nothing for this long ends the connection
};

/// The service's answers are posted to the server's connections: stop() the server, then the
/// service (EditorService::stop), before the server is destroyed.
class EditorServer {
 public:
  /// Binds and serves on its own threads. Throws crdbrd::Error (usage for a host that is not an
  /// IP address, device_error when the address cannot be bound: e.g. the port is in use).
  EditorServer(EditorService& service, ServerOptions options);
  ~EditorServer();  ///< stop()
  EditorServer(const EditorServer&) = delete;
  EditorServer& operator=(const EditorServer&) = delete;

  unsigned short port() const;
  std::string url() const;  ///< http://HOST:PORT/
  /// Closes the listener and every connection, joins the threads.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace crdbrd::editor
