#pragma once
/// \file grbl_streamer.hpp
/// Streams a G-code program to GRBL 1.1 over any Transport: banner, `$I`/`$$`, checks,
/// character-counting (or send-response) streaming, status polling, progress, feed hold,
/// resume, abort, errors and alarms decoded.
#include <chrono>
#include <functional>
#include <map>
#include <string>
#include <vector>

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
  /// A `?` without a status report for this long is counted lost; polling goes on regardless
  /// (progress and executed_through then follow the `ok`s).
  std::chrono::milliseconds status_loss{1000};
  /// The machine reports Idle while lines it was sent are still unanswered, for this long: one
  /// cycle start `~` is sent; still no answer this long after it: a stall (outcome timeout)
  /// naming the unanswered line. (GRBL 1.1 can hang so at the end of a program.)
  std::chrono::milliseconds idle_hang_timeout{3000};
  /// Stopping (abort, or a failure on this side): after the feed hold `!`, wait at most this
  /// long for Hold:0 before the soft reset; a reset in Hold:0 keeps the position (no ALARM:3).
  std::chrono::milliseconds stop_hold_timeout{5000};
  /// `$H`: homing may take this long before its `ok`.
  std::chrono::milliseconds homing_timeout{120000};
  bool force = false;              ///< run a laser program on a machine with $32=0
  /// A status position this close to a line's path counts as on that line (executed_through).
  double position_tolerance_mm = 0.05;
  /// Wait for each `ok` of `$I`, `$$`, `$X` and for the status and banner after a reset.
  std::chrono::milliseconds reply_timeout{5000};
};

/// The machine's answer to a `$` command sent by GrblStreamer::command().
struct GrblAnswer {
  std::string reply;                  ///< "ok", "error:N", "ALARM:N"; empty: no answer in time
  std::string decoded;                ///< "error:5 (setting disabled: homing is not enabled ...)"
  std::vector<std::string> messages;  ///< other lines that came before it ([MSG:...], ...)
  bool ok() const { return reply == "ok"; }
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
  /// The beam when it stops early: abort → feed hold, Hold:0 (bounded), soft reset (0x18); error:N → soft reset at once
  /// when lines after the bad one are already in GRBL's buffer (they would run without it), else
  /// the planned moves (all before the bad line) finish and it waits for Idle; ALARM:N → the
  /// machine has stopped, a soft reset flushes its buffer (`$X` is never sent); lost link or
  /// stall → a 0x18 is tried. executed_through only counts lines the status position shows done
  /// (the lines before the one it lies on), that an Idle report received after their answers
  /// confirms, or that have more than the planner's blocks + 6 moving lines answered after them
  /// (when status reports are lost). The operator's abort stops gently: feed hold `!`, Hold:0
  /// (at most stop_hold_timeout), then the soft reset — so GRBL keeps its position (no ALARM:3).
  /// Idle with lines unanswered for idle_hang_timeout: one `~`, then a stall naming the line.
  StreamResult stream(const MachineProgram& program, const ProgramText& text, StreamControl& control,
                      const std::function<void(const Progress&)>& on_progress = {});

  /// Traces the program's bounding box with the beam off (G0 at the machine's rate), then returns
  /// to where it started.
  StreamResult frame(const MachineProgram& program, StreamControl& control);

  /// `$X`: only when the operator asks for it. Throws Error(machine_error) on error:N.
  void unlock();

  /// Sends one `$` line (`$X`, `$H`) and returns the machine's answer (ok / error:N / ALARM:N,
  /// decoded), waiting at most `timeout`. Never throws for the machine's answer; a lost link is
  /// Error(device_error). Only for the operator's explicit commands (`crdbrd unlock`, `home`).
  GrblAnswer command(const std::string& line, std::chrono::milliseconds timeout);
  /// The machine's state from a status report ("Idle", "Alarm", "Run", "Hold:0", ...); empty
  /// when none comes within the reply timeout.
  std::string state();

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
