// Reads and writes with timeouts on a non-blocking descriptor (serial line, pty, socket), with
// poll(2): no thread, no busy loop. A lost link becomes Error(device_error) at once.
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "crdbrd/planner/error.hpp"
#include "transport_impl.hpp"

namespace crdbrd::device::detail {

namespace {

using Clock = std::chrono::steady_clock;

int ms_until(Clock::time_point deadline) {
  const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return static_cast<int>(std::clamp<long long>(left, 0, 1 << 30));
}

bool is_lost_errno(int e) {
  return e == EIO || e == ENXIO || e == ENODEV || e == EPIPE || e == ECONNRESET || e == ECONNABORTED ||
         e == ENOTCONN || e == ETIMEDOUT || e == EHOSTUNREACH || e == ENETUNREACH || e == EBADF;
}

}  // namespace

FdStream::FdStream(int fd, std::string who, bool socket) : fd_(fd), who_(std::move(who)), socket_(socket) {}

void FdStream::set_pace(double bytes_per_s) {
  pace_bytes_s_ = bytes_per_s;
  budget_ = 0;
  budget_at_ = Clock::now();
}

void FdStream::lost(const std::string& why) const {
  throw Error(ExitCode::device_error, who_ + ": the link is lost (" + why + ")" +
                                          (lost_hint_.empty() ? "" : "; " + lost_hint_));
}

void FdStream::closed() const {
  throw Error(ExitCode::device_error, who_ + ": used after close (a bug: open the device again)");
}

void FdStream::write(std::string_view bytes, std::chrono::milliseconds timeout) {
  if (fd_ < 0) closed();
  const auto deadline = Clock::now() + timeout;
  std::size_t sent = 0;
  // A UART's lead: what may sit in the kernel beyond the line's pace (20 ms, at least 32 bytes)
  // — little, so that an XOFF finds little under way.
  const double lead = std::max(32.0, pace_bytes_s_ * 0.02);
  while (sent < bytes.size()) {
    if (before_write_) before_write_();
    std::size_t allowed = bytes.size() - sent;
    short events = POLLOUT;
    int wait_ms = -1;  // -1: until POLLOUT
    if (pace_bytes_s_ > 0) {
      const auto now = Clock::now();
      budget_ = std::min(lead, budget_ + std::chrono::duration<double>(now - budget_at_).count() * pace_bytes_s_);
      budget_at_ = now;
      allowed = std::min(allowed, static_cast<std::size_t>(std::max(0.0, budget_)));
      if (allowed == 0) {
        events = 0;  // still reports POLLHUP / POLLERR
        wait_ms = std::max(1, static_cast<int>(std::ceil((1 - budget_) / pace_bytes_s_ * 1000)));
      }
    }
    if (allowed > 0) {
      const ssize_t n = socket_ ? ::send(fd_, bytes.data() + sent, allowed, MSG_NOSIGNAL)
                                : ::write(fd_, bytes.data() + sent, allowed);
      if (n > 0) {
        sent += static_cast<std::size_t>(n);
        budget_ -= static_cast<double>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
        if (is_lost_errno(errno)) lost(std::strerror(errno));
        throw Error(ExitCode::device_error, who_ + ": write failed: " + std::strerror(errno));
      }
    }
    const int left_ms = ms_until(deadline);
    if (left_ms <= 0) {
      throw Error(ExitCode::device_error,
                  who_ + ": write timed out after " + std::to_string(timeout.count()) + " ms with " +
                      std::to_string(sent) + " of " + std::to_string(bytes.size()) +
                      " bytes sent: the device stopped taking bytes" +
                      (timeout_hint_.empty() ? "" : " (" + timeout_hint_ + ")"));
    }
    pollfd p{fd_, events, 0};
    const int r = ::poll(&p, 1, wait_ms < 0 ? left_ms : std::min(wait_ms, left_ms));
    if (r < 0 && errno != EINTR) lost(std::string("poll: ") + std::strerror(errno));
    if (r > 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL)) && !(p.revents & POLLOUT)) {
      int err = 0;
      socklen_t len = sizeof err;
      if (socket_ && ::getsockopt(fd_, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err != 0)
        lost(std::strerror(err));
      lost(p.revents & POLLNVAL ? "descriptor closed" : "hang-up");
    }
  }
}

std::string FdStream::read(std::chrono::milliseconds timeout) {
  if (fd_ < 0) closed();
  const auto deadline = Clock::now() + timeout;
  std::string out;
  char buf[4096];
  for (;;) {
    while (out.size() < (64u << 10)) {
      const ssize_t n = socket_ ? ::recv(fd_, buf, sizeof buf, 0) : ::read(fd_, buf, sizeof buf);
      if (n > 0) {
        out.append(buf, static_cast<std::size_t>(n));
        continue;
      }
      if (n == 0) {
        if (!out.empty()) return out;  // the EOF shows at the next read
        lost(socket_ ? "the peer closed the connection" : "end of file: the device hung up");
      }
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) break;
      if (!out.empty()) return out;
      if (is_lost_errno(errno)) lost(std::strerror(errno));
      throw Error(ExitCode::device_error, who_ + ": read failed: " + std::strerror(errno));
    }
    if (!out.empty()) return out;
    const int left_ms = ms_until(deadline);
    if (left_ms <= 0) return out;
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, left_ms);
    if (r < 0 && errno != EINTR) lost(std::string("poll: ") + std::strerror(errno));
    if (r > 0 && !(p.revents & POLLIN) && (p.revents & (POLLHUP | POLLERR | POLLNVAL))) {
      int err = 0;
      socklen_t len = sizeof err;
      if (socket_ && ::getsockopt(fd_, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err != 0)
        lost(std::strerror(err));
      lost(p.revents & POLLNVAL ? "descriptor closed" : "hang-up");
    }
  }
}

void FdStream::drain() {
  if (fd_ < 0) return;
  char buf[4096];
  for (int i = 0; i < 1024; ++i) {
    const ssize_t n = socket_ ? ::recv(fd_, buf, sizeof buf, 0) : ::read(fd_, buf, sizeof buf);
    if (n <= 0 && !(n < 0 && errno == EINTR)) return;
  }
}

}  // namespace crdbrd::device::detail
