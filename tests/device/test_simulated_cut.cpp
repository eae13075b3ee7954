// The real job cut on the simulated machines: the program of each sheet streamed over a real
// pseudo-terminal (opened like a serial port) to the GRBL laser and the HPGL plotter simulators,
// by a small sender written here (character counting against GRBL's 128-byte RX buffer; XON/XOFF
// for the plotter). What the machine did (its trace) must be the layout's paths within 0.05 mm,
// each at its operation's power or pen, with no byte lost and no error.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <deque>
#include <memory>
#include <string>

#include "crdbrd/device/program.hpp"
#include "crdbrd/device/writer.hpp"
#include "crdbrd/layout/job.hpp"
#include "crdbrd/sim/grbl_simulator.hpp"
#include "crdbrd/sim/host.hpp"
#include "crdbrd/sim/hpgl_simulator.hpp"
#include "device_support.hpp"

namespace {

using namespace crdbrd;
using namespace crdbrd::device;
using device_test::Seg;
using layout::Operation;
using Clock = std::chrono::steady_clock;

/// A serial port opened the way a sender opens one: raw 8N1, no echo, no line discipline.
class Port {
 public:
  explicit Port(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd_ < 0) return;
    termios t{};
    ::tcgetattr(fd_, &t);
    ::cfmakeraw(&t);
    ::tcsetattr(fd_, TCSANOW, &t);
  }
  ~Port() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool ok() const { return fd_ >= 0; }
  void write_all(const std::string& s) {
    std::size_t done = 0;
    while (done < s.size()) {
      const ssize_t n = ::write(fd_, s.data() + done, s.size() - done);
      if (n > 0) done += static_cast<std::size_t>(n);
      else pollfd_wait(POLLOUT, 10);
    }
  }
  /// Whatever arrives within `ms`.
  std::string read_some(int ms) {
    std::string out;
    if (!pollfd_wait(POLLIN, ms)) return out;
    char buf[4096];
    ssize_t n;
    while ((n = ::read(fd_, buf, sizeof buf)) > 0) out.append(buf, static_cast<std::size_t>(n));
    return out;
  }

 private:
  bool pollfd_wait(short events, int ms) {
    pollfd p{fd_, events, 0};
    return ::poll(&p, 1, ms) > 0 && (p.revents & events);
  }
  int fd_ = -1;
};

/// Character-counting sender: as many lines in flight as fit the 128-byte RX buffer.
struct GrblSendResult {
  int oks = 0;
  std::vector<std::string> errors;
  bool timed_out = false;
};
GrblSendResult stream_grbl(Port& port, const std::string& program, double timeout_s) {
  GrblSendResult r;
  // GRBL clears its RX buffer at reset: wait for the banner first.
  std::string in;
  const auto t0 = Clock::now();
  while (in.find("Grbl") == std::string::npos) {
    in += port.read_some(50);
    if (Clock::now() - t0 > std::chrono::seconds(5)) return r.timed_out = true, r;
  }
  std::vector<std::string> lines;
  std::istringstream ss(program);
  for (std::string l; std::getline(ss, l);) lines.push_back(l + "\n");
  std::deque<std::size_t> in_flight;
  std::size_t next = 0, used = 0;
  std::string pending;
  while (next < lines.size() || !in_flight.empty()) {
    if (Clock::now() - t0 > std::chrono::duration<double>(timeout_s)) return r.timed_out = true, r;
    while (next < lines.size() && used + lines[next].size() <= 127) {
      port.write_all(lines[next]);
      used += lines[next].size();
      in_flight.push_back(lines[next].size());
      ++next;
    }
    pending += port.read_some(20);
    for (std::size_t nl; (nl = pending.find('\n')) != std::string::npos;) {
      std::string reply = pending.substr(0, nl);
      pending.erase(0, nl + 1);
      if (!reply.empty() && reply.back() == '\r') reply.pop_back();
      if (reply == "ok" || reply.rfind("error:", 0) == 0) {
        if (reply != "ok") r.errors.push_back(reply);
        else ++r.oks;
        if (!in_flight.empty()) used -= in_flight.front(), in_flight.pop_front();
      } else if (reply.rfind("ALARM", 0) == 0) {
        r.errors.push_back(reply);
        return r;
      }
    }
  }
  return r;
}

/// Buffer-polling sender (HP's ESC . B: free bytes in the plotter's buffer): never sends more
/// than fits. XON/XOFF bytes in the answers are skipped.
bool stream_hpgl(Port& port, const std::string& program, double timeout_s) {
  const auto t0 = Clock::now();
  std::size_t at = 0;
  while (at < program.size()) {
    if (Clock::now() - t0 > std::chrono::duration<double>(timeout_s)) return false;
    port.write_all("\x1b.B");
    std::string answer;
    while (answer.find('\r') == std::string::npos) {
      if (Clock::now() - t0 > std::chrono::duration<double>(timeout_s)) return false;
      for (char c : port.read_some(20))
        if (c != 0x11 && c != 0x13) answer += c;
    }
    const long free = std::stol(answer.substr(0, answer.find('\r')));
    if (free < 64) {
      ::usleep(2000);
      continue;
    }
    const std::size_t n = std::min<std::size_t>(static_cast<std::size_t>(free - 32), program.size() - at);
    port.write_all(program.substr(at, n));
    at += n;
  }
  return true;
}

