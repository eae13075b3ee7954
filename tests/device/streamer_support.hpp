#pragma once
// Test helpers of the streamer tests: a small Transport of the tests' own over a file descriptor
// (a pseudo-terminal opened like a serial port, raw 8N1, or a TCP socket), paced at a baud rate
// when asked (as a UART would send), and the real job's programs.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>

#include "crdbrd/device/program.hpp"
#include "crdbrd/device/transport.hpp"
#include "crdbrd/device/writer.hpp"
#include "crdbrd/layout/job.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/sim/trace.hpp"
#include "device_support.hpp"

namespace streamer_test {

using Clock = std::chrono::steady_clock;

/// A non-blocking descriptor driven with poll(2): a lost link (EOF, EIO, POLLHUP, a reset
/// socket) is Error(device_error).
class FdTransport : public crdbrd::device::Transport {
 public:
  FdTransport(int fd, std::string who, bool socket, int pace_baud = 0)
      : fd_(fd), who_(std::move(who)), socket_(socket), pace_bytes_s_(pace_baud / 10.0) {}
  ~FdTransport() override { close(); }

  /// A serial port opened the way a sender opens one: raw, no echo, no line discipline.
  static std::unique_ptr<FdTransport> open_pty(const std::string& path, int pace_baud = 0) {
    const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) throw crdbrd::Error(crdbrd::ExitCode::device_error, "open " + path + ": " + std::strerror(errno));
    termios t{};
    ::tcgetattr(fd, &t);
    ::cfmakeraw(&t);
    ::tcsetattr(fd, TCSANOW, &t);
    return std::make_unique<FdTransport>(fd, "test-pty " + path, false, pace_baud);
  }
  static std::unique_ptr<FdTransport> open_tcp(int port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
      throw crdbrd::Error(crdbrd::ExitCode::device_error, "connect: " + std::string(std::strerror(errno)));
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
    return std::make_unique<FdTransport>(fd, "test-tcp 127.0.0.1:" + std::to_string(port), true);
  }

  void write(std::string_view bytes, std::chrono::milliseconds timeout) override {
    if (fd_ < 0) lost("closed");
    const auto until = Clock::now() + timeout;
    std::size_t done = 0;
    while (done < bytes.size()) {
      std::size_t allowed = bytes.size() - done;
      if (pace_bytes_s_ > 0) {
        const auto now = Clock::now();
        budget_ = std::min(budget_ + std::chrono::duration<double>(now - budget_at_).count() * pace_bytes_s_, 16.0);
        budget_at_ = now;
        if (budget_ < 1) {
          std::this_thread::sleep_for(std::chrono::microseconds(static_cast<long>(1e6 / pace_bytes_s_) + 1));
          if (Clock::now() > until) lost("write timed out");
          continue;
        }
        allowed = std::min(allowed, static_cast<std::size_t>(budget_));
      }
      const ssize_t k = socket_ ? ::send(fd_, bytes.data() + done, allowed, MSG_NOSIGNAL)
                                : ::write(fd_, bytes.data() + done, allowed);
      if (k > 0) {
        done += static_cast<std::size_t>(k);
        if (pace_bytes_s_ > 0) budget_ -= static_cast<double>(k);
        continue;
      }
      if (k < 0 && errno == EINTR) continue;
      if (k < 0 && errno != EAGAIN && errno != EWOULDBLOCK) lost(std::strerror(errno));
      if (Clock::now() > until) lost("write timed out");
      pollfd p{fd_, POLLOUT, 0};
      ::poll(&p, 1, 10);
      if (p.revents & (POLLHUP | POLLERR)) lost("hang-up");
    }
  }

  std::string read(std::chrono::milliseconds timeout) override {
    if (fd_ < 0) lost("closed");
    std::string out;
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(timeout.count()));
    if (r <= 0) return out;
    if ((p.revents & (POLLHUP | POLLERR)) && !(p.revents & POLLIN)) lost("hang-up");
    char buf[4096];
    for (;;) {
      const ssize_t k = socket_ ? ::recv(fd_, buf, sizeof buf, 0) : ::read(fd_, buf, sizeof buf);
      if (k > 0) {
        out.append(buf, static_cast<std::size_t>(k));
        continue;
      }
      if (k < 0 && errno == EINTR) continue;
      if (k < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
      if (!out.empty()) break;  // report the loss at the next read
      lost(k == 0 ? "end of file" : std::strerror(errno));
    }
    return out;
  }

