#pragma once
// Where a Host's bytes come from and go to: a pseudo-terminal or a TCP listener. Non-blocking;
// one peer at a time. Private to crdbrd::sim (host.hpp is the public face).
#include <memory>
#include <string>
#include <string_view>

namespace crdbrd::sim {

class Endpoint {
 public:
  virtual ~Endpoint() = default;
  /// Waits up to timeout_ms for input or a change of peer. Never busy-loops: with no peer it
  /// sleeps (a pty's master reports POLLHUP continuously then).
  virtual void wait(int timeout_ms) = 0;
  /// Appends what the peer sent (non-blocking); notices a peer leaving.
  /// Appends what the kernel holds, at most `max_bytes` (the rest stays there, as in a UART).
  virtual void read_available(std::string& into, std::size_t max_bytes) = 0;
  /// Writes what it can now; returns the number of bytes taken.
  virtual std::size_t write_some(std::string_view bytes) = 0;
  virtual bool connected() const = 0;
  /// True once for each new peer (pty: a host opened the slave; TCP: a client connected).
  virtual bool take_connect_event() = 0;
  /// Drops the peer now (fault injection). A pty closes its master: the device is gone until
  /// reopen(); TCP closes the client socket and keeps listening.
  virtual void hang_up() = 0;
  /// pty: a new pseudo-terminal after a hang-up (the symlink follows). TCP: nothing.
  virtual void reopen() = 0;
  /// pty: the link path if one was asked for, else /dev/pts/N. TCP: "127.0.0.1:port".
  virtual std::string path() const = 0;
  /// TCP: the port listened on. pty: 0.
  virtual int port() const = 0;
};

/// Throws crdbrd::Error when the pseudo-terminal cannot be made or the link not written.
std::unique_ptr<Endpoint> make_pty_endpoint(const std::string& link_path);
/// Listens on 127.0.0.1:port (0: an ephemeral port). Throws crdbrd::Error on failure.
std::unique_ptr<Endpoint> make_tcp_endpoint(int port);

}  // namespace crdbrd::sim
