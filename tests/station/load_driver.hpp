#pragma once
/// \file load_driver.hpp
/// A station under load, from the outside: `crdbrd station --config` as a child process on a
/// free loopback port, and N clients (threads with their own keep-alive connections) submitting
/// jobs and polling for a bounded time. Used by the load test (tests/station) and by the
/// benchmark (bench/bench_station_load.cpp). Header-only, POSIX sockets, no Beast: the client is
/// written apart from the server it tests.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "../support/child_process.hpp"

namespace crdbrd::station_load {

/// One HTTP/1.1 response.
struct Response {
  int status = 0;  ///< 0: no response (connection failed or closed)
  std::string body;
};

/// A keep-alive HTTP/1.1 client on one TCP connection to 127.0.0.1:port; reconnects when the
/// server closed it. Like the station's own clients it names the station in its Host
/// (127.0.0.1:PORT) and sends X-Crdbrd-Client on every request but GET and HEAD (the station
/// refuses a request that changes something without it).
class Client {
 public:
  explicit Client(int port, std::string token = {}) : port_(port), token_(std::move(token)) {}
  ~Client() { close_fd(); }
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  /// The X-Crdbrd-Client value sent from now on; empty: none (what a web page of another site
  /// sends, for the tests of what the station refuses).
  void set_client_header(std::string value) { client_header_ = std::move(value); }
  /// The Host sent from now on; empty: 127.0.0.1:PORT (a rebound DNS name sends its own).
  void set_host_header(std::string value) { host_header_ = std::move(value); }
  /// More header lines sent from now on, each ending in "\r\n" (e.g. "Origin: http://x\r\n").
  void set_extra_headers(std::string lines) { extra_headers_ = std::move(lines); }

  Response request(const std::string& method, const std::string& target, const std::string& body = {},
                   const std::string& content_type = "application/octet-stream") {
    for (int attempt = 0; attempt < 2; ++attempt) {
      if (fd_ < 0 && !connect_fd()) return {};
      std::string req = method + " " + target + " HTTP/1.1\r\nHost: " +
                        (host_header_.empty() ? "127.0.0.1:" + std::to_string(port_) : host_header_) + "\r\n" +
                        extra_headers_;
      if (method != "GET" && method != "HEAD" && !client_header_.empty())
        req += "X-Crdbrd-Client: " + client_header_ + "\r\n";
      if (!token_.empty()) req += "Authorization: Bearer " + token_ + "\r\n";
      if (!body.empty() || method == "POST")
        req += "Content-Type: " + content_type + "\r\nContent-Length: " + std::to_string(body.size()) + "\r\n";
      req += "\r\n";
      req += body;
      if (!send_all(req)) {
        close_fd();
        continue;  // a kept-alive connection the server closed: once more on a new one
      }
      Response r;
      if (read_response(r)) return r;
      close_fd();
      if (attempt == 0 && fresh_) return {};  // a new connection that gave nothing: do not retry
    }
    return {};
  }

 private:
  bool connect_fd() {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (fd_ < 0) return false;
    int one = 1;
    ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    timeval tv{30, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port_));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      close_fd();
      return false;
    }
    fresh_ = true;
    buf_.clear();
    return true;
  }
  void close_fd() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  bool send_all(const std::string& s) {
    std::size_t off = 0;
    while (off < s.size()) {
      const ssize_t n = ::send(fd_, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (n <= 0) return false;
      off += static_cast<std::size_t>(n);
    }
    return true;
  }
  bool fill() {
    char tmp[65536];
    const ssize_t n = ::recv(fd_, tmp, sizeof tmp, 0);
    if (n <= 0) return false;
    buf_.append(tmp, static_cast<std::size_t>(n));
    return true;
  }
  bool read_response(Response& r) {
    std::size_t end;
    while ((end = buf_.find("\r\n\r\n")) == std::string::npos)
      if (!fill()) return false;
    const std::string head = buf_.substr(0, end);
    buf_.erase(0, end + 4);
    if (head.size() < 12 || head.compare(0, 5, "HTTP/") != 0) return false;
    r.status = std::atoi(head.c_str() + 9);
    std::size_t length = 0;
    bool close_after = false;
    std::istringstream lines(head);
    for (std::string line; std::getline(lines, line);) {
      std::string lower = line;
      std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
      if (lower.rfind("content-length:", 0) == 0) length = std::stoul(lower.substr(15));
      if (lower.rfind("connection:", 0) == 0 && lower.find("close") != std::string::npos) close_after = true;
    }
    while (buf_.size() < length)
      if (!fill()) return false;
    r.body = buf_.substr(0, length);
    buf_.erase(0, length);
    fresh_ = false;
    if (close_after) close_fd();
    return true;
  }

  int port_;
  std::string token_;
  std::string client_header_ = "crdbrd-test";
  std::string host_header_, extra_headers_;
  int fd_ = -1;
  bool fresh_ = false;
  std::string buf_;
};

