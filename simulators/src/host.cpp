// The simulator host: one thread that moves bytes between an Endpoint and a MachineCore,
// paces them at the baud rate, drives the core's clock from the steady clock × time_scale,
// and injects the faults. See host.hpp.
#include "crdbrd/sim/host.hpp"

#include <algorithm>
#include <cassert>
#include <csignal>
#include <deque>
#include <limits>

#include "endpoint.hpp"

namespace crdbrd::sim {

using Clock = std::chrono::steady_clock;

Host::Host(std::unique_ptr<MachineCore> core, HostOptions options)
    : core_(std::move(core)), options_(std::move(options)) {
  assert(core_ != nullptr && options_.time_scale > 0 && options_.baud >= 0);
}

Host::~Host() { stop(); }

void Host::start() {
  std::lock_guard lock(mutex_);
  if (running_) return;
  endpoint_ = options_.endpoint == EndpointKind::pty ? make_pty_endpoint(options_.link_path)
                                                     : make_tcp_endpoint(options_.tcp_port);
  path_ = endpoint_->path();
  port_ = endpoint_->port();
  if (options_.faults.reply) core_->set_line_fault(*options_.faults.reply);
  stop_ = false;
  running_ = true;
  thread_ = std::thread([this] { loop(); });
}

void Host::stop() {
  {
    std::lock_guard lock(mutex_);
    if (!running_) return;
    stop_ = true;
  }
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(mutex_);
  endpoint_.reset();
  running_ = false;
  connected_ = false;
  cv_.notify_all();
}

std::string Host::device_path() const {
  std::lock_guard lock(mutex_);
  return path_;
}

int Host::tcp_port() const {
  std::lock_guard lock(mutex_);
  return port_;
}

bool Host::connected() const {
  std::lock_guard lock(mutex_);
  return connected_;
}

int Host::connections() const {
  std::lock_guard lock(mutex_);
  return connections_;
}

void Host::with_core(const std::function<void(MachineCore&)>& fn) {
  std::lock_guard lock(mutex_);
  fn(*core_);
}

void Host::host_event(const std::string& text) {
  std::lock_guard lock(mutex_);
  events_.push_back({core_->now(), core_->lines_received(), text});
}

Trace Host::trace() const {
  std::lock_guard lock(mutex_);
  Trace t = core_->trace();
  std::vector<TraceEvent> merged;
  merged.reserve(t.events.size() + events_.size());
  std::merge(t.events.begin(), t.events.end(), events_.begin(), events_.end(),
             std::back_inserter(merged),
             [](const TraceEvent& a, const TraceEvent& b) { return a.t_s < b.t_s; });
  t.events = std::move(merged);
  return t;
}

bool Host::wait_idle(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  const auto called = Clock::now();
  const auto deadline = called + timeout;
  const std::uint64_t first = iterations_;
  const auto steady = [&] {
    if (iterations_ < first + 2 || !idle_since_) return false;
    return Clock::now() - std::max(*idle_since_, called) >= std::chrono::milliseconds(20);
  };
  while (!steady()) {
    if (!running_) return false;
    if (cv_.wait_until(lock, deadline) == std::cv_status::timeout) return steady();
  }
  return true;
}

void Host::loop() {
  const Faults& faults = options_.faults;
  const double scale = options_.time_scale;
  const int baud = options_.baud;
  const auto t0 = Clock::now();
  const auto seconds = [&](Clock::time_point t) {
    return std::chrono::duration<double>(t - t0).count();
  };

  auto last = Clock::now();
  std::deque<std::pair<double, char>> inbound;  // (arrival, real seconds since t0; byte)
  std::string outbound;
  bool throttled = false;    // the last read took all the line could carry
  double wire_free_at = 0;   // when the inbound line has carried its last queued byte
  double out_budget = 0;     // bytes the outbound line may carry now
  std::int64_t received = 0;
  bool dropped = false;
  std::optional<Clock::time_point> reopen_at;
  bool stall_done = false, stalling = false;
  std::optional<Clock::time_point> stall_until;
  bool was_connected = false;

  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (stop_) break;
    }
    const bool busy = !inbound.empty() || !outbound.empty();

