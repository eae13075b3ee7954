#pragma once
// A real HTTP client for the station tests (Boost.Beast, synchronous): one request per
// connection, and an event-stream reader on its own thread. It names the station in its Host
// (127.0.0.1:PORT) and sends X-Crdbrd-Client on every request but a GET, as the station's own
// clients do; a header given in `headers` replaces its own, and one given empty is left out
// (the tests of what the station refuses).
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

namespace station_test {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

struct Reply {
  int status = 0;
  std::string body;
  std::map<std::string, std::string> headers;
  nlohmann::json json() const { return nlohmann::json::parse(body); }
};

inline Reply request(unsigned short port, http::verb method, const std::string& target, const std::string& body = "",
                     const std::map<std::string, std::string>& headers = {}) {
  net::io_context ioc;
  tcp::socket socket(ioc);
  socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  http::request<http::string_body> req{method, target, 11};
  req.set(http::field::host, "127.0.0.1:" + std::to_string(port));
  if (method != http::verb::get && method != http::verb::head) req.set("X-Crdbrd-Client", "test");
  for (const auto& [k, v] : headers) {
    if (v.empty()) req.erase(k);
    else req.set(k, v);
  }
  req.body() = body;
  req.prepare_payload();
  http::write(socket, req);
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(1u << 30);
  http::read(socket, buffer, parser);
  Reply r;
  r.status = static_cast<int>(parser.get().result_int());
  r.body = parser.get().body();
  for (const auto& f : parser.get()) r.headers[std::string(f.name_string())] = std::string(f.value());
  beast::error_code ec;
  socket.shutdown(tcp::socket::shutdown_both, ec);
  return r;
}

inline Reply get(unsigned short port, const std::string& target, const std::map<std::string, std::string>& h = {}) {
  return request(port, http::verb::get, target, "", h);
}
inline Reply post(unsigned short port, const std::string& target, const std::string& body = "",
                  const std::map<std::string, std::string>& h = {}) {
  return request(port, http::verb::post, target, body, h);
}

/// Raw bytes to the server and whatever comes back until it closes (or 1 s passes quietly).
inline std::string raw(unsigned short port, const std::string& bytes) {
  net::io_context ioc;
  tcp::socket socket(ioc);
  socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  net::write(socket, net::buffer(bytes));
  std::string out;
  std::array<char, 4096> buf;
  timeval tv{1, 0};
  ::setsockopt(socket.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  for (;;) {
    const ssize_t n = ::recv(socket.native_handle(), buf.data(), buf.size(), 0);
    if (n <= 0) break;
    out.append(buf.data(), static_cast<std::size_t>(n));
  }
  return out;
}

/// GET /api/events on its own thread; text() is everything received so far.
class EventStream {
 public:
  explicit EventStream(unsigned short port, const std::string& auth = "") : socket_(ioc_) {
    socket_.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    std::string req = "GET /api/events HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                      "\r\nAccept: text/event-stream\r\n";
    if (!auth.empty()) req += "Authorization: " + auth + "\r\n";
    req += "\r\n";
    net::write(socket_, net::buffer(req));
    reader_ = std::thread([this] {
      std::array<char, 4096> buf;
      for (;;) {
        beast::error_code ec;
        const std::size_t n = socket_.read_some(net::buffer(buf), ec);
        if (ec) break;
        std::lock_guard lock(mutex_);
        text_.append(buf.data(), n);
      }
    });
  }
  ~EventStream() {
    beast::error_code ec;
    socket_.shutdown(tcp::socket::shutdown_both, ec);
    reader_.join();
  }
  std::string text() const {
    std::lock_guard lock(mutex_);
    return text_;
  }

 private:
  net::io_context ioc_;
  tcp::socket socket_;
  std::thread reader_;
  mutable std::mutex mutex_;
  std::string text_;
};

}  // namespace station_test
