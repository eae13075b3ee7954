// The station's HTTP API on Boost.Beast — the only file that includes Beast (a translation unit
// with it takes long to build; keep it this one).
#include "crdbrd/station/http.hpp"

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <deque>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "crdbrd/planner/error.hpp"

namespace crdbrd::station {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;

extern const char* const kStationPage;  // page.cpp

HttpOptions http_options(const Config& config) {
  HttpOptions o;
  o.host = config.host();
  o.port = config.port();
  o.body_limit = config.limits.upload_bytes;
  if (config.token_required()) o.token = load_or_create_token(config.data_dir);
  return o;
}

namespace {

std::string url_decode(std::string_view s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '+') {
      out += ' ';
    } else if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
               std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out += static_cast<char>(std::stoi(std::string(s.substr(i + 1, 2)), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

std::map<std::string, std::string> parse_query(std::string_view q) {
  std::map<std::string, std::string> out;
  while (!q.empty()) {
    const std::size_t amp = q.find('&');
    const std::string_view part = q.substr(0, amp);
    if (!part.empty()) {
      const std::size_t eq = part.find('=');
      const std::string key = url_decode(part.substr(0, eq));
      const std::string value = eq == std::string_view::npos ? "" : url_decode(part.substr(eq + 1));
      if (out.count(key)) throw RequestError(400, "query parameter " + sanitize_name(key) + " given twice");
      out[key] = value;
    }
    if (amp == std::string_view::npos) break;
    q.remove_prefix(amp + 1);
  }
  return out;
}

std::vector<std::string> split_path(std::string_view p) {
  std::vector<std::string> out;
  while (!p.empty()) {
    if (p[0] == '/') {
      p.remove_prefix(1);
      continue;
    }
    const std::size_t slash = p.find('/');
    out.push_back(url_decode(p.substr(0, slash)));
    if (slash == std::string_view::npos) break;
    p.remove_prefix(slash);
  }
  return out;
}

std::int64_t job_id(const std::string& s) {
  if (s.empty() || s.size() > 15 || s.find_first_not_of("0123456789") != std::string::npos)
    throw RequestError(404, "no job " + sanitize_name(s));
  return std::stoll(s);
}

const char* content_type(const std::string& file) {
  auto ends = [&](const char* e) {
    const std::string x = e;
    return file.size() >= x.size() && file.compare(file.size() - x.size(), x.size(), x) == 0;
  };
  if (ends(".pdf")) return "application/pdf";
  if (ends(".png")) return "image/png";
  if (ends(".svg")) return "image/svg+xml";
  if (ends(".json")) return "application/json";
  return "text/plain; charset=utf-8";
}

bool same_token(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

}  // namespace

/// What the connections share with the server.
struct ServerCore {
  ServerCore(Station& s, HttpOptions o) : station(s), options(std::move(o)) {}
  Station& station;
  HttpOptions options;
  std::mutex mutex;
  std::set<int> subscriptions;  // event streams' station subscriptions
  /// Submissions (reading the mesh). Released in stop() while the io_context still exists, since
  /// its queued work may own sessions.
  std::unique_ptr<net::thread_pool> blocking = std::make_unique<net::thread_pool>(2);
};

struct HttpServer::Impl : ServerCore {
  net::io_context ioc;
  tcp::acceptor acceptor{ioc};
  std::vector<std::thread> threads;
  bool stopped = false;

  Impl(Station& s, HttpOptions o) : ServerCore(s, std::move(o)) {}
  void accept();
};

namespace {

/// One connection: requests one after another (keep-alive), or an event stream.
class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket&& socket, ServerCore& server) : stream_(std::move(socket)), server_(server) {}

  void run() {
    net::dispatch(stream_.get_executor(), [self = shared_from_this()] { self->read(); });
  }

 private:
  using Response = http::response<http::string_body>;

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  ServerCore& server_;
  // Event stream.
  int subscription_ = 0;
  std::deque<std::string> queue_;
  bool writing_ = false;
  bool closed_ = false;
  std::array<char, 256> sink_{};
  std::unique_ptr<net::steady_timer> ping_;

  void read() {
    parser_.emplace();
    parser_->body_limit(server_.options.body_limit);
    parser_->header_limit(16 * 1024);
    stream_.expires_after(std::chrono::seconds(60));
    http::async_read_header(stream_, buffer_, *parser_,
                            [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_header(ec); });
  }

  /// The token in `Authorization: Bearer TOKEN`, or, for a GET (what a browser fetches by
  /// itself: the page, a preview link, a thumbnail), in the query as `token=TOKEN`.
  template <class Request>
  bool authorized(const Request& req) const {
    const std::string& token = server_.options.token;
    if (same_token(std::string(req[http::field::authorization]), "Bearer " + token)) return true;
    if (req.method() != http::verb::get) return false;
    const std::string_view target(req.target().data(), req.target().size());
    const std::size_t qm = target.find('?');
    if (qm == std::string_view::npos) return false;
    try {
      const auto query = parse_query(target.substr(qm + 1));
      const auto it = query.find("token");
      return it != query.end() && same_token(it->second, token);
    } catch (const std::exception&) {  // a malformed query carries no token
      return false;
    }
  }

  /// The header alone: refused requests are answered before their body is read (no token, too
  /// large); `Expect: 100-continue` is answered so clients send the body at once.
  void on_header(beast::error_code ec) {
    if (ec) return on_read(ec);
    const auto& req = parser_->get();
    if (!server_.options.token.empty() && !authorized(req)) {
      Response r = error_response(401, "this station requires its token: Authorization: Bearer TOKEN "
                                       "(the token is in the station's data_dir/token)", req.version(), false);
      r.set(http::field::www_authenticate, "Bearer");
      return send(std::move(r), !parser_->is_done());
    }
    auto read_body = [self = shared_from_this()] {
      http::async_read(self->stream_, self->buffer_, *self->parser_,
                       [self](beast::error_code e, std::size_t) { self->on_read(e); });
    };
    if (!parser_->is_done() && beast::iequals(req[http::field::expect], "100-continue")) {
      static const std::string kContinue = "HTTP/1.1 100 Continue\r\n\r\n";
      return net::async_write(stream_, net::buffer(kContinue),
                              [self = shared_from_this(), read_body](beast::error_code e, std::size_t) {
                                if (e) return self->close();
                                read_body();
                              });
    }
    read_body();
  }

  void on_read(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == net::error::eof) return close();
    if (ec == http::error::body_limit)
      return send(error_response(413, "the request body is larger than this station takes (" +
                                          std::to_string(server_.options.body_limit) + " bytes, limits.upload_bytes)",
                                 11, false),
                  true);
    if (ec == beast::error::timeout || ec == net::error::operation_aborted || ec == net::error::connection_reset)
      return close();
    if (ec) return send(error_response(400, std::string("malformed request: ") + ec.message(), 11, false), true);
    handle(parser_->release());
  }

  static Response error_response(int status, const std::string& reason, unsigned version, bool keep_alive) {
    return json_response(status, json{{"error", reason}}, version, keep_alive);
  }

  static Response json_response(int status, const json& body, unsigned version, bool keep_alive) {
    Response r{static_cast<http::status>(status), version};
    r.set(http::field::server, "crdbrd-station");
    r.set(http::field::content_type, "application/json");
    r.set(http::field::cache_control, "no-store");
    r.keep_alive(keep_alive);
    r.body() = body.dump() + "\n";
    r.prepare_payload();
    return r;
  }

  void send(Response&& r, bool close_after) {
    auto sp = std::make_shared<Response>(std::move(r));
    stream_.expires_after(std::chrono::seconds(60));
    const bool close_it = close_after || !sp->keep_alive();
    http::async_write(stream_, *sp, [self = shared_from_this(), sp, close_it](beast::error_code ec, std::size_t) {
      if (ec || close_it) return self->close();
      self->read();
    });
  }

  void handle(http::request<http::string_body>&& req) {
    const unsigned v = req.version();
    const bool ka = req.keep_alive();
    try {
      const std::string_view target(req.target().data(), req.target().size());
      const std::size_t qm = target.find('?');
      const std::vector<std::string> path = split_path(target.substr(0, qm));
      const std::map<std::string, std::string> query =
          qm == std::string_view::npos ? std::map<std::string, std::string>{} : parse_query(target.substr(qm + 1));
      const http::verb method = req.method();
      const bool get = method == http::verb::get, post = method == http::verb::post;
      auto only = [&](bool ok) {
        if (!ok) throw RequestError(405, "method " + std::string(req.method_string()) + " is not allowed here");
      };
      Station& st = server_.station;

      if (path.empty()) {
        only(get);
        Response r{http::status::ok, v};
        r.set(http::field::content_type, "text/html; charset=utf-8");
        r.set(http::field::cache_control, "no-store");
        r.keep_alive(ka);
        r.body() = kStationPage;
        r.prepare_payload();
        return send(std::move(r), false);
      }
      if (path[0] != "api" || path.size() < 2) throw RequestError(404, "no such resource; the API is under /api/");
      if (path[1] == "machines" && path.size() == 2) {
        only(get);
        json ms = json::array();
        for (const auto& m : st.machines()) ms.push_back(Station::to_json(m));
        return send(json_response(200, {{"machines", ms}}, v, ka), false);
      }
      if (path[1] == "events" && path.size() == 2) {
        only(get);
        return start_events(v);
      }
      if (path[1] == "jobs") {
        if (path.size() == 2) {
          if (get) {
            json js = json::array();
            for (const auto& j : st.jobs()) js.push_back(st.to_json(j));
            return send(json_response(200, {{"jobs", js}}, v, ka), false);
          }
          only(post);
          Submission sub;
          for (const auto& [k, val] : query) {
            if (k == "name") sub.name = val;
            else if (k == "machine") sub.machine = val;
            else if (k == "source") {
              if (val != "mesh" && val != "job") throw RequestError(400, "source must be mesh or job");
              sub.job_folder = val == "job";
            }
            else sub.options[k] = val;
          }
          sub.body = std::move(req.body());
          return submit(std::move(sub), v, ka);
        }
        const std::int64_t id = job_id(path[2]);
        if (path.size() == 3) {
          only(get);
          return send(json_response(200, st.to_json(st.job(id), true), v, ka), false);
        }
        if (path.size() == 4 && path[3] != "files") {
          only(post);
          const std::string& action = path[3];
          if (action == "start") st.start(id);
          else if (action == "pause") st.pause(id);
          else if (action == "resume") st.resume(id);
          else if (action == "abort") st.abort(id);
          else throw RequestError(404, "no action " + sanitize_name(action) + " (start, pause, resume, abort)");
          return send(json_response(200, st.to_json(st.job(id)), v, ka), false);
        }
        if (path.size() == 5 && path[3] == "files") {
          only(get);
          const std::string file = st.job_file(id, path[4]);
          std::ifstream in(file, std::ios::binary);
          std::stringstream ss;
          ss << in.rdbuf();
          if (!in) throw RequestError(404, "job " + std::to_string(id) + ": cannot read " + path[4]);
          Response r{http::status::ok, v};
          r.set(http::field::content_type, content_type(path[4]));
          r.set(http::field::cache_control, "no-store");
          r.set(http::field::content_disposition, "inline; filename=\"" + path[4] + "\"");
          r.keep_alive(ka);
          r.body() = ss.str();
          r.prepare_payload();
          return send(std::move(r), false);
        }
      }
      throw RequestError(404, "no such resource");
    } catch (...) {
      return send(error_of_current(v, ka), false);
    }
  }

  /// The response to the exception being handled: its status and reason.
  static Response error_of_current(unsigned v, bool ka) {
    try {
      throw;
    } catch (const RequestError& e) {
      return error_response(e.status(), e.what(), v, ka);
    } catch (const Error& e) {
      const ExitCode c = e.code();
      const bool client = c == ExitCode::usage || c == ExitCode::bad_format || c == ExitCode::bad_mesh ||
                          c == ExitCode::file_unreadable;
      return error_response(client ? 400 : 500, e.what(), v, ka);
    } catch (const std::bad_alloc&) {
      return error_response(503, "out of memory", v, ka);
    } catch (const std::exception& e) {
      return error_response(500, std::string("internal error: ") + e.what(), v, ka);
    }
  }

  /// A submission reads and checks the mesh: that runs on the server's pool of blocking work, so
  /// the connections' threads stay free; the answer comes back on this session's strand.
  void submit(Submission sub, unsigned v, bool ka) {
    net::post(*server_.blocking, [self = shared_from_this(), sub = std::move(sub), v, ka]() mutable {
      Response r;
      try {
        Station& st = self->server_.station;
        const std::int64_t id = st.submit(sub);
        r = json_response(201, st.to_json(st.job(id)), v, ka);
      } catch (...) {
        r = error_of_current(v, ka);
      }
      net::post(self->stream_.get_executor(),
                [self, r = std::move(r)]() mutable { self->send(std::move(r), false); });
    });
  }

  // ---- server-sent events ----

  void start_events(unsigned version) {
    stream_.expires_never();
    auto header = std::make_shared<std::string>(
        std::string(version == 10 ? "HTTP/1.0" : "HTTP/1.1") +
        " 200 OK\r\nServer: crdbrd-station\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\n"
        "Connection: close\r\nX-Accel-Buffering: no\r\n\r\n");
    queue_.push_back(std::move(*header));
    // The current machines first, so a client starts from the whole picture.
    for (const auto& m : server_.station.machines()) queue_.push_back(format("machine", Station::to_json(m)));
    auto weak = weak_from_this();
    auto executor = stream_.get_executor();
    subscription_ = server_.station.subscribe([weak, executor](const StationEvent& e) {
      // Never own the session on the station's thread: lock it on the session's own strand.
      net::post(executor, [weak, text = format(e.kind, e.data)] {
        if (auto self = weak.lock()) self->enqueue(text);
      });
    });
    {
      std::lock_guard lock(server_.mutex);
      server_.subscriptions.insert(subscription_);
    }
    write_next();
    // A read that only ends when the client goes away.
    beast::get_lowest_layer(stream_).socket().async_read_some(
        net::buffer(sink_), [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_sink(ec); });
    ping_ = std::make_unique<net::steady_timer>(stream_.get_executor());
    schedule_ping();
  }

  void on_sink(beast::error_code ec) {
    if (ec) return close();
    beast::get_lowest_layer(stream_).socket().async_read_some(
        net::buffer(sink_), [self = shared_from_this()](beast::error_code e, std::size_t) { self->on_sink(e); });
  }

  void schedule_ping() {
    ping_->expires_after(std::chrono::seconds(15));
    ping_->async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || self->closed_) return;
      self->enqueue(": ping\n\n");
      self->schedule_ping();
    });
  }

  static std::string format(const std::string& kind, const json& data) {
    return "event: " + kind + "\ndata: " + data.dump() + "\n\n";
  }

  void enqueue(std::string text) {
    if (closed_) return;
    if (queue_.size() > 2000) return close();  // a client that does not read: let it go
    queue_.push_back(std::move(text));
    if (!writing_) write_next();
  }

  void write_next() {
    if (closed_ || queue_.empty()) {
      writing_ = false;
      return;
    }
    writing_ = true;
    net::async_write(beast::get_lowest_layer(stream_).socket(), net::buffer(queue_.front()),
                     [self = shared_from_this()](beast::error_code ec, std::size_t) {
                       if (ec) return self->close();
                       self->queue_.pop_front();
                       self->write_next();
                     });
  }

  void close() {
    if (closed_) return;
    closed_ = true;
    if (subscription_) {
      server_.station.unsubscribe(subscription_);
      std::lock_guard lock(server_.mutex);
      server_.subscriptions.erase(subscription_);
    }
    if (ping_) ping_->cancel();
    beast::error_code ec;
    beast::get_lowest_layer(stream_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(stream_).socket().close(ec);
  }
};

}  // namespace

