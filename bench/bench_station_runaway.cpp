// crdbrd_bench_station_runaway: planning cannot hurt cutting (issue 15), for docs/benchmarks.md.
// It prints, it asserts nothing.
//   crdbrd_bench_station_runaway [--clients N] [--seconds S] [--time-scale X] [--runaway-first]
//                                [--only calm|runaway]
// Two runs, each against a fresh `crdbrd station` (a child process on a free loopback port, one
// sim:grbl laser moving X times faster than real, default 5): the laser cuts elephant.off
// (size 100, grid 3: a 77 s job, ~15 s at 5x) while N clients (default 8) poll GET /api/jobs and
// GET /api/machines for S seconds (default 10):
//   1. no planning;
//   2. a planning job that runs away the whole time: 64 pieces in 72 rotations each (the nester's
//      no-fit-polygon cache grows with the square of pieces x rotations before its nest-time is
//      looked at; gigabytes in seconds), in its worker process, withdrawn after the window.
// For each: requests/s and p50/p95/p99 latency; the cut's progress events on /api/events (their
// largest gap and p99 gap during the window); the simulated laser's trace (sim-trace-1.json):
// how long its motion stopped between moves (the planner buffer ran empty) and the longest stop;
// for the runaway, the worker's memory and processor time at the end of the window.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "load_driver.hpp"

namespace fs = std::filesystem;
using crdbrd::station_load::Client;
using crdbrd::station_load::LoadReport;
using crdbrd::station_load::Response;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

