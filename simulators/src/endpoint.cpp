// Pseudo-terminal and TCP endpoints for the simulator host.
//
// Linux pty notes: a master whose slave is not open reports POLLHUP and read() fails with EIO
// — but only once a slave has been opened and closed; a fresh master looks like an open one.
// So the endpoint opens and closes the slave itself once right after creating it, and from
// then on "no POLLHUP" means a host has the port open. The pair is set raw (cfmakeraw) through
// the master, which sets the slave's termios, so no echo, no CR/LF translation, 8 bits.
#include "endpoint.hpp"

#include <algorithm>
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <thread>

#include "crdbrd/planner/error.hpp"

namespace crdbrd::sim {

namespace {

[[noreturn]] void fail(const std::string& what) {
  throw Error(ExitCode::write_failed, "simulator: " + what + ": " + std::strerror(errno));
}

void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

class PtyEndpoint : public Endpoint {
 public:
  explicit PtyEndpoint(std::string link) : link_(std::move(link)) { open_pty(); }
  ~PtyEndpoint() override {
    close_master();
    if (!link_.empty()) {
      std::error_code ec;
      if (std::filesystem::read_symlink(link_, ec) == slave_name_) std::filesystem::remove(link_, ec);
    }
  }

  void wait(int timeout_ms) override {
    if (master_ < 0) {
      sleep_ms(std::min(timeout_ms, 10));
      return;
    }
    pollfd p{master_, POLLIN, 0};
    if (!connected_) {
      // No host: POLLHUP is reported at once, so look, then sleep.
      ::poll(&p, 1, 0);
      if (p.revents & POLLHUP) {
        sleep_ms(std::min(timeout_ms, 10));
        return;
      }
      connected_ = true;
      connect_event_ = true;
      make_raw(true);
      return;
    }
    ::poll(&p, 1, timeout_ms);
    if ((p.revents & POLLHUP) && !(p.revents & POLLIN)) connected_ = false;
  }

  void read_available(std::string& into, std::size_t max_bytes) override {
    if (master_ < 0 || !connected_) return;
    char buf[4096];
    for (std::size_t left = max_bytes; left > 0;) {
      const ssize_t n = ::read(master_, buf, std::min(sizeof buf, left));
      if (n > 0) {
        into.append(buf, static_cast<std::size_t>(n));
        left -= static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && errno == EIO) connected_ = false;  // the host closed the port
      return;
    }
  }

  std::size_t write_some(std::string_view bytes) override {
    if (master_ < 0 || !connected_ || bytes.empty()) return 0;
    const ssize_t n = ::write(master_, bytes.data(), bytes.size());
    if (n > 0) return static_cast<std::size_t>(n);
    if (n < 0 && errno == EIO) connected_ = false;
    return 0;
  }

  bool connected() const override { return connected_; }
  bool take_connect_event() override {
    const bool e = connect_event_;
    connect_event_ = false;
    return e;
  }
  void hang_up() override { close_master(); }
  void reopen() override {
    close_master();
    open_pty();
  }
  std::string path() const override { return link_.empty() ? slave_name_ : link_; }
  int port() const override { return 0; }

 private:
  /// Raw bytes both ways (no echo, no line editing), keeping the flow control a sender may have
  /// set on its side already (IXON/IXOFF: software; CRTSCTS: hardware).
  void make_raw(bool keep_flow_control) {
    termios t{};
    if (::tcgetattr(master_, &t) == 0) {
      const tcflag_t in_flow = keep_flow_control ? t.c_iflag & (IXON | IXOFF) : 0;
      const tcflag_t hw_flow = keep_flow_control ? t.c_cflag & CRTSCTS : 0;
      ::cfmakeraw(&t);
      t.c_iflag |= in_flow;
      t.c_cflag |= hw_flow;
      ::tcsetattr(master_, TCSANOW, &t);
    }
  }

  void open_pty() {
    master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (master_ < 0) fail("posix_openpt");
    if (::grantpt(master_) != 0 || ::unlockpt(master_) != 0) fail("grantpt/unlockpt");
    const char* name = ::ptsname(master_);
    if (name == nullptr) fail("ptsname");
    slave_name_ = name;
    make_raw(false);
    // Open and close the slave once, so that "no slave open" shows as POLLHUP from now on.
    const int s = ::open(slave_name_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (s < 0) fail("open " + slave_name_);
    ::close(s);
    connected_ = false;
    connect_event_ = false;
    if (!link_.empty()) {
      const std::string tmp = link_ + ".tmp" + std::to_string(::getpid());
      ::unlink(tmp.c_str());
      if (::symlink(slave_name_.c_str(), tmp.c_str()) != 0) fail("symlink " + tmp);
      if (::rename(tmp.c_str(), link_.c_str()) != 0) fail("rename to " + link_);
    }
  }

  void close_master() {
    if (master_ >= 0) ::close(master_);
    master_ = -1;
    connected_ = false;
  }

  std::string link_;
  std::string slave_name_;
  int master_ = -1;
  bool connected_ = false;
  bool connect_event_ = false;
};

class TcpEndpoint : public Endpoint {
 public:
  explicit TcpEndpoint(int port) {
    listen_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (listen_ < 0) fail("socket");
    const int one = 1;
    ::setsockopt(listen_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    if (::bind(listen_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      const int e = errno;
      ::close(listen_);
      errno = e;
      fail("bind 127.0.0.1:" + std::to_string(port));
    }
    if (::listen(listen_, 4) != 0) fail("listen");
    socklen_t len = sizeof a;
    ::getsockname(listen_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }
  ~TcpEndpoint() override {
    hang_up();
    ::close(listen_);
  }

  void wait(int timeout_ms) override {
    pollfd p{client_ >= 0 ? client_ : listen_, POLLIN, 0};
    ::poll(&p, 1, timeout_ms);
    if (client_ < 0 && (p.revents & POLLIN)) {
      const int c = ::accept4(listen_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (c >= 0) {
        const int one = 1;
        ::setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        client_ = c;
        connect_event_ = true;
      }
    }
  }

  void read_available(std::string& into, std::size_t max_bytes) override {
    if (client_ < 0) return;
    char buf[4096];
    for (std::size_t left = max_bytes; left > 0;) {
      const ssize_t n = ::recv(client_, buf, std::min(sizeof buf, left), 0);
      if (n > 0) {
        into.append(buf, static_cast<std::size_t>(n));
        left -= static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK)) hang_up();
      return;
    }
  }

  std::size_t write_some(std::string_view bytes) override {
    if (client_ < 0 || bytes.empty()) return 0;
    const ssize_t n = ::send(client_, bytes.data(), bytes.size(), MSG_NOSIGNAL);
    if (n > 0) return static_cast<std::size_t>(n);
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) hang_up();
    return 0;
  }

  bool connected() const override { return client_ >= 0; }
  bool take_connect_event() override {
    const bool e = connect_event_;
    connect_event_ = false;
    return e;
  }
  void hang_up() override {
    if (client_ >= 0) ::close(client_);
    client_ = -1;
  }
  void reopen() override {}
  std::string path() const override { return "127.0.0.1:" + std::to_string(port_); }
  int port() const override { return port_; }

 private:
  int listen_ = -1;
  int client_ = -1;
  int port_ = 0;
  bool connect_event_ = false;
};

}  // namespace

std::unique_ptr<Endpoint> make_pty_endpoint(const std::string& link_path) {
  return std::make_unique<PtyEndpoint>(link_path);
}

std::unique_ptr<Endpoint> make_tcp_endpoint(int port) {
  return std::make_unique<TcpEndpoint>(port);
}

}  // namespace crdbrd::sim