  void discard_input() override {
    char buf[4096];
    while (fd_ >= 0 && (socket_ ? ::recv(fd_, buf, sizeof buf, 0) : ::read(fd_, buf, sizeof buf)) > 0) {
    }
  }
  void close() override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  std::string describe() const override { return who_; }

 private:
  [[noreturn]] void lost(const std::string& why) const {
    throw crdbrd::Error(crdbrd::ExitCode::device_error, who_ + ": link lost (" + why + ")");
  }
  int fd_;
  std::string who_;
  bool socket_;
  double pace_bytes_s_;
  double budget_ = 0;
  Clock::time_point budget_at_ = Clock::now();
};

/// A link to a simulator's pty: the device layer's own serial transport (open_transport with a
/// "<dialect>:serial:PATH" URI, the pty paced at `pace_baud` or at 4 Mbaud), or, with
/// CRDBRD_TEST_OWN_TRANSPORT=1, the tests' FdTransport.
/// `pace_baud`: the line speed the writes are paced at (0: not paced).
inline std::unique_ptr<crdbrd::device::Transport> open_link(const std::string& path, const std::string& dialect,
                                                            int pace_baud = 0) {
  const char* own = std::getenv("CRDBRD_TEST_OWN_TRANSPORT");
  if (own != nullptr && std::string(own) == "1") return FdTransport::open_pty(path, pace_baud);
  std::string uri = dialect + ":serial:" + path + "?baud=" + std::to_string(pace_baud > 0 ? pace_baud : 4000000) +
                    "&flow=none";
  return crdbrd::device::open_transport(crdbrd::device::parse_device_uri(uri));
}

/// A link to a simulator's TCP port: open_transport with "<dialect>:tcp://127.0.0.1:PORT", or
/// the tests' FdTransport with CRDBRD_TEST_OWN_TRANSPORT=1.
inline std::unique_ptr<crdbrd::device::Transport> open_tcp_link(int port, const std::string& dialect) {
  const char* own = std::getenv("CRDBRD_TEST_OWN_TRANSPORT");
  if (own != nullptr && std::string(own) == "1") return FdTransport::open_tcp(port);
  return crdbrd::device::open_transport(
      crdbrd::device::parse_device_uri(dialect + ":tcp://127.0.0.1:" + std::to_string(port)));
}

/// The real job's sheet 1 built for a profile (the program the cut command would send).
inline crdbrd::device::MachineProgram real_program(const crdbrd::device::MachineProfile& profile) {
  const crdbrd::layout::Layout lay = crdbrd::layout::read_layout((device_test::real_job() / "layout.json").string());
  return crdbrd::device::build_program(lay.sheets[0], profile);
}

/// The program's tool-down moves as segments (machine mm), op "on".
inline std::vector<device_test::Seg> program_burns(const crdbrd::device::MachineProgram& prog) {
  std::vector<device_test::Seg> out;
  device_test::P at{0, 0};
  for (const auto& m : prog.moves) {
    const device_test::P to{m.to.x, m.to.y};
    if (m.cut) out.push_back({at, to, "on", 0});
    at = to;
  }
  return out;
}

/// The simulated time (s) of the machine's last soft reset in `t`, or -1 when there was none.
inline double last_reset_time(const crdbrd::sim::Trace& t) {
  double at = -1;
  for (const auto& e : t.events)
    if (e.text == "reset") at = e.t_s;
  return at;
}

/// Whether an event of `t` contains `text`.
inline bool has_event(const crdbrd::sim::Trace& t, const std::string& text) {
  for (const auto& e : t.events)
    if (e.text.find(text) != std::string::npos) return true;
  return false;
}

}  // namespace streamer_test
