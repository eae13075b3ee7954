#pragma once
/// \file machine_core.hpp
/// The interface a Host drives. A core is a pure, deterministic protocol machine: bytes in,
/// simulated time advanced explicitly, bytes out, a Trace. No I/O, no threads, no wall clock.
#include <cstdint>
#include <string>
#include <string_view>

#include "crdbrd/sim/trace.hpp"

namespace crdbrd::sim {

/// Reply a chosen line with a chosen answer instead of executing it (GRBL).
struct LineFault {
  std::int64_t line = 0;  ///< 1-based, counted as in Segment::line
  std::string reply;      ///< "error:N" (the line is skipped) or "ALARM:N" (the machine stops
                          ///< and enters Alarm; the line gets no other reply)
};

class MachineCore {
 public:
  virtual ~MachineCore() = default;

  /// Bytes arriving from the wire now (at the current simulated time), in order.
  virtual void receive(std::string_view bytes) = 0;
  /// Runs the machine for `seconds` of simulated time (motion, dwell, buffer draining).
  virtual void advance(double seconds) = 0;
  /// Everything the machine sent since the last call.
  virtual std::string take_output() = 0;
  /// A host opened the port (pty) or connected (TCP). A core with "reset on connect" (GRBL's
  /// Arduino auto-reset on DTR) does a power-on reset here, which also sends its banner.
  virtual void connect() = 0;

  /// Nothing moving, nothing waiting: every complete line received has been executed and
  /// answered (a partial line without its newline may remain).
  virtual bool idle() const = 0;
  /// Complete lines (HPGL: statements) received since power-on.
  virtual std::int64_t lines_received() const = 0;
  /// Simulated seconds since the core was made.
  virtual double now() const = 0;
  /// The trace so far (final_state and sim_time_s filled in).
  virtual Trace trace() const = 0;
  /// Fault injection: answer one line with a chosen reply. Cores without line replies (HPGL)
  /// ignore it.
  virtual void set_line_fault(const LineFault& fault) {}
};

}  // namespace crdbrd::sim
