// The station's HTTP server on Boost.Beast (http.hpp): the accept loop with its connection cap,
// the sessions (requests one after another on a kept-alive connection, or an event stream) with
// a deadline on every read, and the routes. What is decided from a request's header (Host,
// cross-site requests, the token) is in http_checks.cpp, the client (http_request) in
// http_client.cpp, the page's files are embedded at build time (web_files.hpp). Beast is only in
// these http*.cpp files (a translation unit with it takes long to build).
#include "crdbrd/station/http.hpp"

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <cmath>
#include <deque>
#include <iostream>
#include <fstream>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "crdbrd/planner/error.hpp"
#include "http_checks.hpp"
#include "web_files.hpp"

namespace crdbrd::station {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

HttpOptions http_options(const Config& config) {
  HttpOptions o;
  o.host = config.host();
  o.port = config.port();
  o.body_limit = config.limits.upload_bytes;
  o.allowed_hosts = config.hosts;
  o.max_connections = config.limits.connections;
  o.idle_timeout = std::chrono::milliseconds(std::llround(config.limits.idle_seconds * 1000));
  if (config.token_required()) o.token = load_or_create_token(config.data_dir);
  return o;
}

namespace {

/// A whole response must be written within this (a preview PDF to a slow client included).
constexpr std::chrono::seconds kWriteTimeout{60};
/// A last answer before the connection closes (a refusal, 408, 503 over the cap) and the reading
/// and dropping of what the client still sends after it: best effort for this long.
constexpr std::chrono::seconds kPartingTimeout{2};
/// Connections over the cap being answered 503 at a time; more are closed without an answer.
constexpr int kMaxTurnedAway = 16;
constexpr std::uint32_t kHeaderLimit = 16 * 1024;  // bytes
/// The accept loop's pause after an error (EMFILE, ENFILE, ENOBUFS, ENOMEM, ...): doubled on each
/// error in a row up to the maximum, reset by the next accepted connection.
constexpr std::chrono::milliseconds kAcceptPauseFirst{50}, kAcceptPauseMax{1000};

/// On every answer: the page loads only its own files and cannot be framed, no answer is sniffed
/// as another type. No Access-Control-* header is ever sent, so no other origin reads an answer.
constexpr std::pair<const char*, const char*> kSecurityHeaders[] = {
    {"Content-Security-Policy",
     "default-src 'self'; img-src 'self' data: blob:; style-src 'self'; script-src 'self'; connect-src 'self'; "
     "frame-ancestors 'none'"},
    {"X-Frame-Options", "DENY"},
    {"X-Content-Type-Options", "nosniff"},
};

/// The Server and security header lines, for the answers written by hand (event stream, 503).
std::string fixed_header_lines() {
  std::string s = "Server: crdbrd-station\r\n";
  for (const auto& [name, value] : kSecurityHeaders) s += std::string(name) + ": " + value + "\r\n";
  return s;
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

template <class Fields>
std::optional<std::string> optional_field(const Fields& f, std::string_view name) {
  const auto it = f.find(beast::string_view(name.data(), name.size()));
  if (it == f.end()) return std::nullopt;
  return std::string(it->value());
}

/// What the checks (http_checks.hpp) look at in a request's header.
template <class Header>
RequestHead head_of(const Header& req) {
  RequestHead h;
  h.method = std::string(req.method_string());
  h.version = req.version();
  h.target = std::string(req.target());
  h.host_fields = static_cast<int>(req.count(http::field::host));
  h.host = std::string(req[http::field::host]);
  h.origin = optional_field(req, "Origin");
  h.fetch_site = optional_field(req, "Sec-Fetch-Site");
  h.client = std::string(req[kClientHeader]);
  h.authorization = std::string(req[http::field::authorization]);
  const std::string_view path = std::string_view(h.target).substr(0, h.target.find('?'));
  h.public_file = path != "/" && find_web_file(path) != nullptr;
  return h;
}

}  // namespace

/// What the connections share with the server.
struct ServerCore {
  ServerCore(Station& s, HttpOptions o)
      : station(s),
        options(std::move(o)),
        max_connections(connection_budget(options.max_connections, descriptor_limit(), s.config().machines.size(),
                                          s.config().workers)),
        over_capacity(over_capacity_answer()) {}
  Station& station;
  const HttpOptions options;
  const int max_connections;        ///< the effective cap (HttpServer::max_connections)
  const std::string over_capacity;  ///< the 503 a connection over the cap gets, as bytes
  /// This station's own address for its children (a job's editor submits here): the listening
  /// address, a wildcard one as loopback, and the bound port. Set before the first connection.
  std::string self_url;
  std::atomic<int> sessions{0};     ///< Session objects alive: each owns a connection
  std::atomic<int> turned_away{0};  ///< connections over the cap being answered
  std::mutex mutex;
  std::set<int> subscriptions;  // event streams' station subscriptions
  /// Submissions (reading the mesh). Released in stop() while the io_context still exists, since
  /// its queued work may own sessions.
  std::unique_ptr<net::thread_pool> blocking = std::make_unique<net::thread_pool>(2);

