// Host tests: the simulators behind a real pseudo-terminal (opened like a serial port, with
// open() and termios) and behind TCP, with the baud limit and the faults. Timing assertions are
// loose bounds only.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <csignal>
#include <deque>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "crdbrd/sim/grbl_simulator.hpp"
#include "grbl_rig.hpp"
#include "crdbrd/sim/host.hpp"
#include "crdbrd/sim/hpgl_simulator.hpp"

namespace {

using namespace crdbrd::sim;
using sim_test::count;
using namespace std::chrono_literals;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::string kBanner = "\r\nGrbl 1.1h ['$' for help]\r\n";

/// The sender's side: a serial port (pty slave, raw) or a TCP socket.
class Port {
 public:
  static Port serial(const std::string& path) {
    Port p;
    p.fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY);
    if (p.fd_ >= 0) {
      termios t{};
      ::tcgetattr(p.fd_, &t);
      ::cfmakeraw(&t);
      ::cfsetspeed(&t, B115200);
      ::tcsetattr(p.fd_, TCSANOW, &t);
    }
    return p;
  }
  static Port tcp(int port) {
    Port p;
    p.fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    if (::connect(p.fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(p.fd_);
      p.fd_ = -1;
    }
    return p;
  }
  Port() = default;
  Port(Port&& o) noexcept : fd_(o.fd_), eof_(o.eof_) { o.fd_ = -1; }
  Port& operator=(Port&& o) noexcept {
    std::swap(fd_, o.fd_);
    eof_ = o.eof_;
    return *this;
  }
  ~Port() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool ok() const { return fd_ >= 0; }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  void write(const std::string& bytes) {
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
      ASSERT_GT(n, 0) << std::strerror(errno);
      done += static_cast<std::size_t>(n);
    }
  }
  /// Reads until `what` has been seen `times` times in what was read (kept in buffer()), the
  /// peer hangs up (eof()), or the timeout.
  bool read_until(const std::string& what, int times = 1, std::chrono::milliseconds timeout = 5s) {
    const auto deadline = Clock::now() + timeout;
    while (count(buffer_, what) < times) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0 || eof_) return false;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n <= 0) {
        eof_ = true;  // TCP: 0; pty after a hang-up: EIO (or 0)
        return false;
      }
      buffer_.append(buf, static_cast<std::size_t>(n));
    }
    return true;
  }
  std::string& buffer() { return buffer_; }
  bool eof() const { return eof_; }

 private:
  int fd_ = -1;
  bool eof_ = false;
  std::string buffer_;
};

HostOptions fast(EndpointKind kind = EndpointKind::pty) {
  HostOptions o;
  o.endpoint = kind;
  o.time_scale = 1000;
  return o;
}

const char* const kProgram[] = {
    "G21 G90", "G0 X10 Y10", "M3 S500", "G1 X30 F1200", "G1 Y30", "G1 X10", "G1 Y10", "M5",
    "G0 X0 Y0", "M2",
};

/// Sends kProgram line by line, each after the previous `ok`.
void stream_program(Port& port) {
  int oks = count(port.buffer(), "ok\r\n");
  for (const char* line : kProgram) {
    port.write(std::string(line) + "\n");
    ASSERT_TRUE(port.read_until("ok\r\n", ++oks)) << line << ": " << port.buffer();
  }
}

void check_program_trace(const Trace& t) {
  int burns = 0;
  for (const Segment& s : t.segments) {
    if (!s.on) continue;
    ++burns;
    EXPECT_EQ(s.power, 500);
    EXPECT_EQ(s.feed_mm_min, 1200);
  }
  EXPECT_EQ(burns, 4);
  EXPECT_NEAR(t.burn_length_mm(), 80, 1e-9);
  EXPECT_EQ(t.segments.back().to, (std::array<double, 3>{0, 0, 0}));
  EXPECT_EQ(t.counters.errors, 0);
  EXPECT_EQ(t.counters.overrun_bytes, 0);
  EXPECT_EQ(t.final_state, "Idle");
}