void HttpServer::Impl::accept() {
  acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec) {
      if (ec == net::error::operation_aborted || !acceptor.is_open()) return;
    } else {
      std::make_shared<Session>(std::move(socket), *this)->run();
    }
    accept();
  });
}

HttpServer::HttpServer(Station& station, HttpOptions options)
    : impl_(std::make_unique<Impl>(station, std::move(options))) {
  Impl& s = *impl_;
  beast::error_code ec;
  const std::string host = s.options.host == "localhost" ? "127.0.0.1" : s.options.host;
  const auto address = net::ip::make_address(host, ec);
  if (ec) throw Error(ExitCode::usage, "listen: " + s.options.host + " is not an IP address");
  const tcp::endpoint endpoint(address, s.options.port);
  s.acceptor.open(endpoint.protocol(), ec);
  if (!ec) s.acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) s.acceptor.bind(endpoint, ec);
  if (!ec) s.acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec)
    throw Error(ExitCode::device_error, "cannot listen on " + s.options.host + ":" + std::to_string(s.options.port) +
                                            ": " + ec.message());
  s.accept();
  for (int i = 0; i < std::max(1, s.options.threads); ++i) s.threads.emplace_back([&s] { s.ioc.run(); });
}

HttpServer::~HttpServer() { stop(); }