 private:
  std::string over_capacity_answer() const {
    std::string reason = "too many connections (limits.connections = " + std::to_string(max_connections);
    if (max_connections < options.max_connections)
      reason += ", lowered from " + std::to_string(options.max_connections) +
                " to fit the process' open-file limit, ulimit -n";
    reason += "); try again in a moment";
    const std::string body = json{{"error", reason}}.dump() + "\n";
    return "HTTP/1.1 503 Service Unavailable\r\n" + fixed_header_lines() +
           "Content-Type: application/json\r\nCache-Control: no-store\r\nRetry-After: 1\r\nConnection: close\r\n"
           "Content-Length: " +
           std::to_string(body.size()) + "\r\n\r\n" + body;
  }
};

struct HttpServer::Impl : ServerCore {
  net::io_context ioc;
  tcp::acceptor acceptor{ioc};
  net::steady_timer accept_pause{ioc};
  std::chrono::milliseconds accept_backoff{0};  // 0: the last accept succeeded
  std::vector<std::thread> threads;
  bool stopped = false;

  Impl(Station& s, HttpOptions o) : ServerCore(s, std::move(o)) {}
  void accept();
  void pause_accepting();
  void turn_away(tcp::socket socket);
};

namespace {

/// One connection: requests one after another (keep-alive), or an event stream. Every read and
/// write has a deadline (the timer cancels the socket's operation), so the session can still
/// answer after a timeout: a read without data for idle_timeout ends a body with a 408.
class Session : public std::enable_shared_from_this<Session> {
 public:
  /// `count`: what the session counts in while it lives (the server's sessions, or the
  /// connections over the cap being turned away).
  Session(tcp::socket&& socket, ServerCore& server, std::atomic<int>& count)
      : socket_(std::move(socket)), timer_(socket_.get_executor()), server_(server), count_(count) {
    ++count_;
  }
  ~Session() { --count_; }

  void run() {
    net::dispatch(socket_.get_executor(), [self = shared_from_this()] { self->read(); });
  }

  /// A connection over the cap: the 503 is written at once (a new connection's send buffer takes
  /// it without waiting), then the connection ends as after any last answer (part()).
  void turn_away() {
    net::dispatch(socket_.get_executor(), [self = shared_from_this()] {
      beast::error_code ec;
      self->socket_.non_blocking(true, ec);
      self->socket_.write_some(net::buffer(self->server_.over_capacity), ec);
      self->part();
    });
  }

 private:
  using Response = http::response<http::string_body>;

  tcp::socket socket_;
  net::steady_timer timer_;  // the deadline of the socket operation under way
  std::uint64_t deadline_ = 0;  // which deadline the timer is for (a late one is ignored)
  bool timed_out_ = false;      // the timer cancelled the operation under way
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  Clock::time_point header_deadline_;
  ServerCore& server_;
  std::atomic<int>& count_;
  bool closed_ = false;
  // Event stream.
  int subscription_ = 0;
  std::deque<std::string> queue_;
  bool writing_ = false;
  std::array<char, 512> sink_{};
  std::unique_ptr<net::steady_timer> ping_;

  // ---- deadlines ----

  /// The socket operation started next is cancelled at `t` (then timed_out_ is set).
  void expire_at(Clock::time_point t) {
    timer_.expires_at(t);
    timer_.async_wait([self = shared_from_this(), id = ++deadline_](beast::error_code ec) {
      if (ec || id != self->deadline_ || self->closed_) return;
      self->timed_out_ = true;
      beast::error_code ignored;
      self->socket_.cancel(ignored);
    });
  }
  void expire_after(Clock::duration d) { expire_at(Clock::now() + d); }
  void no_deadline() {
    ++deadline_;
    timer_.cancel();
  }
  /// Whether the operation that ended with `ec` was cut off by its deadline.
  bool timed_out(beast::error_code ec) {
    return std::exchange(timed_out_, false) && ec == net::error::operation_aborted;
  }
  Clock::duration idle() const { return server_.options.idle_timeout; }