TEST(sim_host, GrblOverPseudoTerminal) {
  Host host(std::make_unique<GrblSimulator>(), fast());
  host.start();
  const std::string path = host.device_path();
  EXPECT_EQ(path.rfind("/dev/pts/", 0), 0u) << path;
  Port port = Port::serial(path);
  ASSERT_TRUE(port.ok()) << path;
  ASSERT_TRUE(port.read_until(kBanner)) << "reset on connect sends the banner";
  EXPECT_EQ(port.buffer(), kBanner);
  stream_program(port);
  port.write("?");
  ASSERT_TRUE(port.read_until(">\r\n"));
  ASSERT_TRUE(host.wait_idle(5s));
  const Trace t = host.trace();
  check_program_trace(t);
  EXPECT_EQ(host.connections(), 1);
  EXPECT_TRUE(host.connected());

  // Closing and reopening the port is a new connection: reset and banner again.
  port.close();
  std::this_thread::sleep_for(50ms);  // the host notices a close within ~10 ms
  Port again = Port::serial(path);
  ASSERT_TRUE(again.read_until(kBanner));
  EXPECT_EQ(host.connections(), 2);
  again.write("$I\n");
  ASSERT_TRUE(again.read_until("ok\r\n"));
  EXPECT_NE(again.buffer().find("[OPT:V,15,128]"), std::string::npos);
  host.stop();
  EXPECT_FALSE(fs::exists(path)) << "the pty goes away with the host";
}