using test_support::env_or;
using test_support::slurp_file;

/// GETs `target` every 100 ms until pred(its JSON) or the timeout; returns the last JSON seen
/// (an empty object if no 200 came).
template <class Pred>
nlohmann::json wait_json(Client& c, const std::string& target, Pred pred, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
  nlohmann::json j = nlohmann::json::object();
  while (std::chrono::steady_clock::now() < until) {
    const Response r = c.request("GET", target);
    if (r.status == 200) {
      j = nlohmann::json::parse(r.body);
      if (pred(j)) return j;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return j;
}

/// `crdbrd station --config` in a child process, stopped with SIGTERM on destruction.
class StationProcess {
 public:
  /// Writes a config (loopback, any free port, one simulated GRBL machine) under `dir` and starts
  /// the station; url() is empty if it did not come up within 30 s (then log() says why).
  /// The data directory is dir/data: a second StationProcess on the same dir restarts the
  /// station on the same queue. `sim_time_scale`: the simulated laser moves this much faster.
  /// `config_patch`: merged into the config (RFC 7396), e.g. {"limits": {"queued_jobs": 1000}}.
  StationProcess(const std::string& crdbrd, const std::filesystem::path& dir, int workers = 1,
                 double sim_time_scale = 100, const std::string& device = "sim:grbl",
                 const nlohmann::json& config_patch = nlohmann::json::object())
      : dir_(dir) {
    std::filesystem::create_directories(dir);
    nlohmann::json config = {
        {"listen", "127.0.0.1:0"},
        {"data_dir", (dir / "data").string()},
        {"workers", workers},
        {"machines",
         {{{"name", "laser"}, {"device", device}, {"profile", "grbl-co2-600"}, {"sim_time_scale", sim_time_scale}}}}};
    config.merge_patch(config_patch);
    std::ofstream(dir / "station.json") << config.dump(2);
    child_.start({crdbrd, "station", "--config", (dir / "station.json").string()}, dir / "station.log");
    // "station     http://127.0.0.1:PORT/ (data in ...)"
    const std::string rest = child_.await_line(dir / "station.log", "http://127.0.0.1:", 30);
    port_ = std::atoi(rest.c_str());
    if (port_ > 0) url_ = "http://127.0.0.1:" + std::to_string(port_) + "/";
  }
  ~StationProcess() { stop(); }
  StationProcess(const StationProcess&) = delete;
  StationProcess& operator=(const StationProcess&) = delete;

  const std::string& url() const { return url_; }
  int port() const { return port_; }
  std::string log() const { return slurp_file(dir_ / "station.log"); }
  /// SIGKILL: the station gets no chance to clean up (a power cut, an OOM kill).
  void kill9() { child_.kill9(); }
  /// SIGTERM, then the exit code (-1 if it had to be killed after 60 s).
  int stop() { return child_.stop(SIGTERM, 60); }

 private:
  std::filesystem::path dir_;
  test_support::ChildProcess child_;
  int port_ = 0;
  std::string url_;
};

/// What the clients saw.
struct LoadReport {
  int clients = 0;
  double seconds = 0;
  std::map<std::string, std::vector<double>> latency_ms;  ///< per request kind
  std::map<int, long> statuses;                            ///< HTTP status -> count (0: no response)
  std::set<long> submitted;                                ///< job ids the station answered 201 for
  std::set<long> listed;                                   ///< job ids in the final GET /api/jobs
  std::map<std::string, int> final_states;                 ///< state -> jobs, at the end
  int final_status = 0;                                    ///< of the final GET /api/jobs
  long requests() const {
    long n = 0;
    for (const auto& [s, c] : statuses) n += c;
    return n;
  }
  static double percentile(std::vector<double> v, double p) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5))];
  }
  std::string table() const {
    std::ostringstream s;
    char line[200];
    std::snprintf(line, sizeof line, "%d clients, %.1f s: %ld requests, %.0f requests/s\n", clients, seconds, requests(),
                  requests() / std::max(seconds, 1e-9));
    s << line;
    for (const auto& [kind, v] : latency_ms) {
      std::snprintf(line, sizeof line, "  %-16s %6zu  p50 %7.2f ms  p95 %7.2f ms  p99 %7.2f ms  max %7.2f ms\n",
                    kind.c_str(), v.size(), percentile(v, 0.5), percentile(v, 0.95), percentile(v, 0.99),
                    v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()));
      s << line;
    }
    s << "  statuses:";
    for (const auto& [st, c] : statuses) s << " " << st << "=" << c;
    s << "\n  jobs: " << submitted.size() << " submitted, " << listed.size() << " listed at the end (status "
      << final_status << ");";
    for (const auto& [st, c] : final_states) s << " " << st << "=" << c;
    s << "\n";
    return s.str();
  }
};