  // ---- reading a request ----

  /// The next request. Its header is parsed as it arrives, each read with a deadline of
  /// idle_timeout (a connection kept alive that sends nothing is closed then, silently), and the
  /// whole header within twice that (a header that trickles in forever is cut off).
  void read() {
    parser_.emplace();
    parser_->body_limit(server_.options.body_limit);
    parser_->header_limit(kHeaderLimit);
    header_deadline_ = Clock::now() + 2 * idle();
    read_header();
  }

  void read_header() {
    if (buffer_.size() > 0) {
      beast::error_code ec;
      buffer_.consume(parser_->put(buffer_.data(), ec));
      if (ec && ec != http::error::need_more) return refuse_malformed(ec);
      if (parser_->is_header_done()) return on_header();
    }
    expire_at(std::min(Clock::now() + idle(), header_deadline_));
    socket_.async_read_some(buffer_.prepare(4096), [self = shared_from_this()](beast::error_code ec, std::size_t n) {
      self->buffer_.commit(n);
      self->timed_out_ = false;
      if (ec) return self->close();  // idle, too slow, or the client went away: nothing to answer
      self->read_header();
    });
  }

  /// The header alone: a refused request is answered before its body is read (http_checks.hpp:
  /// Host, cross-site, token); `Expect: 100-continue` is answered so clients send the body at once.
  void on_header() {
    const auto& req = parser_->get();
    if (const auto refusal = check_request(head_of(req), server_.options)) {
      const bool close_after = !parser_->is_done();
      Response r = error_response(refusal->status, refusal->reason, req.version(), !close_after && req.keep_alive());
      if (refusal->bearer_challenge) r.set(http::field::www_authenticate, "Bearer");
      if (refusal->status == 405) r.set(http::field::allow, "GET, POST");
      return send(std::move(r), close_after);
    }
    if (!parser_->is_done() && beast::iequals(req[http::field::expect], "100-continue")) {
      static const std::string kContinue = "HTTP/1.1 100 Continue\r\n\r\n";
      expire_after(kWriteTimeout);
      return net::async_write(socket_, net::buffer(kContinue),
                              [self = shared_from_this()](beast::error_code e, std::size_t) {
                                self->timed_out_ = false;
                                if (e) return self->close();
                                self->read_body();
                              });
    }
    read_body();
  }

  /// The body, a read at a time, each with its own deadline of idle_timeout: an upload that is
  /// slow but keeps coming is taken, one that stops gets a 408.
  void read_body() {
    if (parser_->is_done()) return handle(parser_->release());
    expire_after(idle());
    http::async_read_some(socket_, buffer_, *parser_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (self->timed_out(ec)) {
        const auto s = std::chrono::duration<double>(self->idle()).count();
        std::ostringstream seconds;
        seconds << s;
        return self->send(error_response(408, "no data for " + seconds.str() +
                                                  " s (limits.idle_seconds); the upload was not taken",
                                          11, false),
                          true, kPartingTimeout);
      }
      if (ec == http::error::end_of_stream || ec == net::error::eof || ec == net::error::connection_reset ||
          ec == net::error::operation_aborted)
        return self->close();
      if (ec) return self->refuse_malformed(ec);
      self->read_body();
    });
  }

  void refuse_malformed(beast::error_code ec) {
    if (ec == http::error::body_limit)
      return send(error_response(413, "the request body is larger than this station takes (" +
                                          std::to_string(server_.options.body_limit) + " bytes, limits.upload_bytes)",
                                 11, false),
                  true);
    send(error_response(400, std::string("malformed request: ") + ec.message(), 11, false), true);
  }

  // ---- answering ----

  static Response error_response(int status, const std::string& reason, unsigned version, bool keep_alive) {
    return json_response(status, json{{"error", reason}}, version, keep_alive);
  }

  static Response json_response(int status, const json& body, unsigned version, bool keep_alive) {
    Response r{static_cast<http::status>(status), version};
    r.set(http::field::content_type, "application/json");
    r.set(http::field::cache_control, "no-store");
    r.keep_alive(keep_alive);
    r.body() = body.dump() + "\n";
    r.prepare_payload();
    return r;
  }