    if (stalling) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      if (stall_until && Clock::now() >= *stall_until) {
        stalling = false;
        last = Clock::now();  // the machine was frozen: no jump in simulated time
        host_event("stall ends");
      }
      continue;
    }
    if (reopen_at && Clock::now() >= *reopen_at) {
      reopen_at.reset();
      endpoint_->reopen();
      {
        std::lock_guard lock(mutex_);
        path_ = endpoint_->path();
      }
      host_event("pty reopened");
    }

    if (throttled) std::this_thread::sleep_for(std::chrono::microseconds(200));
    else endpoint_->wait(busy ? 1 : 5);
    if (endpoint_->take_connect_event()) {
      inbound.clear();
      outbound.clear();
      wire_free_at = 0;
      {
        std::lock_guard lock(mutex_);
        ++connections_;
        core_->take_output();  // what it said with nobody listening is lost
        core_->connect();  // records the connect in the trace
      }
      was_connected = true;
    }
    // With a baud rate, bytes leave the kernel only as fast as the line carries them: what the
    // sender wrote ahead waits there, as in a UART's transmit queue, so XOFF stops it in time;
    // what arrives still arrives whether or not the core has room.
    std::string got;
    // With a baud rate the line is a queue the bytes cross one after the other, 10 bits each:
    // a byte arrives 10/baud s after the one before it, and no earlier than 10/baud s after it
    // was read. Only about 2 ms of bytes are taken ahead of the line from the kernel; the rest
    // waits there, as in a UART's transmit queue, so XOFF stops the sender in time.
    std::size_t max_read = std::numeric_limits<std::size_t>::max();
    if (baud > 0) {
      const double ahead = std::max(4.0, baud / 10.0 * 0.002);
      max_read = inbound.size() >= ahead ? 0 : static_cast<std::size_t>(ahead) - inbound.size();
    }
    if (max_read > 0) endpoint_->read_available(got, max_read);
    throttled = baud > 0 && got.size() >= max_read;  // more may wait in the kernel: do not spin on poll
    if (was_connected && !endpoint_->connected()) {
      host_event("disconnect");
      outbound.clear();
    }
    was_connected = endpoint_->connected();

    if (!dropped && faults.drop_after_bytes > 0 &&
        received + static_cast<std::int64_t>(got.size()) >= faults.drop_after_bytes) {
      got.resize(static_cast<std::size_t>(faults.drop_after_bytes - received));
      dropped = true;
      endpoint_->hang_up();
      was_connected = false;
      outbound.clear();
      host_event("hang-up (fault: " + std::to_string(faults.drop_after_bytes) + " bytes)");
      if (options_.endpoint == EndpointKind::pty && faults.reopen_after_s >= 0) {
        reopen_at = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                       std::chrono::duration<double>(faults.reopen_after_s));
      }
    }
    received += static_cast<std::int64_t>(got.size());

    const auto now = Clock::now();
    const double t = seconds(now);
    for (const char c : got) {
      if (baud > 0) {
        wire_free_at = std::max(wire_free_at, t) + 10.0 / baud;
        inbound.emplace_back(wire_free_at, c);
      } else {
        inbound.emplace_back(t, c);
      }
    }
    const double dt_real = std::chrono::duration<double>(now - last).count();
    last = now;

    std::string out;
    std::int64_t lines = 0;
    bool core_idle = false;
    {
      std::lock_guard lock(mutex_);
      core_->advance(dt_real * scale);
      std::string batch;
      while (!inbound.empty() && inbound.front().first <= t) {
        batch += inbound.front().second;
        inbound.pop_front();
      }
      if (!batch.empty()) core_->receive(batch);
      out = core_->take_output();
      lines = core_->lines_received();
      core_idle = core_->idle();
      connected_ = endpoint_->connected();
    }
    if (endpoint_->connected()) outbound += out;  // with nobody listening, replies are lost

    if (!stall_done && faults.stall_at_line > 0 && lines >= faults.stall_at_line) {
      stall_done = true;
      stalling = true;
      if (faults.stall_s >= 0) {
        stall_until = now + std::chrono::duration_cast<Clock::duration>(
                                std::chrono::duration<double>(faults.stall_s));
      }
      {
        std::lock_guard lock(mutex_);
        idle_since_.reset();
      }
      host_event("stall at line " + std::to_string(lines));
      continue;
    }

    std::size_t allowed = outbound.size();
    if (baud > 0) {
      out_budget = std::min(out_budget + dt_real * baud / 10.0, std::max(16.0, baud / 10.0 * 0.02));
      allowed = std::min(allowed, static_cast<std::size_t>(out_budget));
    }
    if (allowed > 0) {
      const std::size_t written = endpoint_->write_some(std::string_view(outbound).substr(0, allowed));
      outbound.erase(0, written);
      if (baud > 0) out_budget -= static_cast<double>(written);
    }

    const bool all_idle = core_idle && inbound.empty() && outbound.empty() && got.empty();
    {
      std::lock_guard lock(mutex_);
      ++iterations_;
      if (!all_idle) {
        idle_since_.reset();
      } else if (!idle_since_) {
        idle_since_ = now;
      }
    }
    cv_.notify_all();
  }
}

// ------------------------------------------------------------------------------------------------

namespace {
volatile std::sig_atomic_t g_signal = 0;
extern "C" void on_stop_signal(int signal) { g_signal = signal; }
}  // namespace

Trace run_until_signal(Host& host, const std::function<bool()>& should_stop) {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  struct sigaction old_int {}, old_term {};
  g_signal = 0;
  ::sigaction(SIGINT, &action, &old_int);
  ::sigaction(SIGTERM, &action, &old_term);
  try {
    host.start();
    while (g_signal == 0 && !(should_stop && should_stop())) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  } catch (...) {
    ::sigaction(SIGINT, &old_int, nullptr);
    ::sigaction(SIGTERM, &old_term, nullptr);
    throw;
  }
  host.stop();
  ::sigaction(SIGINT, &old_int, nullptr);
  ::sigaction(SIGTERM, &old_term, nullptr);
  return host.trace();
}

}  // namespace crdbrd::sim
