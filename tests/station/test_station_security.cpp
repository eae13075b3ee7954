// What no web page, request or connection may do to a station that drives a laser (issue 15):
// a foreign Host (DNS rebinding) is refused, a request that changes something needs
// X-Crdbrd-Client and no other origin (a page of another site can send neither), no CORS
// preflight succeeds, the token's scheme in any case; the connection cap answers 503 and the
// station recovers, an accept loop out of descriptors pauses instead of spinning, a slow upload
// is taken while a stalled one gets a 408, a header that trickles forever is cut off.
//
// An in-process Station and HttpServer on port 0, and a client written here on POSIX sockets, so
// that every byte of a request is the test's.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "crdbrd/station/http.hpp"
#include "crdbrd/station/station.hpp"
#include "station_support.hpp"

namespace {

using namespace crdbrd::station;
using namespace station_test;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

const std::string kTetrahedron = "OFF\n4 4 0\n0 0 0\n10 0 0\n0 10 0\n0 0 10\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// A TCP connection to 127.0.0.1:port, by hand.
class Conn {
 public:
  explicit Conn(unsigned short port) : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    if (fd_ >= 0 && !connect_to(port)) {
      ::close(fd_);
      fd_ = -1;
    }
  }
  /// A socket made before (when no descriptor can be made any more), connected now.
  Conn(int fd, unsigned short port) : fd_(fd) { connected_ = connect_to(port); }
  ~Conn() {
    if (fd_ >= 0) ::close(fd_);
  }
  Conn(const Conn&) = delete;
  Conn& operator=(const Conn&) = delete;

  bool ok() const { return fd_ >= 0 && connected_; }
  bool send(const std::string& s) {
    for (std::size_t off = 0; off < s.size();) {
      const ssize_t n = ::send(fd_, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (n <= 0) return false;
      off += static_cast<std::size_t>(n);
    }
    return true;
  }
  /// Reads what is there within `seconds` (false: nothing came, or the server closed: closed()).
  bool read_some(double seconds) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(seconds * 1000)) <= 0) return false;
    char buf[8192];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n <= 0) {
      closed_ = true;
      return false;
    }
    text_.append(buf, static_cast<std::size_t>(n));
    return true;
  }
  /// Everything until the server closes the connection or `seconds` pass.
  const std::string& read_until_closed(double seconds) {
    const auto t0 = Clock::now();
    while (!closed_ && seconds_since(t0) < seconds) read_some(seconds - seconds_since(t0));
    return text_;
  }
  /// One whole answer (its header and its Content-Length of body), or what came in `seconds`.
  const std::string& read_answer(double seconds) {
    const auto t0 = Clock::now();
    while (!closed_ && seconds_since(t0) < seconds && !complete()) read_some(seconds - seconds_since(t0));
    return text_;
  }
  bool closed() const { return closed_; }
  const std::string& text() const { return text_; }
  int fd() const { return fd_; }

 private:
  int fd_;
  bool connected_ = true;
  bool closed_ = false;
  std::string text_;

  bool connect_to(unsigned short port) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    return ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  bool complete() const {
    const std::size_t end = text_.find("\r\n\r\n");
    if (end == std::string::npos) return false;
    std::string head = text_.substr(0, end);
    for (char& c : head) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const std::size_t cl = head.find("content-length:");
    const std::size_t length = cl == std::string::npos ? 0 : std::stoul(head.substr(cl + 15));
    return text_.size() >= end + 4 + length;
  }
};

/// An answer taken apart: status, header fields (names in lower case), body.
struct Answer {
  int status = 0;
  std::map<std::string, std::string> fields;
  std::string body, text;
  json json_body() const { return json::parse(body); }
  std::string error() const {
    try {
      return json_body().at("error").get<std::string>();
    } catch (const std::exception&) {
      return "(no JSON error in: " + text.substr(0, 300) + ")";
    }
  }
  bool has_access_control() const {
    for (const auto& [k, v] : fields)
      if (k.rfind("access-control-", 0) == 0) return true;
    return false;
  }
};