namespace {

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Follows GET /api/events on a connection of its own and keeps the arrival time of every cut
/// progress event (those with a "machine"; planning progress has a "stage").
class ProgressWatch {
 public:
  explicit ProgressWatch(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    timeval tv{0, 200000};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) return;
    const std::string req = "GET /api/events HTTP/1.1\r\nHost: 127.0.0.1\r\nAccept: text/event-stream\r\n\r\n";
    if (::send(fd_, req.data(), req.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(req.size())) return;
    thread_ = std::thread([this] { run(); });
  }
  ~ProgressWatch() { stop(); }
  void stop() {
    done_ = true;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  /// Gaps between consecutive cut progress events that arrived in [from, to], seconds.
  std::vector<double> gaps(Clock::time_point from, Clock::time_point to) const {
    std::vector<double> out;
    std::lock_guard lock(mutex_);
    for (std::size_t i = 1; i < times_.size(); ++i)
      if (times_[i - 1] >= from && times_[i] <= to)
        out.push_back(std::chrono::duration<double>(times_[i] - times_[i - 1]).count());
    return out;
  }

 private:
  void run() {
    std::string buf, event;
    char tmp[8192];
    while (!done_) {
      const ssize_t n = ::recv(fd_, tmp, sizeof tmp, 0);
      if (n == 0) return;
      if (n < 0) continue;  // the timeout: look at done_
      buf.append(tmp, static_cast<std::size_t>(n));
      for (std::size_t nl; (nl = buf.find('\n')) != std::string::npos; buf.erase(0, nl + 1)) {
        const std::string line = buf.substr(0, nl);
        if (line.rfind("event: ", 0) == 0) event = line.substr(7);
        if (line.rfind("data: ", 0) == 0 && event == "progress" && line.find("\"machine\"") != std::string::npos) {
          std::lock_guard lock(mutex_);
          times_.push_back(Clock::now());
        }
      }
    }
  }
  int fd_ = -1;
  std::atomic<bool> done_{false};
  std::thread thread_;
  mutable std::mutex mutex_;
  std::vector<Clock::time_point> times_;
};

/// N clients polling the job list and the machines for `seconds`.
LoadReport poll(int port, int clients, double seconds) {
  LoadReport rep;
  rep.clients = clients;
  std::mutex mu;
  const auto t0 = Clock::now();
  const auto until = t0 + std::chrono::microseconds(static_cast<long>(seconds * 1e6));
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c)
    threads.emplace_back([&, c] {
      Client client(port);
      std::map<std::string, std::vector<double>> lat;
      std::map<int, long> st;
      for (long k = c; Clock::now() < until; ++k) {
        const std::string kind = k % 2 ? "machines" : "list jobs";
        const auto a = Clock::now();
        const Response r = client.request("GET", k % 2 ? "/api/machines" : "/api/jobs");
        lat[kind].push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
        ++st[r.status];
      }
      std::lock_guard lock(mu);
      for (auto& [kind, v] : lat) rep.latency_ms[kind].insert(rep.latency_ms[kind].end(), v.begin(), v.end());
      for (auto& [s, n] : st) rep.statuses[s] += n;
    });
  for (auto& t : threads) t.join();
  rep.seconds = since(t0);
  return rep;
}

/// The simulated laser's stops between moves (simulated seconds): every gap between the end of
/// one motion segment and the start of the next, i.e. the planner buffer ran empty.
struct Starvation {
  double total_s = 0, longest_s = 0, motion_s = 0;
  int over_20ms = 0;
  std::vector<std::pair<double, double>> stops;  // the first few over 20 ms: (when, how long), s
};
Starvation starvation(const json& trace) {
  Starvation s;
  const auto& seg = trace.at("segments");
  for (std::size_t i = 1; i < seg.size(); ++i) {
    const double gap = seg[i].at("t_start_s").get<double>() - seg[i - 1].at("t_end_s").get<double>();
    s.motion_s += seg[i].at("t_end_s").get<double>() - seg[i].at("t_start_s").get<double>();
    if (gap <= 1e-6) continue;
    s.total_s += gap;
    s.longest_s = std::max(s.longest_s, gap);
    s.over_20ms += gap > 0.02;
    if (gap > 0.02 && s.stops.size() < 5) s.stops.emplace_back(seg[i - 1].at("t_end_s").get<double>(), gap);
  }
  return s;
}

/// The planning worker of the station in `dir`: its resident memory (bytes) and processor time
/// (s); zeros when there is none.
std::pair<std::uint64_t, double> worker_usage(const fs::path& dir) {
  const std::string config = (dir / "station.json").string();
  std::string station_pid;
  std::error_code ec;
  std::vector<std::string> pids;
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") == std::string::npos) pids.push_back(name);
  }
  auto cmdline = [](const std::string& pid) {
    std::string c = crdbrd::station_load::slurp_file("/proc/" + pid + "/cmdline");
    std::replace(c.begin(), c.end(), '\0', ' ');
    return c;
  };
  for (const auto& p : pids)
    if (cmdline(p).find(config) != std::string::npos) station_pid = p;
  for (const auto& p : pids) {
    if (station_pid.empty() || cmdline(p).find("station-worker --station-pid " + station_pid) == std::string::npos) continue;
    std::uint64_t rss = 0;
    std::istringstream status(crdbrd::station_load::slurp_file("/proc/" + p + "/status"));
    for (std::string line; std::getline(status, line);)
      if (line.rfind("VmRSS:", 0) == 0) rss = std::stoull(line.substr(6)) * 1024;
    const std::string stat = crdbrd::station_load::slurp_file("/proc/" + p + "/stat");
    std::istringstream rest(stat.substr(stat.rfind(')') + 2));
    std::string field;
    double ticks = 0;
    for (int i = 3; rest >> field; ++i)
      if (i == 14 || i == 15) ticks += std::stod(field);  // utime, stime
    return {rss, ticks / static_cast<double>(::sysconf(_SC_CLK_TCK))};
  }
  return {0, 0};
}

/// The machine's processor time so far (/proc/stat, all cores): busy, idle and stolen (by the
/// hypervisor), in seconds.
struct CpuTimes {
  double busy = 0, idle = 0, steal = 0;
};
CpuTimes cpu_times() {
  std::istringstream in(crdbrd::station_load::slurp_file("/proc/stat"));
  std::string cpu;
  double v[8] = {};
  in >> cpu;
  for (double& x : v) in >> x;
  const double hz = static_cast<double>(::sysconf(_SC_CLK_TCK));
  // user nice system idle iowait irq softirq steal
  return {(v[0] + v[1] + v[2] + v[5] + v[6]) / hz, (v[3] + v[4]) / hz, v[7] / hz};
}