unsigned short HttpServer::port() const {
  beast::error_code ec;
  return impl_->acceptor.local_endpoint(ec).port();
}

std::string HttpServer::url() const {
  const std::string& h = impl_->options.host;
  return "http://" + (h.find(':') != std::string::npos ? "[" + h + "]" : h) + ":" + std::to_string(port()) + "/";
}

void HttpServer::stop() {
  Impl& s = *impl_;
  {
    std::lock_guard lock(s.mutex);
    if (s.stopped) return;
    s.stopped = true;
  }
  s.blocking->join();  // submissions under way finish (their answers are posted to the sessions)
  s.ioc.stop();
  for (auto& t : s.threads)
    if (t.joinable()) t.join();
  s.blocking.reset();
  beast::error_code ec;
  s.acceptor.close(ec);
  std::set<int> subs;
  {
    std::lock_guard lock(s.mutex);
    subs.swap(s.subscriptions);
  }
  for (int id : subs) s.station.unsubscribe(id);
}

HttpReply http_request(const std::string& base_url, const std::string& method, const std::string& target,
                       const std::string& body, const std::string& token) {
  std::string rest = base_url;
  if (rest.rfind("http://", 0) != 0)
    throw Error(ExitCode::usage, "--station " + base_url + ": give the station's URL as http://HOST:PORT");
  rest = rest.substr(7);
  if (const std::size_t slash = rest.find('/'); slash != std::string::npos) rest = rest.substr(0, slash);
  std::string host = rest, port = "80";
  if (!rest.empty() && rest[0] == '[') {
    const std::size_t close = rest.find(']');
    if (close == std::string::npos) throw Error(ExitCode::usage, "--station " + base_url + ": bad address");
    host = rest.substr(1, close - 1);
    if (close + 1 < rest.size() && rest[close + 1] == ':') port = rest.substr(close + 2);
  } else if (const std::size_t colon = rest.rfind(':'); colon != std::string::npos) {
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
  }
  if (host.empty() || port.empty()) throw Error(ExitCode::usage, "--station " + base_url + ": give http://HOST:PORT");
  try {
    net::io_context ioc;
    tcp::resolver resolver(ioc);
    tcp::socket socket(ioc);
    net::connect(socket, resolver.resolve(host, port));
    const http::verb verb = http::string_to_verb(method);
    http::request<http::string_body> req{verb, target, 11};
    req.set(http::field::host, host);
    req.set(http::field::user_agent, "crdbrd");
    if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
    req.body() = body;
    req.prepare_payload();
    http::write(socket, req);
    beast::flat_buffer buffer;
    http::response_parser<http::string_body> parser;
    parser.body_limit(1ull << 30);
    http::read(socket, buffer, parser);
    beast::error_code ec;
    socket.shutdown(tcp::socket::shutdown_both, ec);
    return {static_cast<int>(parser.get().result_int()), parser.get().body()};
  } catch (const boost::system::system_error& e) {
    throw Error(ExitCode::device_error, "the station at " + base_url + " cannot be reached: " + e.code().message());
  }
}

}  // namespace crdbrd::station
