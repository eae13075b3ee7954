#pragma once
/// \file http.hpp
/// The station's HTTP API (docs/station.md): JSON in and out, server-sent events for live
/// progress, a bearer token when required. Boost.Beast lives only in http.cpp.
#include <memory>
#include <string>

#include "crdbrd/station/station.hpp"

namespace crdbrd::station {

struct HttpOptions {
  std::string host = "127.0.0.1";
  unsigned short port = 8040;   ///< 0: any free port (see HttpServer::port)
  std::string token;            ///< non-empty: every request needs `Authorization: Bearer TOKEN`
  std::uint64_t body_limit = 64ull << 20;
  int threads = 4;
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
  /// Closes the listener and every connection (event streams included); joins the threads.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A client's request to a station at `base_url` (http://HOST:PORT, optionally with a trailing
/// slash): the status and the body. Throws crdbrd::Error (usage) for a URL it cannot use and
/// (device_error) when the station cannot be reached.
struct HttpReply {
  int status = 0;
  std::string body;
};
HttpReply http_request(const std::string& base_url, const std::string& method, const std::string& target,
                       const std::string& body = "", const std::string& token = "");

}  // namespace crdbrd::station