/// Pressure stall totals (/proc/pressure/{cpu,io,memory}, "some" line), seconds: how long some
/// task waited for a processor, for I/O, for memory.
std::array<double, 3> pressure() {
  std::array<double, 3> out{};
  const char* names[] = {"cpu", "io", "memory"};
  for (int i = 0; i < 3; ++i) {
    const std::string text = crdbrd::station_load::slurp_file(std::string("/proc/pressure/") + names[i]);
    const std::size_t at = text.find("total=");
    if (at != std::string::npos) out[i] = std::stod(text.substr(at + 6)) / 1e6;
  }
  return out;
}

std::string job_state(Client& c, long id) {
  const Response r = c.request("GET", "/api/jobs/" + std::to_string(id));
  return r.status == 200 ? json::parse(r.body).value("state", std::string("?")) : "?";
}

long submit(Client& c, const std::string& mesh, const std::string& query) {
  const Response r = c.request("POST", "/api/jobs?" + query, mesh);
  if (r.status != 201) {
    std::fprintf(stderr, "submission refused (%d): %s\n", r.status, r.body.c_str());
    return 0;
  }
  return json::parse(r.body).at("id").get<long>();
}

bool wait_for(Client& c, long id, const std::string& state, double seconds) {
  const auto t0 = Clock::now();
  while (since(t0) < seconds) {
    if (job_state(c, id) == state) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

int run(const char* label, bool runaway, int clients, double seconds, double scale, const std::string& mesh) {
  const fs::path dir = fs::temp_directory_path() / ("crdbrd_station_runaway_" + std::to_string(::getpid()) + "_" +
                                                    (runaway ? "runaway" : "calm"));
  fs::remove_all(dir);
  crdbrd::station_load::StationProcess station(CRDBRD_BIN, dir, 1, scale);
  if (station.url().empty()) {
    std::fprintf(stderr, "the station did not start:\n%s\n", station.log().c_str());
    return 1;
  }
  Client c(station.port());
  const long cut = submit(c, mesh, "name=elephant.off&size=100&grid=3&sheet=600x400&nest-time=0.5");
  if (!cut || !wait_for(c, cut, "ready", 120)) {
    std::fprintf(stderr, "the cut job was not planned: %s\n", job_state(c, cut).c_str());
    return 1;
  }
  ProgressWatch watch(station.port());
  const auto cut_start = Clock::now();
  if (c.request("POST", "/api/jobs/" + std::to_string(cut) + "/start").status != 200) {
    std::fprintf(stderr, "the cut did not start\n");
    return 1;
  }
  long bad = 0;
  if (runaway) {
    bad = submit(c, mesh, "name=runaway.off&grid=8&rotations=72&sheet=600x400&nest-time=1");
    if (!bad || !wait_for(c, bad, "planning", 30)) return 1;
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // into its layout
  } else {
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the same point of the cut
  }
  const CpuTimes c0 = cpu_times();
  const auto p0 = pressure();
  const auto w0 = Clock::now();
  const LoadReport rep = poll(station.port(), clients, seconds);
  const auto w1 = Clock::now();
  const CpuTimes c1 = cpu_times();
  const auto p1 = pressure();
  const auto [worker_rss, worker_cpu] = worker_usage(dir);
  std::string bad_state;
  if (runaway) {
    bad_state = job_state(c, bad);
    c.request("POST", "/api/jobs/" + std::to_string(bad) + "/abort");
  }
  const bool done = wait_for(c, cut, "done", 300);
  const double cut_s = since(cut_start);
  watch.stop();
  std::vector<double> gaps = watch.gaps(w0, w1);
  const Response trace = c.request("GET", "/api/jobs/" + std::to_string(cut) + "/files/sim-trace-1.json");

  std::printf("\n== %s\n", label);
  std::printf("the window: %.2f to %.2f s after the cut's start; the cores: %.1f s busy, %.1f s idle, %.1f s stolen "
              "by the hypervisor\n",
              std::chrono::duration<double>(w0 - cut_start).count(), std::chrono::duration<double>(w1 - cut_start).count(),
              c1.busy - c0.busy, c1.idle - c0.idle, c1.steal - c0.steal);
  std::printf("  stalls (pressure, some task waiting): processor %.2f s, I/O %.2f s, memory %.2f s\n", p1[0] - p0[0],
              p1[1] - p0[1], p1[2] - p0[2]);
  std::printf("%d clients, %.1f s: %ld requests, %.0f requests/s; statuses:", rep.clients, rep.seconds, rep.requests(),
              rep.requests() / std::max(rep.seconds, 1e-9));
  for (const auto& [st, n] : rep.statuses) std::printf(" %d=%ld", st, n);
  std::printf("\n");
  for (const auto& [kind, v] : rep.latency_ms)
    std::printf("  %-10s p50 %6.2f ms  p95 %6.2f ms  p99 %6.2f ms  max %6.2f ms\n", kind.c_str(),
                LoadReport::percentile(v, 0.5), LoadReport::percentile(v, 0.95), LoadReport::percentile(v, 0.99),
                v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()));
  std::printf("  cut: %s in %.1f s wall; %zu progress events in the window, largest gap %.3f s, p99 gap %.3f s\n",
              done ? "done" : job_state(c, cut).c_str(), cut_s, gaps.size() + (gaps.empty() ? 0 : 1),
              gaps.empty() ? 0.0 : *std::max_element(gaps.begin(), gaps.end()), LoadReport::percentile(gaps, 0.99));
  if (trace.status == 200) {
    const Starvation s = starvation(json::parse(trace.body));
    std::printf("  laser (simulated time): %.2f s of motion; stopped between moves %.3f s in all, longest %.3f s, "
                "%d stop(s) over 20 ms\n",
                s.motion_s, s.total_s, s.longest_s, s.over_20ms);
    for (const auto& [t, gap] : s.stops)
      std::printf("    stop at %.2f s of the cut (%.2f s wall after its start): %.3f s\n", t, t / scale, gap);
  
  } else {
    std::printf("  laser: no trace (%d)\n", trace.status);
  }
  if (runaway)
    std::printf("  runaway: %s at the end of the window; its worker: %.0f MiB resident, %.1f s of processor time; "
                "then withdrawn: %s\n",
                bad_state.c_str(), static_cast<double>(worker_rss) / (1 << 20), worker_cpu, job_state(c, bad).c_str());
  std::printf("  station stopped with exit code %d\n", station.stop());
  fs::remove_all(dir);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int clients = 8;
  double seconds = 10, scale = 5;
  bool runaway_first = false;
  std::string only;
  for (int i = 1; i < argc; ++i) {
    auto next = [&] { return i + 1 < argc ? argv[++i] : "0"; };
    if (!std::strcmp(argv[i], "--clients")) clients = std::max(1, std::atoi(next()));
    else if (!std::strcmp(argv[i], "--seconds")) seconds = std::atof(next());
    else if (!std::strcmp(argv[i], "--time-scale")) scale = std::atof(next());
    else if (!std::strcmp(argv[i], "--runaway-first")) runaway_first = true;
    else if (!std::strcmp(argv[i], "--only")) only = next();
    else {
      std::fprintf(stderr, "usage: crdbrd_bench_station_runaway [--clients N] [--seconds S] [--time-scale X] "
                           "[--runaway-first] [--only calm|runaway]\n");
      return 2;
    }
  }
  const std::string mesh = crdbrd::station_load::slurp_file(std::string(CRDBRD_TEST_DATA) + "/elephant.off");
  std::printf("%d clients polling for %.0f s while the laser (sim:grbl at %gx) cuts; %u cores\n", clients, seconds, scale,
              std::thread::hardware_concurrency());
  for (const bool runaway : {runaway_first, !runaway_first})
    if ((only.empty() || only == (runaway ? "runaway" : "calm")) &&
        run(runaway ? "a runaway planning job (grid=8, rotations=72)" : "no planning", runaway, clients, seconds, scale,
            mesh) != 0)
      return 1;
  return 0;
}
