#pragma once
/// \file http.hpp
/// The station's HTTP API (docs/station.md): JSON in and out, server-sent events for live
/// progress, the operator's page, a bearer token when required. Every request must name this
/// station in its Host (DNS rebinding), and one that changes something must carry
/// `X-Crdbrd-Client` and come from no other origin (a web page of another site can do nothing);
/// connections are capped and every read has its own idle timeout. Boost.Beast lives only in
/// http.cpp (the server) and http_client.cpp (http_request).
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "crdbrd/station/station.hpp"

namespace crdbrd::station {

struct HttpOptions {
  std::string host = "127.0.0.1";
  unsigned short port = 8040;   ///< 0: any free port (see HttpServer::port)
  std::string token;            ///< non-empty: every request needs `Authorization: Bearer TOKEN`
  std::uint64_t body_limit = 64ull << 20;
  int threads = 4;
  /// Names a request's Host may give besides IP addresses and `localhost` (lower case; the
  /// config's `hosts`). Any other name gets a 421.
  std::vector<std::string> allowed_hosts;
  /// Connections open at once, event streams included (limits.connections; lowered to what the
  /// process' open-file limit leaves room for, see HttpServer::max_connections). One more is
  /// answered 503 and closed.
  int max_connections = 128;
  /// A read that gets no byte for this long ends the connection (limits.idle_seconds): between
  /// requests silently, in a body with a 408. A header must be complete within twice this.
  std::chrono::milliseconds idle_timeout{30'000};
};

/// Options from the station's config (host, port, limits) and the token when the config needs
/// one (load_or_create_token).
HttpOptions http_options(const Config& config);

class HttpServer {
 public:
  /// Binds and starts serving on its own threads. Throws crdbrd::Error (device_error) when the
  /// address cannot be bound.
  HttpServer(Station& station, HttpOptions options);
  ~HttpServer();  ///< stop()
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  unsigned short port() const;
  std::string url() const;  ///< http://HOST:PORT/
  /// The connections it keeps open at once: options.max_connections, lowered so that a reserve
  /// of descriptors stays under the process' RLIMIT_NOFILE soft limit (64, 16 a machine, 8 a
  /// planning worker), at least 4.
  int max_connections() const;
  /// Closes the listener and every connection (event streams included); joins the threads.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A client's request to a station at `base_url` (http://HOST:PORT, optionally with a trailing
/// slash): the status and the body. It sends `Host: HOST:PORT` and `X-Crdbrd-Client: crdbrd`.
/// Throws crdbrd::Error (usage) for a URL it cannot use and (device_error) when the station
/// cannot be reached.
struct HttpReply {
  int status = 0;
  std::string body;
};
HttpReply http_request(const std::string& base_url, const std::string& method, const std::string& target,
                       const std::string& body = "", const std::string& token = "");

}  // namespace crdbrd::station