Answer parse_answer(const std::string& text) {
  Answer a;
  a.text = text;
  if (text.rfind("HTTP/1.", 0) != 0 || text.size() < 12) return a;
  a.status = std::atoi(text.c_str() + 9);
  const std::size_t end = text.find("\r\n\r\n");
  if (end == std::string::npos) return a;
  std::size_t line = text.find("\r\n") + 2;
  while (line < end) {
    const std::size_t next = text.find("\r\n", line);
    const std::string f = text.substr(line, next - line);
    const std::size_t colon = f.find(':');
    if (colon != std::string::npos) {
      std::string name = f.substr(0, colon);
      for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      a.fields[name] = f.substr(f.find_first_not_of(' ', colon + 1));
    }
    line = next + 2;
  }
  a.body = text.substr(end + 4);
  return a;
}

/// A request with exactly these header lines (Host included or not), the body's Content-Length
/// for a POST, and `Connection: close`.
std::string request_text(const std::string& method, const std::string& target, const std::vector<std::string>& lines,
                         const std::string& body = "") {
  std::string r = method + " " + target + " HTTP/1.1\r\n";
  for (const auto& l : lines) r += l + "\r\n";
  if (!body.empty() || method == "POST") r += "Content-Length: " + std::to_string(body.size()) + "\r\n";
  return r + "Connection: close\r\n\r\n" + body;
}

/// Reads on all of `conns` at once until `done()` or `seconds` pass.
template <class Done>
void read_all(std::vector<std::unique_ptr<Conn>>& conns, double seconds, Done done) {
  const auto t0 = Clock::now();
  while (!done() && seconds_since(t0) < seconds) {
    std::vector<pollfd> ps;
    std::vector<Conn*> open;
    for (auto& c : conns)
      if (!c->closed()) {
        ps.push_back({c->fd(), POLLIN, 0});
        open.push_back(c.get());
      }
    if (ps.empty() || ::poll(ps.data(), ps.size(), 50) < 0) return;
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (ps[i].revents) open[i]->read_some(0);
  }
}

Answer ask(unsigned short port, const std::string& text) {
  Conn c(port);
  if (!c.ok() || !c.send(text)) return {};
  return parse_answer(c.read_answer(10));
}

class StationSecurity : public ::testing::Test {
 protected:
  Scratch scratch_;
  std::unique_ptr<Station> station_;
  std::unique_ptr<HttpServer> server_;
  unsigned short port_ = 0;

  Config config() const {
    Config c;
    c.data_dir = (scratch_.dir() / "data").string();
    c.worker_executable = crdbrd_bin();
    c.machines.push_back({"laser", "sim:grbl", "grbl-co2-600", 400});
    c.limits.upload_bytes = 1 << 20;
    c.hosts = {"workshop.local"};
    return c;
  }
  void start(const Config& c) {
    station_ = std::make_unique<Station>(c);
    HttpOptions o = http_options(c);
    o.port = 0;
    server_ = std::make_unique<HttpServer>(*station_, o);
    port_ = server_->port();
  }
  std::string host() const { return "Host: 127.0.0.1:" + std::to_string(port_); }
  /// The elephant, planned and waiting for the operator's start.
  std::int64_t ready_job() {
    Submission sub;
    sub.name = "elephant.off";
    sub.body = slurp(mesh_dir() / "elephant.off");
    sub.options = {{"grid", "2"}, {"sheet", "600x400"}, {"nest-time", "0.3"}};
    const std::int64_t id = station_->submit(sub);
    EXPECT_TRUE(eventually([&] { return state(id) == "ready"; }, 120)) << state(id);
    return id;
  }
  std::string state(std::int64_t id) const { return job_state_name(station_->job(id).state); }
  std::string machine_state() const { return machine_state_name(station_->machines().at(0).state); }
  Answer get(const std::string& target, std::vector<std::string> lines = {}) const {
    lines.insert(lines.begin(), host());
    return ask(port_, request_text("GET", target, lines));
  }
};