/// The layout's segments of sheet 1, tagged like the trace: "score" or "cut".
std::vector<Seg> layout_by_kind() {
  std::vector<Seg> want = device_test::layout_segments(device_test::real_job());
  for (Seg& s : want) s.op = s.op == "score" ? "score" : "cut";
  return want;
}

TEST(SimulatedCut, RealJobOnTheGrblLaserIsTheLayout) {
  const layout::Layout lay = layout::read_layout((device_test::real_job() / "layout.json").string());
  const MachineProfile profile = find_profile("grbl-co2-600");
  const MachineProgram prog = build_program(lay.sheets[0], profile);
  sim::GrblOptions go;
  go.settings = {{30, profile.max_s}, {110, profile.travel_speed_mm_min}, {111, profile.travel_speed_mm_min},
                 {130, profile.bed_width_mm}, {131, profile.bed_height_mm}};
  sim::HostOptions ho;
  ho.time_scale = 2000;  // a 7-minute sheet in well under a second of motion
  sim::Host host(std::make_unique<sim::GrblSimulator>(go), ho);
  host.start();
  Port port(host.device_path());
  ASSERT_TRUE(port.ok()) << host.device_path();
  const GrblSendResult sent = stream_grbl(port, to_gcode(prog), 120);
  ASSERT_FALSE(sent.timed_out);
  EXPECT_TRUE(sent.errors.empty()) << sent.errors.front();
  ASSERT_TRUE(host.wait_idle(std::chrono::seconds(30)));
  const sim::Trace trace = host.trace();
  host.stop();
  EXPECT_EQ(trace.counters.overrun_bytes, 0);
  EXPECT_EQ(trace.counters.errors, 0);
  EXPECT_EQ(trace.counters.alarms, 0);
  // Burns: the layout's paths, score at the score power and cuts at the cut power.
  const double score_s = profile.op(Operation::score).power_percent / 100 * profile.max_s;
  const double cut_s = profile.op(Operation::cut_outer).power_percent / 100 * profile.max_s;
  std::vector<Seg> burns;
  for (const auto& s : trace.segments) {
    if (!s.on) continue;
    const std::string kind = std::abs(s.power - score_s) < 1e-6 ? "score" : std::abs(s.power - cut_s) < 1e-6 ? "cut" : "?";
    EXPECT_EQ(s.mode, sim::LaserMode::dynamic);
    burns.push_back({{s.from[0], s.from[1]}, {s.to[0], s.to[1]}, kind, s.power});
  }
  ASSERT_GT(burns.size(), 100u);
  EXPECT_LT(device_test::deviation(burns, layout_by_kind()), 0.05);
  // Every move, burning or not, ends where the program said, and the machine is home.
  EXPECT_EQ(trace.final_state, "Idle");
  const auto& last = trace.segments.back();
  EXPECT_NEAR(last.to[0], 0, 1e-9);
  EXPECT_NEAR(last.to[1], 0, 1e-9);
  // The machine's motion time agrees with the estimate (the simulator moves at constant speed
  // per block: the estimate, with acceleration, is a little longer).
  double motion_s = 0;
  for (const auto& s : trace.segments) motion_s += s.t_end_s - s.t_start_s;
  EXPECT_GT(prog.estimated_s, 0.95 * motion_s);
  EXPECT_LT(prog.estimated_s, 1.5 * motion_s);
  std::printf("estimated %.1f s, simulated motion %.1f s\n", prog.estimated_s, motion_s);
}

TEST(SimulatedCut, RealJobOnTheHpglPlotterIsTheLayout) {
  const layout::Layout lay = layout::read_layout((device_test::real_job() / "layout.json").string());
  MachineProfile profile = find_profile("hpgl-vinyl-600");
  profile.blade_offset_mm = 0, profile.overcut_mm = 0;  // a pen: the path is the layout's
  const MachineProgram prog = build_program(lay.sheets[0], profile);
  sim::HostOptions ho;
  ho.time_scale = 2000;
  sim::Host host(std::make_unique<sim::HpglSimulator>(), ho);
  host.start();
  Port port(host.device_path());
  ASSERT_TRUE(port.ok()) << host.device_path();
  ASSERT_TRUE(stream_hpgl(port, to_hpgl(prog), 120));
  ASSERT_TRUE(host.wait_idle(std::chrono::seconds(30)));
  const sim::Trace trace = host.trace();
  host.stop();
  EXPECT_EQ(trace.counters.overrun_bytes, 0);
  EXPECT_EQ(trace.counters.errors, 0);
  std::vector<Seg> down;
  for (const auto& s : trace.segments)
    if (s.on) down.push_back({{s.from[0], s.from[1]}, {s.to[0], s.to[1]}, s.tool == 2 ? "score" : s.tool == 1 ? "cut" : "?", 0});
  ASSERT_GT(down.size(), 100u);
  EXPECT_LT(device_test::deviation(down, layout_by_kind()), 0.05);
}

}  // namespace
