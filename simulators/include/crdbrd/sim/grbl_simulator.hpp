#pragma once
/// \file grbl_simulator.hpp
/// A GRBL 1.1 laser controller as a pure protocol core (see machine_core.hpp): the serial RX
/// buffer, the line protocol (`ok` / `error:N` / `ALARM:N`), real-time bytes, the 15-block
/// planner, laser mode, soft limits, and motion in simulated time.
///
/// Model, and where it differs from the firmware:
/// - Real-time bytes (`?` `!` `~` 0x18, and every byte >= 0x80: overrides and the rest) are
///   taken out of the stream on arrival and never enter the RX buffer, even when it is full.
/// - Every other byte enters the RX buffer (rx_buffer_bytes, 128); a byte arriving when it is
///   full is lost and counted (Trace::counters.overrun_bytes) — there is no flow control.
/// - A complete line leaves the RX buffer only when it is executed; a motion line needs a free
///   planner block (planner_blocks, 15, the running block included), so its `ok` waits while the
///   planner is full. That is the contract character-counting streaming relies on. (The
///   firmware takes the line out a little earlier, so this is the stricter of the two.)
/// - Lines: `\n` ends a line, `\r` is ignored. Spaces, `( )` comments and `;` comments are
///   dropped and letters upper-cased before the line is stored; more than line_buffer_chars
///   (80) stored characters gives error:11 and the line is discarded. A line that fills the
///   whole RX buffer without a newline is discarded the same way.
/// - Motion at constant speed per block (no acceleration) except feed hold, which decelerates
///   at $120 (mm/s², X) to a stop (Hold:1, then Hold:0). G0 runs at $110 (mm/min).
/// - Machine space is positive: soft limits ($20=1) allow [0,$130] x [0,$131] x [0,$132]; an
///   axis whose max travel is 0 is not limited. A motion line whose target is outside stops the
///   machine at once, sends ALARM:2 and `[MSG:Reset to continue]`, and (as in GRBL 1.1) the
///   machine then ignores everything but `?` and 0x18 until a soft reset; the line gets no reply.
///   After the reset it stays in Alarm: G-code lines get error:9 until `$X` (or `$H`).
/// - A soft reset keeps the Alarm state (as the firmware does); a power-on reset (connect with
///   reset) clears it, unless homing ($22) is enabled. A soft reset while moving (Run, or Hold:1
///   still decelerating) raises ALARM:3 and the position is lost (position_lost()) until `$H`;
///   G-code gets error:9 until `$X` or `$H`. A reset in Hold:0 (stopped) keeps the position.
/// - Feed hold `!` decelerates at $120 (Hold:1) to a stop (Hold:0); the beam is off while held
///   (GRBL's laser mode, DISABLE_LASER_DURING_HOLD); `~` resumes.
/// - Faults (GrblOptions): hang_at_line (the firmware's end-of-program hang: the line waits
///   unanswered while the machine goes Idle, until a cycle start `~` — or forever), status
///   drops (every Nth `?`, or every `?` in a window of simulated time, gets no report).
/// - Supported: G0 G1 G2 G3 (I J K or R; G17/G18/G19 planes; cut into chords within $12 as
///   mc_arc does, one planner block each, the line's `ok` after its last chord is queued)
///   G4 (P seconds) G20 G21 G54 G61 G90 G91 G94, M0 M1 M2 M30 M3 M4 M5 M7 M8 M9, F S T N P X Y Z,
///   `$` `$$` `$#` `$N=V` `$I` `$G` `$C` `$X` `$H`. Other G/M codes answer error:20.
/// - Line numbers (Segment::line, LineFault::line) count every complete line received since
///   power-on, empty and `$` lines included; a soft reset does not restart them.
/// - Laser: the beam is on for G1/G2/G3 with M3 or M4 and S > 0 ($32=1; with $32=0 also for G0);
///   power = S clamped to [$31, $30]. M4 is recorded as `dynamic` but burns like M3 (constant
///   speed). `$N=V` and `$$` need Idle or Alarm (error:8 otherwise); `$C` needs Idle.
#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "crdbrd/sim/machine_core.hpp"

namespace crdbrd::sim {

struct GrblOptions {
  int rx_buffer_bytes = 128;
  int planner_blocks = 15;
  int line_buffer_chars = 80;
  std::string version = "1.1h.20190825";  ///< `$I` [VER:...]; the banner shows "1.1h"
  bool reset_on_connect = true;           ///< Arduino auto-reset when a host opens the port
  std::optional<LineFault> fault;         ///< also settable through Faults::reply (host.hpp)
  /// Fault: line K (counted as LineFault::line) is not taken from the RX buffer: it waits,
  /// unanswered, while the planner runs dry and the machine reports Idle — GRBL 1.1's hang at the
  /// end of a program. A cycle start `~` releases it (then it runs and is answered), unless
  /// hang_ignores_cycle_start; a soft reset flushes it. 0: no hang.
  std::int64_t hang_at_line = 0;
  bool hang_ignores_cycle_start = false;
  /// Fault: every Nth `?` gets no status report (0: none lost).
  int drop_status_every = 0;
  /// Fault: every `?` arriving at simulated seconds [from, until) gets no report (until <= from: none).
  double drop_status_from_s = 0, drop_status_until_s = 0;
  /// `$N` values that replace the diode-laser defaults (see GrblSimulator::default_settings).
  std::map<int, double> settings;
};

/// The real-time state, as in the status report.
enum class GrblState { idle, run, hold, alarm, check };

class GrblSimulator : public MachineCore {
 public:
  explicit GrblSimulator(GrblOptions options = {});

