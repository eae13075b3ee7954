// The editor's HTTP server on Boost.Beast (editor_server.hpp): the accept loop with its
// connection cap, and sessions that read a request's header, check it (crdbrd/http: the Host is
// the server's own address, nothing that changes anything from another site), read the body
// within its cap and carry it to the EditorService; its answer comes back on the session's
// strand, from whichever thread gave it. Beast is only in this file.
#include "crdbrd/editor/editor_server.hpp"

#include <atomic>
#include <utility>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>
#include <utility>

#include "crdbrd/http/request_checks.hpp"
#include "crdbrd/planner/error.hpp"

namespace crdbrd::editor {

namespace beast = boost::beast;
namespace bhttp = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {

constexpr std::uint32_t kHeaderLimit = 16 * 1024;  // bytes
constexpr std::chrono::seconds kWriteTimeout{60};
constexpr std::chrono::seconds kPartingTimeout{2};

const http::ServerWords kWords{"this editor", "the editor's own page", "the editor's page does"};

std::string error_body(const std::string& reason) { return nlohmann::json{{"error", reason}}.dump() + "\n"; }

template <class Fields>
std::optional<std::string> optional_field(const Fields& f, std::string_view name) {
  const auto it = f.find(beast::string_view(name.data(), name.size()));
  if (it == f.end()) return std::nullopt;
  return std::string(it->value());
}

}  // namespace

/// What the connections share with the server (a base of Impl: it outlives the io_context,
/// whose handlers still own sessions when it is destroyed).
struct ServerCore {
  ServerCore(EditorService& s, ServerOptions o) : service(s), options(std::move(o)) {}
  EditorService& service;
  const ServerOptions options;
  std::string bound_host;  ///< the address listened on, as text (for the Host check)
  std::atomic<int> sessions{0};
};

struct EditorServer::Impl : ServerCore {
  Impl(EditorService& s, ServerOptions o) : ServerCore(s, std::move(o)) {}
  net::io_context ioc;
  tcp::acceptor acceptor{ioc};
  std::vector<std::thread> threads;
  std::mutex mutex;
  bool stopped = false;
  void accept();
};

namespace {

using Response = bhttp::response<bhttp::string_body>;

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket&& socket, ServerCore& server) : stream_(std::move(socket)), server_(server) {
    ++server_.sessions;
  }
  ~Session() { --server_.sessions; }

  void run() {
    net::dispatch(stream_.get_executor(), [self = shared_from_this()] { self->read(); });
  }

 private:
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<bhttp::request_parser<bhttp::string_body>> parser_;
  ServerCore& server_;
  std::array<char, 1024> sink_{};

  void read() {
    parser_.emplace();
    parser_->body_limit(server_.options.body_limit);
    parser_->header_limit(kHeaderLimit);
    stream_.expires_after(server_.options.idle_timeout);
    bhttp::async_read_header(stream_, buffer_, *parser_,
                             [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_header(ec); });
  }

  /// The refusals from the header alone, before any body is read.
  std::optional<http::Refusal> check(const bhttp::request_parser<bhttp::string_body>::value_type& req) const {
    http::RequestHead h;
    h.method = std::string(req.method_string());
    h.version = req.version();
    h.target = std::string(req.target());
    h.host_fields = static_cast<int>(req.count(bhttp::field::host));
    h.host = std::string(req[bhttp::field::host]);
    h.origin = optional_field(req, "Origin");
    h.fetch_site = optional_field(req, "Sec-Fetch-Site");
    h.client = std::string(req[http::kClientHeader]);
    if (auto r = http::host_field_refusal(h)) return r;
    if (h.host_fields == 0) return http::Refusal{400, "a request needs a Host field"};
    const unsigned short port = stream_.socket().local_endpoint().port();
    if (!http::host_is_self(h.host, server_.bound_host, port))
      return http::Refusal{421, "Host " + http::shown(h.host) +
                                    " is not this editor's address: open it as the URL `crdbrd edit` printed "
                                    "(http://127.0.0.1:" + std::to_string(port) + "/ or localhost)"};
    if (auto r = http::cross_site_refusal(h, kWords)) return r;
    if (h.method != "GET" && h.method != "POST")
      return http::Refusal{405, "method " + http::shown(h.method) + " is not allowed: the editor takes GET and POST"};
    if (h.method == "POST") {
      const std::string type(req[bhttp::field::content_type]);
      if (type.rfind("application/json", 0) != 0)
        return http::Refusal{415, "a POST must carry Content-Type: application/json (got " +
                                      (type.empty() ? std::string("none") : http::shown(type)) + ")"};
    }
    return std::nullopt;
  }

