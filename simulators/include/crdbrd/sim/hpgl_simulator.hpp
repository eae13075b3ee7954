#pragma once
/// \file hpgl_simulator.hpp
/// An HP-GL cut plotter as a pure protocol core (see machine_core.hpp): a finite input buffer
/// with XON/XOFF flow control, the device-control sequences a host polls (ESC . B free buffer
/// space, ESC . O status, ESC . E error, ESC . L buffer size), and the instructions
/// IN SP PU PD PA PR VS FS (DF LT accepted, no effect besides DF's reset of VS/FS/PA).
///
/// Model:
/// - Plotter units: 1/units_per_mm mm (40 per mm, HP's 0.025 mm). VS is cm/s, FS the force.
/// - Every byte except ESC sequences enters the input buffer (buffer_bytes); a byte that
///   arrives when it is full is lost and counted (Trace::counters.overrun_bytes).
/// - Flow control (xon_xoff): when the fill rises to high_water or above, XOFF (0x13) is sent
///   once; when it falls to low_water or below, XON (0x11).
/// - Instructions are separated by ';' or a newline (a new mnemonic also ends the previous
///   one); parameters by ',' or spaces, integer or decimal. An instruction leaves the buffer
///   when it starts to execute; moves take simulated time: pen down at VS, pen up at
///   pen_up_speed_cm_s. An unknown mnemonic or a bad parameter counts as an error (HP-GL
///   error 1 / 2 / 3) and is skipped; the plotter does not reply to instructions.
/// - ESC sequences (ESC . <letter>, parameters up to ':') are acted on at arrival, never
///   buffered. Answers end with CR.
/// - Statement numbers (Segment::line) count instructions since power-on.
#include <array>
#include <cstdint>
#include <deque>
#include <string>
#include <string_view>
#include <vector>

#include "crdbrd/sim/machine_core.hpp"

namespace crdbrd::sim {

struct HpglOptions {
  double units_per_mm = 40;
  int buffer_bytes = 1024;
  bool xon_xoff = true;
  int high_water = 768;           ///< XOFF when the fill reaches this (bytes)
  int low_water = 256;            ///< XON when the fill drops to this (bytes)
  double default_velocity_cm_s = 20;
  double pen_up_speed_cm_s = 40;
  double default_force = 80;      ///< FS before any FS instruction (grams)
  bool reset_on_connect = false;  ///< plotters keep their state when a host connects
};

class HpglSimulator : public MachineCore {
 public:
  explicit HpglSimulator(HpglOptions options = {});

  void receive(std::string_view bytes) override;
  void advance(double seconds) override;
  std::string take_output() override;
  /// Records the connect; with reset_on_connect also re-initialises (buffer cleared, IN).
  void connect() override;
  bool idle() const override;
  std::int64_t lines_received() const override { return statements_; }
  double now() const override { return now_; }
  Trace trace() const override;

  /// Bytes in the input buffer.
  int buffer_fill() const { return static_cast<int>(buffer_.size()); }
  int buffer_free() const { return options_.buffer_bytes - buffer_fill(); }
  /// Pen position in plotter units.
  std::array<double, 2> position_units() const { return pos_; }
  bool pen_down() const { return pen_down_; }
  /// True after XOFF was sent and before the XON that follows it.
  bool xoff_active() const { return xoff_; }

 private:
  void reset_state();
  void byte_in(unsigned char c);
  void flow_control();
  void device_control(char letter);
  bool take_statement();            // buffer -> pending_
  void run(double seconds);
  void execute(const std::string& mnemonic, const std::string& params);
  void move_to(std::array<double, 2> target);
  void end_path();

  struct Move {
    std::array<double, 2> from{}, to{};  // plotter units
    bool down = false;
    double speed_cm_s = 0;
    std::int64_t statement = 0;
  };

  HpglOptions options_;
  std::string out_;
  std::deque<char> buffer_;
  bool xoff_ = false;
  // ESC sequence being received: 0 none, 1 after ESC, 2 after ESC '.', 3 reading parameters.
  int esc_state_ = 0;
  char esc_letter_ = 0;
  std::int64_t statements_ = 0;
  double now_ = 0;
  std::array<double, 2> pos_{};      // where the queued moves end (units)
  bool pen_down_ = false;
  bool absolute_ = true;
  int pen_ = 0;
  double velocity_cm_s_ = 0;
  double force_ = 0;
  int last_error_ = 0;
  struct Instruction {
    std::string mnemonic, params;
  };
  std::deque<Instruction> pending_;  // taken from the buffer, not yet executed
  std::deque<Move> moves_;           // of the instruction executing now
  double move_done_s_ = 0;           // time spent on moves_.front()
  bool path_open_ = false;
  Trace trace_;
};

}  // namespace crdbrd::sim
