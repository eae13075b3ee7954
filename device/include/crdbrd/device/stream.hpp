#pragma once
/// \file stream.hpp
/// What the streamers (grbl_streamer.hpp, hpgl_streamer.hpp) share: the operator's controls,
/// progress reports and the outcome of a stream.
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "crdbrd/planner/geometry.hpp"

namespace crdbrd::device {

/// Set from another thread (a Ctrl-C handler, the station); the streamer polls it.
struct StreamControl {
  std::atomic<bool> hold{false};   ///< true: feed hold (GRBL `!`; HPGL: stop sending); false again: resume
  std::atomic<bool> abort{false};  ///< stop now with the beam off (GRBL 0x18; HPGL: stop, `PU;SP0;`)
};

struct Progress {
  std::size_t lines_total = 0;
  std::size_t lines_sent = 0;
  std::size_t lines_acked = 0;      ///< GRBL: `ok`s; HPGL: lines the plotter has taken from its buffer
  std::int64_t executing_line = -1;  ///< 0-based program line being executed (from the position), -1: unknown
  /// Every line up to this one (0-based) is executed for certain (GRBL: from the position, an
  /// Idle report or the `ok`s; it advances even when status reports are lost); -1: none known.
  std::int64_t executed_through = -1;
  int stroke = -1;                  ///< toolpath stroke (contour) of that line, -1: travel or unknown
  std::string operation;            ///< "score", "cut-inner", "cut-outer", "travel"
  double percent = 0;               ///< of the program's estimated machine time
  double eta_s = 0;                 ///< seconds left, from the estimate and the pace so far
  std::string state;                ///< machine state: "Idle", "Run", "Hold:0", "Alarm", ...
  Vec2 position_mm{};               ///< machine position (GRBL status; HPGL: last line taken)
};

enum class StreamOutcome {
  done,     ///< every line executed, machine idle
  aborted,  ///< the operator aborted (StreamControl::abort)
  error,    ///< the machine answered error:N (the job stops at that line)
  alarm,    ///< ALARM:N (never unlocked here)
  lost,     ///< the link was lost (disconnect, unplugged)
  timeout,  ///< the machine stopped answering
  /// This side failed mid-job (the disk, file descriptors, memory, an exception in a progress
  /// handler): the streamer stopped the machine as for an abort (GRBL soft reset: beam off;
  /// plotters: pen up) and says how far it got. Resumable like `lost`.
  host_error,
};
const char* stream_outcome_name(StreamOutcome outcome);

struct StreamResult {
  StreamOutcome outcome = StreamOutcome::done;
  std::string message;              ///< for the operator, decoded: "error:22 (undefined feed rate) at line 123: G1 X5"
  std::int64_t error_line = -1;     ///< 0-based program line of an error or alarm
  std::size_t lines_acked = 0;
  /// Every program line up to and including this one (0-based) has been executed for certain
  /// (from the last status position and the acknowledged lines); -1: none. Resume starts at the
  /// contour of the line after it.
  std::int64_t executed_through = -1;
  Vec2 last_position_mm{};
  /// What happened on the way that the operator should know (cut.log): e.g. a cycle start that
  /// released a hung machine, status reports lost.
  std::vector<std::string> notes;
};

}  // namespace crdbrd::device