  void on_header(beast::error_code ec) {
    if (ec == bhttp::error::header_limit)
      return send(plain_error(431, "the request's header is larger than 16 KB", 11, false), true);
    // (The parser checks a Content-Length against the body's cap with the header.)
    if (ec == bhttp::error::body_limit) return send(too_large(), true);
    if (ec) return close();  // idle, gone, or garbage: nothing to answer
    auto& req = parser_->get();
    if (const auto refusal = check(req)) {
      const bool close_after = !parser_->is_done();
      Response r = plain_error(refusal->status, refusal->reason, req.version(), !close_after && req.keep_alive());
      if (refusal->status == 405) r.set(bhttp::field::allow, "GET, POST");
      return send(std::move(r), close_after);
    }
    if (const auto length = parser_->content_length(); length && *length > server_.options.body_limit)
      return send(too_large(), true);
    if (!parser_->is_done() && beast::iequals(req[bhttp::field::expect], "100-continue")) {
      auto cont = std::make_shared<std::string>("HTTP/1.1 100 Continue\r\n\r\n");
      stream_.expires_after(kWriteTimeout);
      return net::async_write(stream_, net::buffer(*cont), [self = shared_from_this(), cont](beast::error_code e, std::size_t) {
        if (e) return self->close();
        self->read_body();
      });
    }
    read_body();
  }

  void read_body() {
    stream_.expires_after(server_.options.idle_timeout);
    bhttp::async_read(stream_, buffer_, *parser_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec == bhttp::error::body_limit) return self->send(self->too_large(), true);
      if (ec) return self->close();
      self->handle(self->parser_->release());
    });
  }

  Response too_large() const {
    return plain_error(413, "the request body is larger than the editor takes (" +
                                std::to_string(server_.options.body_limit) + " bytes)",
                       11, false);
  }

  static Response plain_error(int status, const std::string& reason, unsigned version, bool keep_alive) {
    Response r{static_cast<bhttp::status>(status), version};
    r.set(bhttp::field::content_type, "application/json");
    r.keep_alive(keep_alive);
    r.body() = error_body(reason);
    r.prepare_payload();
    return r;
  }

  void handle(bhttp::request<bhttp::string_body>&& req) {
    stream_.expires_never();  // planning takes what it takes; the client may go away meanwhile
    const unsigned version = req.version();
    const bool keep_alive = req.keep_alive();
    const std::string_view target(req.target().data(), req.target().size());
    EditorRequest er;
    er.method = std::string(req.method_string());
    er.path = std::string(target.substr(0, target.find('?')));
    er.body = std::move(req.body());
    auto executor = stream_.get_executor();
    server_.service.handle(std::move(er), [self = shared_from_this(), executor, version, keep_alive](EditorResponse r) {
      net::post(executor, [self, r = std::move(r), version, keep_alive]() mutable {
        Response res{static_cast<bhttp::status>(r.status), version};
        res.set(bhttp::field::content_type, r.content_type);
        res.keep_alive(keep_alive);
        res.body() = std::move(r.body);
        res.prepare_payload();
        self->send(std::move(res), false);
      });
    });
  }

  /// Writes `r` with the fixed headers; then the next request, or the end of the connection.
  void send(Response&& r, bool close_after) {
    r.set(bhttp::field::server, "crdbrd-editor");
    r.set(bhttp::field::cache_control, "no-store");
    r.set("Content-Security-Policy", server_.service.content_security_policy());
    r.set("X-Frame-Options", "DENY");
    r.set("X-Content-Type-Options", "nosniff");
    r.set("Referrer-Policy", "no-referrer");
    auto sp = std::make_shared<Response>(std::move(r));
    const bool close_it = close_after || !sp->keep_alive();
    stream_.expires_after(kWriteTimeout);
    bhttp::async_write(stream_, *sp, [self = shared_from_this(), sp, close_it](beast::error_code ec, std::size_t) {
      if (ec) return self->close();
      if (close_it) return self->part();
      self->read();
    });
  }

  /// After the last answer: the sending side shut, what the client still sends read and dropped
  /// for a moment (closing on unread bytes would reset the connection and lose the answer).
  void part() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    if (ec) return close();
    stream_.expires_after(kPartingTimeout);
    drain();
  }

  void drain() {
    stream_.async_read_some(net::buffer(sink_), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return self->close();
      self->drain();
    });
  }

  void close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
    stream_.socket().close(ec);
  }
};

}  // namespace

