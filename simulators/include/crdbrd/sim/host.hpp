#pragma once
/// \file host.hpp
/// Runs a MachineCore against a real endpoint — a pseudo-terminal that a sender opens like a
/// serial port, or a TCP listener on 127.0.0.1 — on its own thread, with the core's clock
/// driven by real time × time_scale, an optional baud-rate limit, and injected faults.
///
/// Threading: start() opens the endpoint (so device_path()/tcp_port() are valid when it
/// returns) and starts the thread; every other member may be called from any thread.
/// Errors: start() throws crdbrd::Error(write_failed) when the endpoint cannot be made.
/// pty: the port is raw (cfmakeraw); a sender opening it is a connect (GRBL: reset and banner),
/// closing it a disconnect — noticed within ~10 ms, so a close and reopen faster than that is
/// one connection. While nobody has it open the machine keeps running and its replies are lost.
/// TCP: one client at a time; the next one is accepted after the first leaves.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "crdbrd/sim/machine_core.hpp"
#include "crdbrd/sim/trace.hpp"

namespace crdbrd::sim {

class Endpoint;

/// Faults the host injects. Line numbers are the core's (lines received since power-on).
struct Faults {
  /// Answer line K with "error:N" or "ALARM:N" (passed to the core at start(); GRBL only).
  std::optional<LineFault> reply;
  /// Drop the connection once, after this many bytes were received in total (0: never). The
  /// bytes beyond it are discarded. TCP: the client socket is closed, the next client may
  /// connect. pty: the master is closed (the host sees a hang-up) and the device is gone…
  std::int64_t drop_after_bytes = 0;
  /// …until, after this many real seconds, a new pty is made (a new /dev/pts/N; the link, if
  /// any, is updated). Negative: it never comes back.
  double reopen_after_s = -1;
  /// Stall once line `stall_at_line` has been received (0: never): stop reading, executing and
  /// answering for `stall_s` real seconds (negative: forever). The simulated clock stops too.
  std::int64_t stall_at_line = 0;
  double stall_s = -1;
};

enum class EndpointKind { pty, tcp };

struct HostOptions {
  EndpointKind endpoint = EndpointKind::pty;
  std::string link_path;   ///< pty: keep a symlink here to /dev/pts/N (like socat's link=)
  int tcp_port = 0;        ///< tcp: the port on 127.0.0.1; 0 picks a free one (see tcp_port())
  /// Serial line speed in baud (10 bits per byte); 0 = unlimited. Bytes from the sender are read
  /// from the kernel at once but reach the core at baud/10 bytes per second — so a sender that
  /// overruns the core's buffer really loses bytes; replies are paced the same way.
  int baud = 0;
  double time_scale = 1;   ///< simulated seconds per real second (e.g. 1000 in tests)
  Faults faults;
};

class Host {
 public:
  Host(std::unique_ptr<MachineCore> core, HostOptions options);
  ~Host();  ///< stops the thread
  Host(const Host&) = delete;
  Host& operator=(const Host&) = delete;

  void start();
  /// Stops the thread and closes the endpoint (the pty and its link disappear). Idempotent.
  void stop();

  /// pty: the link path if one was given, else /dev/pts/N. TCP: "127.0.0.1:<port>".
  std::string device_path() const;
  /// TCP: the port actually listened on; 0 for a pty.
  int tcp_port() const;
  /// A sender has the port open / is connected now.
  bool connected() const;
  /// Connections seen so far.
  int connections() const;

  /// A consistent copy of the core's trace (which records each connect), with the host's own
  /// events merged in by time: "disconnect", "hang-up (fault: N bytes)", "pty reopened",
  /// "stall at line K", "stall ends".
  Trace trace() const;
  /// Waits until the machine is idle with every received line executed, nothing in flight on
  /// the wire either way, and nothing unread in the kernel — steadily for 20 ms. False on timeout.
  bool wait_idle(std::chrono::milliseconds timeout);
  /// Runs `fn` on the core under the host's lock (e.g. to inspect GrblSimulator state).
  void with_core(const std::function<void(MachineCore&)>& fn);

 private:
  void loop();
  void host_event(const std::string& text);

  std::unique_ptr<MachineCore> core_;
  HostOptions options_;
  std::unique_ptr<Endpoint> endpoint_;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  bool running_ = false;
  bool connected_ = false;
  int connections_ = 0;
  std::string path_;
  int port_ = 0;
  std::uint64_t iterations_ = 0;
  std::optional<std::chrono::steady_clock::time_point> idle_since_;
  std::vector<TraceEvent> events_;
};

/// Runs `host` (started if it is not yet) until SIGINT or SIGTERM arrives or `should_stop`
/// (polled every 50 ms, may be empty) returns true; then stops it and returns its trace. The
/// previous signal handlers are restored on return.
Trace run_until_signal(Host& host, const std::function<bool()>& should_stop = {});

}  // namespace crdbrd::sim