/// The headers every answer carries, and never a CORS one.
void expect_hardened(const Answer& a) {
  EXPECT_NE(a.fields.count("content-security-policy"), 0u) << a.text.substr(0, 400);
  if (a.fields.count("content-security-policy")) {
    const std::string& csp = a.fields.at("content-security-policy");
    EXPECT_NE(csp.find("default-src 'self'"), std::string::npos) << csp;
    EXPECT_NE(csp.find("frame-ancestors 'none'"), std::string::npos) << csp;
    EXPECT_NE(csp.find("script-src 'self'"), std::string::npos) << csp;
  }
  EXPECT_EQ(a.fields.count("x-frame-options") ? a.fields.at("x-frame-options") : "", "DENY");
  EXPECT_EQ(a.fields.count("x-content-type-options") ? a.fields.at("x-content-type-options") : "", "nosniff");
  EXPECT_FALSE(a.has_access_control()) << a.text.substr(0, 400);
}

TEST_F(StationSecurity, AForeignHostIsMisdirectedAndChangesNothing) {
  start(config());
  const std::int64_t id = ready_job();
  const std::string start_job = "/api/jobs/" + std::to_string(id) + "/start";
  const std::string port = std::to_string(port_);
  const std::string evil = "Host: evil.example:" + port;

  Answer a = ask(port_, request_text("GET", "/api/jobs", {evil}));
  EXPECT_EQ(a.status, 421) << a.text;
  EXPECT_NE(a.error().find("not this station's name"), std::string::npos) << a.error();
  EXPECT_NE(a.error().find("`hosts`"), std::string::npos) << a.error();
  expect_hardened(a);
  EXPECT_EQ(ask(port_, request_text("GET", "/", {evil})).status, 421) << "a rebound page does not even load";
  a = ask(port_, request_text("POST", start_job, {evil, "X-Crdbrd-Client: page"}));
  EXPECT_EQ(a.status, 421) << a.text;
  a = ask(port_, request_text("POST", "/api/jobs?name=x.off", {evil, "X-Crdbrd-Client: page"}, kTetrahedron));
  EXPECT_EQ(a.status, 421) << a.text;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(state(id), "ready");
  EXPECT_EQ(station_->jobs().size(), 1u) << "no job added";
  EXPECT_EQ(machine_state(), "idle");

  // Names that are not this station's, however they are written.
  const std::vector<std::string> foreign = {"rebind.test",  "evil.example", "127.0.0.1.evil.example:" + port,
                                            "::1",          "[::1",         "[::1]x",
                                            "localhost:abc", "localhost.:" + port, "127.1",
                                            "",             "[fe80::1%25eth0]:" + port, "workshop.local.evil.example"};
  for (const std::string& h : foreign)
    EXPECT_EQ(ask(port_, request_text("GET", "/api/machines", {"Host: " + h})).status, 421) << "Host: " << h;
  // Its addresses, localhost and the configured names, in any case, with or without a port.
  const std::vector<std::string> own = {"127.0.0.1:" + port, "127.0.0.1", "localhost:" + port,
                                        "LocalHost", "[::1]:" + port, "[::1]", "workshop.local:" + port,
                                        "WorkShop.LOCAL", "192.168.1.20:" + port};
  for (const std::string& h : own)
    EXPECT_EQ(ask(port_, request_text("GET", "/api/machines", {"Host: " + h})).status, 200) << "Host: " << h;
  // No Host on HTTP/1.1, or two of them: malformed.
  EXPECT_EQ(ask(port_, request_text("GET", "/api/machines", {})).status, 400);
  EXPECT_EQ(ask(port_, request_text("GET", "/api/machines", {host(), evil})).status, 400);
  // HTTP/1.0 has no Host to check (and a browser always sends one).
  Conn old(port_);
  ASSERT_TRUE(old.send("GET /api/machines HTTP/1.0\r\n\r\n"));
  EXPECT_EQ(parse_answer(old.read_until_closed(5)).status, 200) << old.text();
  EXPECT_EQ(state(id), "ready");
}