void EditorServer::Impl::accept() {
  acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec == net::error::operation_aborted || !acceptor.is_open()) return;
    if (!ec) {
      if (sessions.load() >= options.max_connections) {
        static const std::string busy = [] {
          const std::string body = error_body("too many connections to the editor at once; try again in a moment");
          return "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\nRetry-After: 1\r\n"
                 "Connection: close\r\nContent-Length: " +
                 std::to_string(body.size()) + "\r\n\r\n" + body;
        }();
        beast::error_code e;
        socket.non_blocking(true, e);
        socket.write_some(net::buffer(busy), e);
        socket.shutdown(tcp::socket::shutdown_both, e);
        socket.close(e);
      } else {
        std::make_shared<Session>(std::move(socket), *this)->run();
      }
    }
    accept();
  });
}

EditorServer::EditorServer(EditorService& service, ServerOptions options)
    : impl_(std::make_unique<Impl>(service, std::move(options))) {
  Impl& s = *impl_;
  beast::error_code ec;
  const std::string host = s.options.host == "localhost" ? "127.0.0.1" : s.options.host;
  const auto address = net::ip::make_address(host, ec);
  if (ec) throw Error(ExitCode::usage, "--host " + s.options.host + ": not an IP address (e.g. 127.0.0.1)");
  s.bound_host = address.to_string();
  const tcp::endpoint endpoint(address, s.options.port);
  s.acceptor.open(endpoint.protocol(), ec);
  if (!ec) s.acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) s.acceptor.bind(endpoint, ec);
  if (!ec) s.acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec)
    throw Error(ExitCode::device_error, "cannot listen on " + s.options.host + ":" + std::to_string(s.options.port) +
                                            ": " + ec.message() + " (another program on that port? --port 0 takes a free one)");
  s.accept();
  for (int i = 0; i < std::max(1, s.options.threads); ++i) s.threads.emplace_back([&s] { s.ioc.run(); });
}

EditorServer::~EditorServer() { stop(); }

unsigned short EditorServer::port() const {
  beast::error_code ec;
  return impl_->acceptor.local_endpoint(ec).port();
}

std::string EditorServer::url() const {
  const std::string& h = impl_->bound_host;
  return "http://" + (h.find(':') != std::string::npos ? "[" + h + "]" : h) + ":" + std::to_string(port()) + "/";
}

void EditorServer::stop() {
  Impl& s = *impl_;
  {
    std::lock_guard lock(s.mutex);
    if (s.stopped) return;
    s.stopped = true;
  }
  beast::error_code ec;
  s.acceptor.close(ec);
  s.ioc.stop();
  for (auto& t : s.threads)
    if (t.joinable()) t.join();
}

}  // namespace crdbrd::editor