  /// The defaults of a diode laser: $10=1, $20=1, $22=0, $30=1000, $31=0, $32=1,
  /// $100-$102=80 steps/mm, $110-$112=6000 mm/min, $120-$122=500 mm/s², $130=400, $131=400,
  /// $132=0 (mm), and GRBL's defaults for the rest ($0 $1 $2 $3 $4 $5 $6 $11 $12 $13 $21 $23-$27).
  static std::map<int, double> default_settings();

  void receive(std::string_view bytes) override;
  void advance(double seconds) override;
  std::string take_output() override;
  void connect() override;
  bool idle() const override;
  std::int64_t lines_received() const override { return lines_; }
  double now() const override { return now_; }
  Trace trace() const override;
  void set_line_fault(const LineFault& fault) override { options_.fault = fault; }

  GrblState state() const { return state_; }
  /// "Idle", "Run", "Hold:0", "Hold:1", "Alarm", "Check" — as in the status report.
  std::string state_name() const;
  /// Machine position (mm).
  std::array<double, 3> position() const { return pos_; }
  /// Planner blocks queued (the running one included).
  int planner_fill() const { return static_cast<int>(planner_.size()); }
  /// Bytes in the RX buffer.
  int rx_fill() const { return static_cast<int>(rx_.size()); }
  double setting(int n) const;
  /// True after a reset during motion (ALARM:3) until `$H` homes the machine.
  bool position_lost() const { return position_lost_; }
  /// `?` that got no report (the status-drop faults).
  std::int64_t statuses_dropped() const { return statuses_dropped_; }
  /// The hang fault holds its line now (the machine waits for `~`).
  bool hanging() const { return hanging_; }
  /// The status report the machine would send now, without the framing CR LF:
  /// `<State|MPos:x,y,z|FS:feed,S>` (WPos instead of MPos when $10 bit 0 is clear — no work
  /// offsets, so the same numbers), with `|Bf:free blocks,free RX bytes` before FS when $10
  /// bit 1 (value 2) is set. feed is the current speed (mm/min, 0 when stopped); S the running
  /// block's power, or the programmed S while M3/M4 is on (0 while held in laser mode). No WCO / Ov / Pn fields.
  std::string status_report() const;

 private:
  struct Block {
    std::array<double, 3> from{}, to{};
    double length_mm = 0;
    double feed_mm_min = 0;  // after the axes' max rates
    bool on = false;
    double power = 0;
    LaserMode mode = LaserMode::none;
    std::int64_t line = 0;
  };
  struct Modal {
    int motion = 0;          // 0-3 (G0 G1 G2 G3)
    int plane = 17;
    bool inches = false;     // G20
    bool relative = false;   // G91
    int spindle = 5;         // 3, 4, 5
    int coolant = 9;         // 7, 8, 9
    double feed_mm_min = 0;  // F, always mm/min
    double s = 0;            // S as programmed
  };
  struct Parsed;
  enum class Step { wait, done };

  void power_on();
  void soft_reset();
  void send(const std::string& text);  // appends CR LF
  void reply(std::int64_t line, int error_code);  // 0 = ok
  void alarm(int code);
  void pump();
  Step execute_line(const std::string& raw);
  int parse_gcode(const std::string& line, Parsed& p) const;
  Step run_gcode(const Parsed& p, std::int64_t line);
  int system_line(const std::string& line, bool& reset_after);
  void feed_hold();
  void cycle_start();
  void stop_motion();
  void finish_segment();
  void start_next_block();
  void queue_block(const std::array<double, 3>& from, const std::array<double, 3>& to,
                   std::int64_t line);
  bool outside_limits(const std::array<double, 3>& target) const;
  double power_for(double s) const;
  void record_event(std::int64_t line, const std::string& text);

  GrblOptions options_;
  std::map<int, double> settings_;
  std::string out_;
  std::deque<char> rx_;
  bool discarding_ = false;          // the line at the head overflowed the RX buffer
  bool reset_after_line_ = false;    // `$C` leaving check mode
  std::int64_t lines_ = 0;
  double now_ = 0;
  GrblState state_ = GrblState::idle;
  bool hold_decelerating_ = false;   // Hold:1
  bool locked_until_reset_ = false;  // after ALARM:2: only '?' and 0x18 are served
  Modal modal_;
  std::array<double, 3> pos_{};         // where the tool is
  std::array<double, 3> parser_pos_{};  // where the last queued line ends
  std::deque<Block> planner_;
  bool running_ = false;                // planner_.front() is being executed
  double done_mm_ = 0;                  // along planner_.front()
  double speed_mm_s_ = 0;
  std::array<double, 3> seg_from_{};
  double seg_t0_ = 0;
  // G2/G3 chords that did not fit in the planner yet; the arc's `ok` waits for the last.
  std::deque<std::pair<std::array<double, 3>, std::array<double, 3>>> arc_pending_;
  std::int64_t arc_line_ = 0;
  bool dwelling_ = false;
  double dwell_left_s_ = 0;
  std::int64_t dwell_line_ = 0;
  Trace trace_;
  bool position_lost_ = false;
  std::int64_t status_queries_ = 0, statuses_dropped_ = 0;
  bool hanging_ = false, hang_released_ = false;
};

}  // namespace crdbrd::sim