TEST_F(StationSecurity, RequestsThatChangeSomethingNeedTheClientHeaderAndTheSameOrigin) {
  Config c = config();
  c.machines[0].sim_time_scale = 5;  // the cut lasts until it is aborted
  start(c);
  const std::int64_t id = ready_job();
  const std::string job = "/api/jobs/" + std::to_string(id);
  const std::string origin = "Origin: http://127.0.0.1:" + std::to_string(port_);

  // What a page of another site can send: a no-cors fetch, a form (no custom header).
  Answer a = ask(port_, request_text("POST", job + "/start", {host(), "Origin: http://127.0.0.1:9999",
                                                             "Sec-Fetch-Site: same-site", "Sec-Fetch-Mode: no-cors"}));
  EXPECT_EQ(a.status, 403) << a.text;
  EXPECT_NE(a.error().find("X-Crdbrd-Client"), std::string::npos) << a.error();
  expect_hardened(a);
  a = ask(port_, request_text("POST", job + "/start", {host()}));
  EXPECT_EQ(a.status, 403) << "without the header, also from no browser: " << a.text;
  a = ask(port_, request_text("POST", "/api/jobs?name=x.off", {host(), "Content-Type: text/plain"}, kTetrahedron));
  EXPECT_EQ(a.status, 403) << a.text;
  a = ask(port_, request_text("POST", job + "/start", {host(), "Content-Type: application/x-www-form-urlencoded",
                                                      "Origin: null"}, "a=1"));
  EXPECT_EQ(a.status, 403) << a.text;
  // With the header but from another origin or another site.
  a = ask(port_, request_text("POST", job + "/start", {host(), "X-Crdbrd-Client: x", "Origin: http://127.0.0.1:9999"}));
  EXPECT_EQ(a.status, 403) << a.text;
  EXPECT_NE(a.error().find("Origin"), std::string::npos) << a.error();
  a = ask(port_, request_text("POST", job + "/start", {host(), "X-Crdbrd-Client: x", "Origin: null"}));
  EXPECT_EQ(a.status, 403) << a.text;
  for (const char* site : {"cross-site", "same-site"}) {
    a = ask(port_,
            request_text("POST", job + "/start", {host(), "X-Crdbrd-Client: x", std::string("Sec-Fetch-Site: ") + site}));
    EXPECT_EQ(a.status, 403) << site << ": " << a.text;
    EXPECT_NE(a.error().find("Sec-Fetch-Site"), std::string::npos) << a.error();
  }
  a = ask(port_, request_text("POST", job + "/start", {host(), "X-Crdbrd-Client: "}));
  EXPECT_EQ(a.status, 403) << "an empty header is none: " << a.text;
  // A CORS preflight fails: 405 and no Access-Control-* header.
  a = ask(port_, request_text("OPTIONS", job + "/start", {host(), "Origin: http://127.0.0.1:9999",
                                                         "Access-Control-Request-Method: POST",
                                                         "Access-Control-Request-Headers: x-crdbrd-client"}));
  EXPECT_EQ(a.status, 405) << a.text;
  expect_hardened(a);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(state(id), "ready") << "nothing started";
  EXPECT_EQ(station_->jobs().size(), 1u) << "no job added";
  EXPECT_EQ(machine_state(), "idle");

  // Reading needs no header.
  a = get("/api/jobs");
  EXPECT_EQ(a.status, 200) << a.text;
  expect_hardened(a);
  // The station's own page: the header, its own origin, same-origin.
  a = ask(port_, request_text("POST", job + "/start", {host(), "X-Crdbrd-Client: page", origin,
                                                      "Sec-Fetch-Site: same-origin", "Sec-Fetch-Mode: cors"}));
  ASSERT_EQ(a.status, 200) << a.text;
  EXPECT_EQ(a.json_body().at("state"), "cutting");
  expect_hardened(a);
  // A client that is no browser (crdbrd, curl with the header): no Origin, no Sec-Fetch-Site.
  a = ask(port_, request_text("POST", job + "/abort", {host(), "X-Crdbrd-Client: crdbrd"}));
  ASSERT_EQ(a.status, 200) << a.text;
  EXPECT_TRUE(eventually([&] { return state(id) == "aborted"; }, 30)) << state(id);
  // Sec-Fetch-Site: none (the operator typed it) is the browser's own.
  a = ask(port_, request_text("POST", "/api/jobs?name=t.off", {host(), "X-Crdbrd-Client: t", "Sec-Fetch-Site: none"},
                              kTetrahedron));
  EXPECT_EQ(a.status, 201) << a.text;
}

