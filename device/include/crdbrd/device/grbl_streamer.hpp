#pragma once
/// \file grbl_streamer.hpp
/// Streams a G-code program to GRBL 1.1 over any Transport: banner, `$I`/`$$`, checks,
/// character-counting (or send-response) streaming, status polling, progress, feed hold,
/// resume, abort, errors and alarms decoded.
#include <chrono>
#include <functional>
#include <map>
#include <string>

#include "crdbrd/device/program.hpp"
#include "crdbrd/device/stream.hpp"
#include "crdbrd/device/transport.hpp"
#include "crdbrd/device/writer.hpp"

namespace crdbrd::device {

/// What `$I` and `$$` said.
struct GrblInfo {
  std::string version;            ///< "1.1h.20190825"
  int planner_blocks = 15;        ///< [OPT:...,15,128]
  int rx_buffer_bytes = 128;      ///< 128 on Grbl, 1024 on grblHAL
  std::map<int, double> settings;  ///< $N=V
  double max_s() const;           ///< $30
  bool laser_mode() const;        ///< $32
  Vec2 travel_mm() const;         ///< $130, $131
};

struct GrblStreamOptions {
  bool character_counting = true;  ///< false: send-response (one line in flight)
  double status_hz = 5;            ///< status polling, at most 5 Hz
  std::chrono::milliseconds banner_timeout{5000};
  /// No answer (ok/error) and no status report for this long while lines are in flight: the
  /// machine has stalled (outcome timeout).
  std::chrono::milliseconds stall_timeout{10000};
  bool force = false;              ///< run a laser program on a machine with $32=0
  /// A status position this close to a line's path counts as on that line (executed_through).
  double position_tolerance_mm = 0.05;
  /// Wait for each `ok` of `$I`, `$$`, `$X` and for the status and banner after a reset.
  std::chrono::milliseconds reply_timeout{5000};
};

class GrblStreamer {
 public:
  explicit GrblStreamer(Transport& transport, GrblStreamOptions options = {});

  /// Waits for the banner (GRBL clears its RX buffer at reset: nothing is sent before it; if none
  /// comes within the timeout, sends one soft reset and waits again), then reads `$I` and `$$`
  /// (settings lines always send-response). Throws Error(device_error) when nothing answers.
  const GrblInfo& connect();
  const GrblInfo& info() const { return info_; }

  /// Refuses, with Error(program_refused), a program that leaves the machine's travel ($130/$131),
  /// asks for more than $30, or is a laser program while $32=0 (unless forced).
  void check(const MachineProgram& program) const;

  /// Streams the program's lines (from `text`, whose line_move maps lines to program moves for
  /// progress) until done, aborted or failed; `on_progress` is called from this thread at least
  /// at every status report. Never sends real-time bytes inside a line. Does not throw for
  /// machine errors or a lost link: they are the result's outcome.
  ///
  /// The beam when it stops early: abort → soft reset (0x18) at once; error:N → soft reset at once
  /// when lines after the bad one are already in GRBL's buffer (they would run without it), else
  /// the planned moves (all before the bad line) finish and it waits for Idle; ALARM:N → the
  /// machine has stopped, a soft reset flushes its buffer (`$X` is never sent); lost link or
  /// stall → a 0x18 is tried. executed_through only counts lines the status position shows done
  /// (the lines before the one it lies on) or that an Idle report after every answer confirms.
  StreamResult stream(const MachineProgram& program, const ProgramText& text, StreamControl& control,
                      const std::function<void(const Progress&)>& on_progress = {});

  /// Traces the program's bounding box with the beam off (G0 at the machine's rate), then returns
  /// to where it started.
  StreamResult frame(const MachineProgram& program, StreamControl& control);

  /// `$X`: only when the operator asks for it.
  void unlock();

 private:
  Transport& t_;
  GrblStreamOptions options_;
  GrblInfo info_;
  std::string pending_;  // received, not yet a whole line
};

/// GRBL 1.1's messages for error:N and ALARM:N ("unknown" for codes it does not have).
const char* grbl_error_message(int code);
const char* grbl_alarm_message(int code);

}  // namespace crdbrd::device