  /// Writes `r` within `timeout`; then the next request, or (close_after, or the answer is not
  /// kept alive) the end of the connection.
  void send(Response&& r, bool close_after, Clock::duration timeout = kWriteTimeout) {
    r.set(http::field::server, "crdbrd-station");
    for (const auto& [name, value] : kSecurityHeaders) r.set(name, value);
    auto sp = std::make_shared<Response>(std::move(r));
    const bool close_it = close_after || !sp->keep_alive();
    expire_after(timeout);
    http::async_write(socket_, *sp, [self = shared_from_this(), sp, close_it](beast::error_code ec, std::size_t) {
      self->timed_out_ = false;
      if (ec) return self->close();
      if (close_it) return self->part();
      self->read();
    });
  }

  /// After the last answer: the sending side is shut (the client sees the answer's end), what the
  /// client still sends (the rest of a refused body) is read and dropped for at most
  /// kPartingTimeout, then the socket is closed — closing on unread bytes would reset the
  /// connection, and the client could lose the answer.
  void part() {
    beast::error_code ec;
    socket_.shutdown(tcp::socket::shutdown_send, ec);
    if (ec) return close();
    expire_after(kPartingTimeout);
    drain();
  }

  void drain() {
    socket_.async_read_some(net::buffer(sink_), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return self->close();
      self->drain();
    });
  }

  void handle(http::request<http::string_body>&& req) {
    no_deadline();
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

      if (const WebFile* page = find_web_file(target.substr(0, qm))) {
        only(get);
        Response r{http::status::ok, v};
        r.set(http::field::content_type, page->content_type);
        r.set(http::field::cache_control, "no-store");
        r.keep_alive(ka);
        r.body().assign(page->data, page->size);
        r.prepare_payload();
        return send(std::move(r), false);
      }
      if (path.empty() || path[0] != "api" || path.size() < 2)
        throw RequestError(404, "no such resource; the API is under /api/");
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
        // The job's design editor (Station::edit): POST opens it (or answers the open one), GET
        // shows it, POST .../edit/close ends it.
        if (path.size() == 4 && path[3] == "edit") {
          if (get) {
            const auto e = st.editor(id);
            if (!e) throw RequestError(404, "job " + std::to_string(id) + " has no editor open");
            return send(json_response(200, editor_answer(*e), v, ka), false);
          }
          only(post);
          return open_editor(id, v, ka);
        }
        if (path.size() == 5 && path[3] == "edit" && path[4] == "close") {
          only(post);
          st.close_editor(id);
          return send(json_response(200, st.to_json(st.job(id)), v, ka), false);
        }
        if (path.size() == 4 && path[3] != "files") {
          only(post);
          const std::string& action = path[3];
          if (action == "start") st.start(id);
          else if (action == "pause") st.pause(id);
          else if (action == "resume") st.resume(id);
          else if (action == "abort") st.abort(id);
          else throw RequestError(404, "no action " + sanitize_name(action) + " (start, pause, resume, abort, edit)");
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
      if (client) return error_response(400, e.what(), v, ka);
      return internal_error(e.what(), v, ka);
    } catch (const std::bad_alloc&) {
      return error_response(503, "out of memory", v, ka);
    } catch (const std::exception& e) {
      return internal_error(e.what(), v, ka);
    }
  }

  /// A failure of the station itself: its details (which may name the server's paths, e.g. the
  /// store's) go to the station's log, the client gets the fact.
  static Response internal_error(const std::string& detail, unsigned v, bool ka) {
    std::cerr << "crdbrd station: internal error answering a request: " << detail << "\n";
    return error_response(500, "internal error of the station (its log has the details)", v, ka);
  }

  /// A submission reads and checks the mesh: that runs on the server's pool of blocking work, so
  /// the connections' threads stay free; the answer comes back on this session's strand.
  void submit(Submission sub, unsigned v, bool ka) {
    net::post(*server_.blocking, [self = shared_from_this(), sub = std::move(sub), v, ka]() mutable {
      Response r;
      try {
        Station& st = self->server_.station;
        r = json_response(201, st.to_json(st.submit_job(sub)), v, ka);  // the job as queued
      } catch (...) {
        r = error_of_current(v, ka);
      }
      net::post(self->socket_.get_executor(),
                [self, r = std::move(r)]() mutable { self->send(std::move(r), false); });
    });
  }