/// N clients for `seconds`: each submits `mesh_bytes` (one request in `submit_every`) with the
/// given query, and otherwise polls the job list, one of its own jobs or the machines. Then the
/// final job list is read once.
inline LoadReport run_load(int port, int clients, double seconds, const std::string& mesh_bytes,
                           const std::string& submit_query, int submit_every = 10, const std::string& token = {}) {
  LoadReport rep;
  rep.clients = clients;
  std::mutex mu;
  const auto t0 = std::chrono::steady_clock::now();
  const auto until = t0 + std::chrono::microseconds(static_cast<long>(seconds * 1e6));
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c)
    threads.emplace_back([&, c] {
      Client client(port, token);
      std::mt19937 rng(static_cast<unsigned>(c) * 7919u + 1);
      std::vector<long> mine;
      std::map<std::string, std::vector<double>> lat;
      std::map<int, long> st;
      std::vector<long> submitted;
      for (long k = 0; std::chrono::steady_clock::now() < until; ++k) {
        std::string kind, method = "GET", target, body;
        const int pick = static_cast<int>(rng() % 100);
        if ((k + c) % submit_every == 0) {
          kind = "submit", method = "POST", target = "/api/jobs?" + submit_query, body = mesh_bytes;
        } else if (pick < 45 || mine.empty()) {
          kind = "list jobs", target = "/api/jobs";
        } else if (pick < 90) {
          kind = "job status", target = "/api/jobs/" + std::to_string(mine[rng() % mine.size()]);
        } else {
          kind = "machines", target = "/api/machines";
        }
        const auto a = std::chrono::steady_clock::now();
        const Response r = client.request(method, target, body);
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count();
        lat[kind].push_back(ms);
        ++st[r.status];
        if (kind == "submit" && r.status == 201) {
          try {
            const long id = nlohmann::json::parse(r.body).at("id").get<long>();
            mine.push_back(id);
            submitted.push_back(id);
          } catch (...) {
            ++st[-1];  // a 201 without a job id
          }
        }
      }
      std::lock_guard<std::mutex> lock(mu);
      for (auto& [kind, v] : lat) rep.latency_ms[kind].insert(rep.latency_ms[kind].end(), v.begin(), v.end());
      for (auto& [s, n] : st) rep.statuses[s] += n;
      rep.submitted.insert(submitted.begin(), submitted.end());
    });
  for (auto& t : threads) t.join();
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Client client(port, token);
  const Response r = client.request("GET", "/api/jobs");
  rep.final_status = r.status;
  if (r.status == 200) {
    const nlohmann::json list = nlohmann::json::parse(r.body);  // (a range-for over a temporary's member would dangle)
    for (const auto& j : list.at("jobs")) {
      rep.listed.insert(j.at("id").get<long>());
      ++rep.final_states[j.at("state").get<std::string>()];
    }
  }
  return rep;
}

}  // namespace crdbrd::station_load