TEST_F(StationSecurity, TheBearerSchemeInAnyCaseAndTheTokenStillRequired) {
  Config c = config();
  c.require_token = true;
  start(c);
  const std::string token = load_or_create_token(c.data_dir);
  for (const std::string& auth : {"authorization: bearer " + token, "Authorization: BEARER   " + token,
                                 "AUTHORIZATION: Bearer " + token, "Authorization: bEaReR\t" + token})
    EXPECT_EQ(get("/api/machines", {auth}).status, 200) << auth;
  const std::vector<std::string> wrong = {"Authorization: Bearer wrong",          "Authorization: Bearer" + token,
                                          "Authorization: Basic " + token,        "Authorization: " + token,
                                          "Authorization: Bearer " + token + "x", "Authorization: Bearer "};
  for (const std::string& auth : wrong) {
    const Answer a = get("/api/machines", {auth});
    EXPECT_EQ(a.status, 401) << auth;
    EXPECT_EQ(a.fields.count("www-authenticate") ? a.fields.at("www-authenticate") : "", "Bearer") << a.text;
  }
  // The token does not replace the header, nor the header the token.
  const std::string bearer = "Authorization: bearer " + token;
  auto submit = [&](const std::vector<std::string>& lines) {
    return ask(port_, request_text("POST", "/api/jobs?name=t.off", lines, kTetrahedron)).status;
  };
  EXPECT_EQ(submit({host(), bearer}), 403);
  EXPECT_EQ(submit({host(), "X-Crdbrd-Client: t"}), 401);
  EXPECT_EQ(station_->jobs().size(), 0u);
  EXPECT_EQ(submit({host(), bearer, "X-Crdbrd-Client: t"}), 201);
}

TEST_F(StationSecurity, OverTheConnectionCapAnswers503AndRecovers) {
  Config c = config();
  c.limits.connections = 8;
  c.limits.idle_seconds = 2;
  start(c);
  ASSERT_EQ(server_->max_connections(), 8);
  // 40 connections that send nothing: 8 are sessions, the others are answered 503 at once.
  std::vector<std::unique_ptr<Conn>> idle;
  for (int i = 0; i < 40; ++i) {
    idle.push_back(std::make_unique<Conn>(port_));
    ASSERT_TRUE(idle.back()->ok()) << i;
  }
  const auto t0 = Clock::now();
  auto answered_503 = [&] {
    int n = 0;
    for (auto& conn : idle) n += parse_answer(conn->text()).status == 503 && conn->closed();
    return n;
  };
  read_all(idle, 1.0, [&] { return answered_503() == 32; });
  int refused = 0, silent = 0;
  for (auto& conn : idle) {
    const Answer a = parse_answer(conn->text());
    if (a.status == 503) {
      ++refused;
      EXPECT_EQ(a.fields.count("retry-after") ? a.fields.at("retry-after") : "", "1") << a.text;
      EXPECT_NE(a.error().find("too many connections (limits.connections = 8)"), std::string::npos) << a.error();
      expect_hardened(a);
    } else {
      EXPECT_TRUE(conn->text().empty()) << conn->text();
    }
  }
  EXPECT_EQ(refused, 32);
  // A client at the cap is told so, not left hanging.
  const Answer busy = get("/api/machines");
  if (seconds_since(t0) < 1.5) {
    EXPECT_EQ(busy.status, 503) << busy.text;
  }
  // The idle ones are closed after limits.idle_seconds, silently; then the station answers again.
  std::vector<std::size_t> before;
  for (auto& conn : idle) before.push_back(conn->text().size());
  read_all(idle, 10, [&] {
    for (auto& conn : idle)
      if (!conn->closed()) return false;
    return true;
  });
  for (std::size_t i = 0; i < idle.size(); ++i) {
    EXPECT_TRUE(idle[i]->closed()) << i;
    if (before[i] == 0) {
      EXPECT_TRUE(idle[i]->text().empty()) << "an idle connection is closed without an answer: " << idle[i]->text();
      ++silent;
    }
  }
  EXPECT_EQ(silent, 8);
  EXPECT_GE(seconds_since(t0), 1.5) << "the idle sessions were kept for limits.idle_seconds";
  ASSERT_TRUE(eventually([&] { return get("/api/machines").status == 200; }, 10));
}