TEST(sim_host, PseudoTerminalLinkAndHangUpWithReopen) {
  const fs::path dir = fs::temp_directory_path() / ("crdbrd_sim_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  HostOptions o = fast();
  o.link_path = (dir / "ttyGRBL").string();
  o.faults.drop_after_bytes = 20;
  o.faults.reopen_after_s = 0.1;
  Host host(std::make_unique<GrblSimulator>(), o);
  host.start();
  EXPECT_EQ(host.device_path(), o.link_path);
  Port port = Port::serial(o.link_path);
  ASSERT_TRUE(port.read_until(kBanner));
  port.write("G0 X1\nG0 X2\nG0 X3\nG0 X4\nG0 X5\n");  // 30 bytes: the line drops after 20
  EXPECT_FALSE(port.read_until("never", 1, 3s));
  EXPECT_TRUE(port.eof()) << "the host sees a hang-up";
  port.close();
  // A new pty appears behind the link (the kernel may give it the same number).
  const auto reopened = [&] {
    for (const TraceEvent& e : host.trace().events) {
      if (e.text == "pty reopened") return true;
    }
    return false;
  };
  const auto deadline = Clock::now() + 5s;
  while (Clock::now() < deadline && !reopened()) std::this_thread::sleep_for(10ms);
  ASSERT_TRUE(reopened());
  EXPECT_TRUE(fs::exists(o.link_path));
  Port next = Port::serial(o.link_path);
  ASSERT_TRUE(next.read_until(kBanner));
  next.write("G0 X7\n");
  ASSERT_TRUE(next.read_until("ok\r\n"));
  ASSERT_TRUE(host.wait_idle(5s));
  const Trace t = host.trace();
  EXPECT_EQ(t.counters.bytes_received, 20 + 6);
  bool hang_up = false;
  for (const TraceEvent& e : t.events) hang_up |= e.text.rfind("hang-up", 0) == 0;
  EXPECT_TRUE(hang_up);
  host.stop();
  EXPECT_FALSE(fs::exists(o.link_path));
  fs::remove_all(dir);
}

TEST(sim_host, GrblOverTcpWithDropAfterBytes) {
  HostOptions o = fast(EndpointKind::tcp);
  o.faults.drop_after_bytes = 200;
  Host host(std::make_unique<GrblSimulator>(), o);
  host.start();
  ASSERT_GT(host.tcp_port(), 0);
  EXPECT_EQ(host.device_path(), "127.0.0.1:" + std::to_string(host.tcp_port()));
  {
    Port port = Port::tcp(host.tcp_port());
    ASSERT_TRUE(port.ok());
    ASSERT_TRUE(port.read_until(kBanner));
    stream_program(port);  // 83 bytes
    ASSERT_TRUE(host.wait_idle(5s));
    check_program_trace(host.trace());
    // Keep sending: the connection drops at byte 200.
    for (int i = 0; i < 30 && !port.eof(); ++i) {
      port.write("G4 P0.001\n");
      port.read_until("ok\r\n", count(port.buffer(), "ok\r\n") + 1, 2s);
    }
    EXPECT_TRUE(port.eof());
  }
  // The next client gets a freshly reset machine.
  Port port = Port::tcp(host.tcp_port());
  ASSERT_TRUE(port.ok());
  ASSERT_TRUE(port.read_until(kBanner));
  port.write("$G\n");
  ASSERT_TRUE(port.read_until("ok\r\n"));
  EXPECT_EQ(host.connections(), 2);
  EXPECT_EQ(host.trace().counters.bytes_received, 200 + 3);
}

TEST(sim_host, ReplyFaultAndNoResetOnConnect) {
  HostOptions o = fast(EndpointKind::tcp);
  o.faults.reply = LineFault{3, "error:24"};
  GrblOptions g;
  g.reset_on_connect = false;  // a bridge that does not reboot the board: no banner
  Host host(std::make_unique<GrblSimulator>(g), o);
  host.start();
  Port port = Port::tcp(host.tcp_port());
  ASSERT_TRUE(port.ok());
  port.write("G0 X1\nG0 X2\nG0 X3\nG0 X4\n");
  ASSERT_TRUE(port.read_until("\r\n", 4));
  EXPECT_EQ(port.buffer(), "ok\r\nok\r\nerror:24\r\nok\r\n");
  ASSERT_TRUE(host.wait_idle(5s));
  const Trace t = host.trace();
  EXPECT_EQ(t.segments.size(), 3u);
  EXPECT_EQ(t.counters.errors, 1);
}

TEST(sim_host, BaudLimitPacesTheTransfer) {
  HostOptions o = fast();
  o.baud = 38400;  // 3840 bytes/s
  Host host(std::make_unique<GrblSimulator>(), o);
  host.start();
  Port port = Port::serial(host.device_path());
  ASSERT_TRUE(port.read_until(kBanner));
  std::string data;
  int lines = 0;
  while (data.size() < 1024) {
    data += "(comment)\n";  // 10 bytes, answered at once: never fills the RX buffer
    ++lines;
  }
  const auto t0 = Clock::now();
  port.write(data);
  ASSERT_TRUE(port.read_until("ok\r\n", lines, 20s));
  const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  const double expected = data.size() * 10.0 / 38400;  // 0.27 s
  EXPECT_GT(elapsed, 0.5 * expected);
  EXPECT_LT(elapsed, 20 * expected);
  EXPECT_EQ(host.trace().counters.overrun_bytes, 0);
}

TEST(sim_host, OverrunningSenderLosesBytes) {
  HostOptions o = fast();
  o.time_scale = 1;  // the motion is slow next to the wire
  o.baud = 115200;
  Host host(std::make_unique<GrblSimulator>(), o);
  host.start();
  Port port = Port::serial(host.device_path());
  ASSERT_TRUE(port.read_until(kBanner));
  std::string burst;
  for (int i = 0; i < 30; ++i) burst += "G1X" + std::to_string(10 + i) + "F100\n";
  port.write(burst);  // 300 bytes, no character counting
  ASSERT_TRUE(port.read_until("ok\r\n", 15));
  std::this_thread::sleep_for(100ms);  // the rest of the burst reaches the board
  const Trace t = host.trace();
  EXPECT_EQ(t.counters.bytes_received, 300);
  EXPECT_EQ(t.counters.overrun_bytes, 300 - 150 - 128);
  host.stop();
}

TEST(sim_host, CharacterCountingStreamNeverOverruns) {
  // grbl's stream.py protocol: keep the bytes of the lines not yet answered within the 128-byte
  // RX buffer. The planner fills, oks come late, nothing is lost.
  HostOptions o = fast();
  o.baud = 115200;
  Host host(std::make_unique<GrblSimulator>(), o);
  host.start();
  Port port = Port::serial(host.device_path());
  ASSERT_TRUE(port.read_until(kBanner));
  std::vector<std::string> lines = {"G21 G90 M4 S700", "G1 F3000"};
  for (int i = 0; i < 300; ++i) {
    std::string line = "X";
    line += std::to_string(10 + i % 7 * 10);
    line += " Y";
    line += std::to_string(10 + i % 5 * 10);
    lines.push_back(line);
  }
  lines.push_back("M5");
  std::deque<std::size_t> in_flight;
  std::size_t bytes = 0, next = 0;
  int answered = 0;
  while (answered < static_cast<int>(lines.size())) {
    while (next < lines.size() && bytes + lines[next].size() + 1 <= 128) {
      port.write(lines[next] + "\n");
      in_flight.push_back(lines[next].size() + 1);
      bytes += lines[next].size() + 1;
      ++next;
    }
    ASSERT_TRUE(port.read_until("ok\r\n", answered + 1, 10s)) << "line " << answered + 1;
    ++answered;
    bytes -= in_flight.front();
    in_flight.pop_front();
  }
  ASSERT_TRUE(host.wait_idle(10s));
  const Trace t = host.trace();
  EXPECT_EQ(t.counters.overrun_bytes, 0);
  EXPECT_EQ(t.counters.errors, 0);
  EXPECT_EQ(count(port.buffer(), "ok\r\n"), static_cast<int>(lines.size()));
  EXPECT_GE(t.segments.size(), 250u);  // repeated targets are not moves
  for (const Segment& seg : t.segments) {
    if (seg.line > 2) {
      EXPECT_TRUE(seg.on);
    }
  }
  EXPECT_EQ(t.final_state, "Idle");
}

TEST(sim_host, StallAtALine) {
  HostOptions o = fast();
  o.faults.stall_at_line = 2;
  o.faults.stall_s = 0.3;
  Host host(std::make_unique<GrblSimulator>(), o);
  host.start();
  Port port = Port::serial(host.device_path());
  ASSERT_TRUE(port.read_until(kBanner));
  port.write("G21\n");
  ASSERT_TRUE(port.read_until("ok\r\n", 1));
  const auto t0 = Clock::now();
  port.write("G90\n");
  ASSERT_TRUE(port.read_until("ok\r\n", 2));
  const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_GT(elapsed, 0.15) << "the answer to line 2 waited for the stall";
  port.write("G0 X1\n");
  ASSERT_TRUE(port.read_until("ok\r\n", 3));
}

TEST(sim_host, HpglPlotterOverTcp) {
  HpglOptions p;
  Host host(std::make_unique<HpglSimulator>(p), fast(EndpointKind::tcp));
  host.start();
  Port port = Port::tcp(host.tcp_port());
  ASSERT_TRUE(port.ok());
  port.write("\x1b.B");
  ASSERT_TRUE(port.read_until("\r"));
  EXPECT_EQ(port.buffer(), "1024\r");
  port.write("IN;SP1;PU0,0;PD400,0,400,400,0,400,0,0;PU;");
  std::this_thread::sleep_for(50ms);
  ASSERT_TRUE(host.wait_idle(5s));
  const Trace t = host.trace();
  ASSERT_EQ(t.pen_paths.size(), 1u);
  EXPECT_NEAR(t.burn_length_mm(), 40, 1e-9);
}

TEST(sim_host, RunUntilSignalOrCallback) {
  Host host(std::make_unique<GrblSimulator>(), fast());
  int polls = 0;
  const Trace t = run_until_signal(host, [&] { return ++polls >= 3; });
  EXPECT_EQ(t.machine, "grbl");
  EXPECT_FALSE(host.connected());

  Host second(std::make_unique<GrblSimulator>(), fast());
  std::thread killer([] {
    std::this_thread::sleep_for(150ms);
    ::kill(::getpid(), SIGTERM);
  });
  const Trace u = run_until_signal(second);
  killer.join();
  EXPECT_EQ(u.machine, "grbl");
}

}  // namespace
