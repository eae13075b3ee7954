#pragma once
/// \file feed.hpp
/// An ideal host in-process: feeds a whole program into a simulator core the way a good sender
/// does (GRBL: character counting against the RX buffer; HPGL: XON/XOFF), in simulated time
/// only, without a port. Deterministic: the dry run of `crdbrd simulate --program`.
#include <cstdint>
#include <string>
#include <vector>

#include "crdbrd/sim/machine_core.hpp"

namespace crdbrd::sim {

struct FeedOptions {
  enum class Protocol { grbl, hpgl } protocol = Protocol::grbl;
  int rx_buffer_bytes = 128;      ///< GRBL: bytes in flight at most rx_buffer_bytes - 1
  double step_s = 0.02;           ///< simulated seconds per step of the clock
  double max_seconds = 7 * 24 * 3600;  ///< give up after this much simulated time
};

struct FeedResult {
  std::int64_t lines_sent = 0;    ///< GRBL lines / HPGL bytes sent
  std::int64_t oks = 0;
  std::vector<std::string> errors;  ///< "line N: error:M" and alarms, in order
  bool alarm = false;             ///< an ALARM stopped the feed
  bool stalled = false;           ///< the machine stopped answering (or max_seconds ran out)
  double seconds = 0;             ///< simulated time until the machine was idle
};

/// Feeds `program` (G-code or HPGL text) into `core` until it is executed, an alarm stops it,
/// or the machine stalls. The core's trace has the rest.
FeedResult feed_program(MachineCore& core, const std::string& program, const FeedOptions& options = {});

}  // namespace crdbrd::sim