/// RLIMIT_NOFILE lowered for the test process (the station's threads included), put back at the end.
class DescriptorLimit {
 public:
  DescriptorLimit() { ::getrlimit(RLIMIT_NOFILE, &saved_); }
  ~DescriptorLimit() { restore(); }
  /// No new descriptor can be made: the limit is put at the first of the standard ones that is
  /// not open (3 when all are), so every number under it stays taken, whatever the station's
  /// threads close meanwhile (the descriptors over it stay usable).
  bool exhaust() {
    int first_free = 0;
    while (first_free < 3 && ::fcntl(first_free, F_GETFD) != -1) ++first_free;
    rlimit low = saved_;
    low.rlim_cur = static_cast<rlim_t>(first_free);
    return ::setrlimit(RLIMIT_NOFILE, &low) == 0;
  }
  void restore() { ::setrlimit(RLIMIT_NOFILE, &saved_); }

 private:
  rlimit saved_{};
};

TEST_F(StationSecurity, TheCapLeavesAReserveUnderTheOpenFileLimit) {
  Config c = config();
  c.workers = 2;
  c.machines.push_back({"plotter", "sim:hpgl", "", 400});
  start(c);
  EXPECT_EQ(server_->max_connections(), 128) << "limits.connections, when the limit leaves room";
  // A reserve of 64 descriptors, 16 a machine and 8 a planning worker: 64 + 32 + 16 = 112.
  for (const auto& [soft, cap] : std::vector<std::pair<rlim_t, int>>{{300, 128}, {200, 200 - 112}, {100, 4}}) {
    rlimit saved{};
    ::getrlimit(RLIMIT_NOFILE, &saved);
    rlimit low = saved;
    low.rlim_cur = soft;
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &low), 0);
    int got = 0;
    try {
      HttpOptions o = http_options(c);
      o.port = 0;
      got = HttpServer(*station_, o).max_connections();
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what();
    }
    ::setrlimit(RLIMIT_NOFILE, &saved);
    EXPECT_EQ(got, cap) << "RLIMIT_NOFILE " << soft;
  }
}

double cpu_seconds() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
}