  json editor_answer(const EditorSession& e) const {
    json j = {{"job", e.job}, {"url", e.url}, {"pid", e.pid}, {"started", e.started}};
    if (!server_.station.config().loopback())
      j["note"] = "the editor has no login, so it listens on the station computer's loopback only: open it in a "
                  "browser on the station's computer";
    return j;
  }

  /// Opening an editor starts a process and waits for its URL (seconds): on the pool of blocking
  /// work, as a submission.
  void open_editor(std::int64_t id, unsigned v, bool ka) {
    net::post(*server_.blocking, [self = shared_from_this(), id, v, ka]() mutable {
      Response r;
      try {
        r = json_response(200, self->editor_answer(self->server_.station.edit(id, self->server_.self_url)), v, ka);
      } catch (...) {
        r = error_of_current(v, ka);
      }
      net::post(self->socket_.get_executor(),
                [self, r = std::move(r)]() mutable { self->send(std::move(r), false); });
    });
  }

  // ---- server-sent events: no read deadline (a stream is idle by nature), but a connection ----

  void start_events(unsigned version) {
    no_deadline();
    queue_.push_back(std::string(version == 10 ? "HTTP/1.0" : "HTTP/1.1") + " 200 OK\r\n" + fixed_header_lines() +
                     "Content-Type: text/event-stream\r\nCache-Control: no-store\r\nConnection: close\r\n"
                     "X-Accel-Buffering: no\r\n\r\n");
    // The current machines first, so a client starts from the whole picture.
    for (const auto& m : server_.station.machines()) queue_.push_back(format("machine", Station::to_json(m)));
    auto weak = weak_from_this();
    auto executor = socket_.get_executor();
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
    socket_.async_read_some(net::buffer(sink_),
                            [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_sink(ec); });
    ping_ = std::make_unique<net::steady_timer>(socket_.get_executor());
    schedule_ping();
  }

  void on_sink(beast::error_code ec) {
    if (ec) return close();
    socket_.async_read_some(net::buffer(sink_),
                            [self = shared_from_this()](beast::error_code e, std::size_t) { self->on_sink(e); });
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
    net::async_write(socket_, net::buffer(queue_.front()),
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
    timer_.cancel();
    beast::error_code ec;
    socket_.shutdown(tcp::socket::shutdown_both, ec);
    socket_.close(ec);
  }
};

}  // namespace

/// One accept at a time. A connection over the cap is answered 503 and closed; an accept error
/// (out of descriptors, buffers or memory) pauses the loop — never a busy loop on a listening
/// socket that stays readable.
void HttpServer::Impl::accept() {
  acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec == net::error::operation_aborted || !acceptor.is_open()) return;
    if (ec) return pause_accepting();
    accept_backoff = std::chrono::milliseconds(0);
    if (sessions.load() >= max_connections) turn_away(std::move(socket));
    else std::make_shared<Session>(std::move(socket), *this, sessions)->run();
    accept();
  });
}

void HttpServer::Impl::pause_accepting() {
  accept_backoff = accept_backoff.count() == 0 ? kAcceptPauseFirst : std::min(2 * accept_backoff, kAcceptPauseMax);
  accept_pause.expires_after(accept_backoff);
  accept_pause.async_wait([this](beast::error_code ec) {
    if (ec || !acceptor.is_open()) return;
    accept();
  });
}

void HttpServer::Impl::turn_away(tcp::socket socket) {
  if (turned_away.load() < kMaxTurnedAway)
    return std::make_shared<Session>(std::move(socket), *this, turned_away)->turn_away();
  // Too many being answered already: this one only gets the 503 if it fits at once.
  beast::error_code ec;
  socket.non_blocking(true, ec);
  socket.write_some(net::buffer(over_capacity), ec);
  socket.close(ec);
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
  {
    const unsigned short bound = s.acceptor.local_endpoint(ec).port();
    const bool wildcard = address.is_unspecified();
    const bool v6 = address.is_v6();
    const std::string self_host = wildcard ? (v6 ? "::1" : "127.0.0.1") : address.to_string();
    s.self_url = "http://" + (v6 ? "[" + self_host + "]" : self_host) + ":" + std::to_string(bound) + "/";
  }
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

int HttpServer::max_connections() const { return impl_->max_connections; }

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

}  // namespace crdbrd::station