TEST_F(StationSecurity, OutOfDescriptorsTheAcceptLoopPausesAndRecovers) {
  start(config());
  ASSERT_EQ(get("/api/machines").status, 200);
  // The clients' sockets are made first: while the limit is low, nothing can make one.
  std::vector<int> fds;
  for (int i = 0; i < 3; ++i) fds.push_back(::socket(AF_INET, SOCK_STREAM, 0));
  std::vector<std::unique_ptr<Conn>> clients;
  double cpu = 0, wall = 0;
  {
    DescriptorLimit limit;
    ASSERT_TRUE(limit.exhaust());
    ASSERT_LT(::dup(0), 0) << "the limit should leave no descriptor free";
    const double cpu0 = cpu_seconds();
    const auto t0 = Clock::now();
    for (int fd : fds) {
      clients.push_back(std::make_unique<Conn>(fd, port_));  // the kernel completes the connection: accept fails
      clients.back()->send("GET /api/machines HTTP/1.1\r\n" + host() + "\r\nConnection: close\r\n\r\n");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    for (auto& cl : clients) EXPECT_FALSE(cl->read_some(0.01)) << "accepted without a descriptor? " << cl->text();
    cpu = cpu_seconds() - cpu0;
    wall = seconds_since(t0);
  }
  for (auto& cl : clients) ASSERT_TRUE(cl->ok());
  // The accept loop paused between its tries: a busy loop on the readable listening socket would
  // have taken a core for the whole time.
  EXPECT_LT(cpu, 0.4 * wall) << cpu << " s of CPU in " << wall << " s while accept failed with EMFILE";
  // Descriptors again: the waiting connections are answered, and new ones.
  for (auto& cl : clients) {
    const Answer a = parse_answer(cl->read_answer(10));
    EXPECT_EQ(a.status, 200) << a.text;
  }
  EXPECT_EQ(get("/api/machines").status, 200);
}

TEST_F(StationSecurity, ASlowUploadIsTakenAStalledOneGets408) {
  Config c = config();
  c.limits.idle_seconds = 1;
  start(c);
  // A mesh in ten pieces, 0.3 s apart: 3 s in all, over limits.idle_seconds, each gap well
  // under it.
  {
    Conn up(port_);
    ASSERT_TRUE(up.send("POST /api/jobs?name=slow.off HTTP/1.1\r\n" + host() + "\r\nX-Crdbrd-Client: t\r\n"
                        "Content-Length: " + std::to_string(kTetrahedron.size()) + "\r\n\r\n"));
    const auto t0 = Clock::now();
    const std::size_t piece = kTetrahedron.size() / 10 + 1;
    for (std::size_t at = 0; at < kTetrahedron.size(); at += piece) {
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      ASSERT_TRUE(up.send(kTetrahedron.substr(at, piece))) << "cut off after " << seconds_since(t0) << " s";
    }
    EXPECT_GT(seconds_since(t0), 2.5);
    const Answer a = parse_answer(up.read_answer(30));
    EXPECT_EQ(a.status, 201) << a.text;
  }
  ASSERT_EQ(station_->jobs().size(), 1u);
  // A body that stops half way: 408 after limits.idle_seconds, and nothing taken.
  {
    Conn up(port_);
    ASSERT_TRUE(up.send("POST /api/jobs?name=stalled.off HTTP/1.1\r\n" + host() + "\r\nX-Crdbrd-Client: t\r\n"
                        "Content-Length: " + std::to_string(kTetrahedron.size()) + "\r\n\r\n" +
                        kTetrahedron.substr(0, kTetrahedron.size() / 2)));
    const auto t0 = Clock::now();
    const Answer a = parse_answer(up.read_until_closed(10));
    EXPECT_EQ(a.status, 408) << a.text;
    EXPECT_NE(a.error().find("no data for 1 s"), std::string::npos) << a.error();
    EXPECT_NE(a.error().find("not taken"), std::string::npos) << a.error();
    EXPECT_GE(seconds_since(t0), 0.9);
    EXPECT_TRUE(up.closed());
  }
  EXPECT_EQ(get("/api/machines").status, 200) << "the station answers the others";
  EXPECT_EQ(station_->jobs().size(), 1u) << "the stalled upload was not taken";
}

TEST_F(StationSecurity, AnIdleConnectionAndATricklingHeaderAreClosed) {
  Config c = config();
  c.limits.idle_seconds = 1;
  start(c);
  // Kept alive after an answer, then nothing: closed after limits.idle_seconds, without a word.
  {
    Conn conn(port_);
    ASSERT_TRUE(conn.send("GET /api/machines HTTP/1.1\r\n" + host() + "\r\n\r\n"));
    ASSERT_EQ(parse_answer(conn.read_answer(5)).status, 200) << conn.text();
    const std::size_t answered = conn.text().size();
    const auto t0 = Clock::now();
    conn.read_until_closed(10);
    EXPECT_TRUE(conn.closed());
    EXPECT_EQ(conn.text().size(), answered) << conn.text();
    EXPECT_GE(seconds_since(t0), 0.9);
  }
  // A header that comes a byte every 0.3 s (each gap under limits.idle_seconds) never ends: it is
  // cut off when the header has taken twice limits.idle_seconds.
  {
    Conn conn(port_);
    ASSERT_TRUE(conn.send("GET /api/machines HTTP/1.1\r\n" + host() + "\r\nX-Slow: "));
    const auto t0 = Clock::now();
    while (!conn.closed() && seconds_since(t0) < 10) {
      if (!conn.send("a")) break;
      conn.read_some(0.3);
    }
    const double lasted = seconds_since(t0);
    EXPECT_TRUE(conn.closed() || lasted < 10) << "the trickling header was never cut off";
    EXPECT_GE(lasted, 1.5) << "each byte came within limits.idle_seconds";
    EXPECT_LT(lasted, 6);
  }
  EXPECT_EQ(get("/api/machines").status, 200);
}

}  // namespace
