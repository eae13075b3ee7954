// GRBL 1.1 laser controller core. The firmware's modules map onto this file as: serial.c (the
// RX ring and its real-time bytes: receive), protocol.c (the line loop: pump, execute_line),
// gcode.c (run_gcode; the parser is grbl_gcode.cpp), system.c (system_line), planner.c + stepper.c (planner_,
// advance), report.c (send, reply, status_report). See grbl_simulator.hpp for the model.
#include "crdbrd/sim/grbl_simulator.hpp"

#include <algorithm>
#include <cassert>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>

#include "format.hpp"
#include "grbl_codes.hpp"

namespace crdbrd::sim {

namespace {

constexpr double kEps = 1e-9;

// Which settings print as integers in `$$` (the rest with 3 decimals; $30/$31 with 0).
bool integer_setting(int n) {
  switch (n) {
    case 0: case 1: case 2: case 3: case 4: case 5: case 6: case 10: case 13:
    case 20: case 21: case 22: case 23: case 26: case 32:
      return true;
    default:
      return false;
  }
}

}  // namespace

using namespace grbl_detail;

std::map<int, double> GrblSimulator::default_settings() {
  return {{0, 10},     {1, 25},     {2, 0},      {3, 0},      {4, 0},      {5, 0},
          {6, 0},      {10, 1},     {11, 0.010}, {12, 0.002}, {13, 0},     {20, 1},
          {21, 0},     {22, 0},     {23, 0},     {24, 25},    {25, 500},   {26, 250},
          {27, 1},     {30, 1000},  {31, 0},     {32, 1},     {100, 80},   {101, 80},
          {102, 80},   {110, 6000}, {111, 6000}, {112, 6000}, {120, 500},  {121, 500},
          {122, 500},  {130, 400},  {131, 400},  {132, 0}};
}

GrblSimulator::GrblSimulator(GrblOptions options) : options_(std::move(options)) {
  assert(options_.rx_buffer_bytes > 0 && options_.planner_blocks > 0);
  settings_ = default_settings();
  for (const auto& [n, v] : options_.settings) settings_[n] = v;
  trace_.machine = "grbl";
  power_on();
}

double GrblSimulator::setting(int n) const {
  const auto it = settings_.find(n);
  return it == settings_.end() ? 0.0 : it->second;
}

// ------------------------------------------------------------------------------------------------
// Output

void GrblSimulator::send(const std::string& text) {
  out_ += text;
  out_ += "\r\n";
}

void GrblSimulator::record_event(std::int64_t line, const std::string& text) {
  trace_.events.push_back({now_, line, text});
}

void GrblSimulator::reply(std::int64_t line, int error_code) {
  if (error_code == kOk) {
    send("ok");
    ++trace_.counters.oks;
    return;
  }
  const std::string text = "error:" + std::to_string(error_code);
  send(text);
  ++trace_.counters.errors;
  record_event(line, text);
}

std::string GrblSimulator::take_output() {
  std::string out;
  out.swap(out_);
  return out;
}

std::string GrblSimulator::state_name() const {
  switch (state_) {
    case GrblState::idle: return "Idle";
    case GrblState::run: return "Run";
    case GrblState::hold: return hold_decelerating_ ? "Hold:1" : "Hold:0";
    case GrblState::alarm: return "Alarm";
    case GrblState::check: return "Check";
  }
  return "Idle";
}

std::string GrblSimulator::status_report() const {
  const int mask = static_cast<int>(setting(10));
  std::string s = "<";
  s += state_name();
  s += (mask & 1) ? "|MPos:" : "|WPos:";
  s += fixed(pos_[0], 3) + "," + fixed(pos_[1], 3) + "," + fixed(pos_[2], 3);
  if (mask & 2) {
    s += "|Bf:" + std::to_string(options_.planner_blocks - static_cast<int>(planner_.size())) +
         "," + std::to_string(options_.rx_buffer_bytes - static_cast<int>(rx_.size()));
  }
  double feed = 0, spindle = 0;
  if (running_ && !planner_.empty() && speed_mm_s_ > 0) {
    feed = speed_mm_s_ * 60;
    spindle = planner_.front().on ? planner_.front().power : 0;
  } else if (modal_.spindle != 5 && !(state_ == GrblState::hold && setting(32) != 0)) {
    spindle = power_for(modal_.s);  // held in laser mode: off (DISABLE_LASER_DURING_HOLD)
  }
  s += "|FS:" + fixed(feed, 0) + "," + fixed(spindle, 0) + ">";
  return s;
}

// ------------------------------------------------------------------------------------------------
// Resets and alarms

void GrblSimulator::power_on() {
  rx_.clear();
  discarding_ = false;
  lines_ = 0;
  planner_.clear();
  running_ = false;
  done_mm_ = speed_mm_s_ = 0;
  dwelling_ = false;
  hold_decelerating_ = false;
  locked_until_reset_ = false;
  hanging_ = hang_released_ = false;
  pos_ = parser_pos_ = {0, 0, 0};
  modal_ = Modal{};
  const bool homing = setting(22) != 0;
  position_lost_ = homing;  // unknown until homed
  state_ = homing ? GrblState::alarm : GrblState::idle;
  send("");
  send("Grbl 1.1h ['$' for help]");
  if (homing) send("[MSG:'$H'|'$X' to unlock]");
}

void GrblSimulator::soft_reset() {
  const bool moving = state_ == GrblState::run || (state_ == GrblState::hold && hold_decelerating_);
  stop_motion();
  if (moving) {
    alarm(3);
    position_lost_ = true;  // the steppers were stopped dead: steps may have been lost
    record_event(0, "position lost");
  }
  if (hanging_) {
    hanging_ = false;  // the held line is flushed with the RX buffer
    hang_released_ = true;
  }
  rx_.clear();
  discarding_ = false;
  dwelling_ = false;
  locked_until_reset_ = false;
  hold_decelerating_ = false;
  modal_ = Modal{};
  parser_pos_ = pos_;
  if (state_ != GrblState::alarm) state_ = GrblState::idle;
  ++trace_.counters.resets;
  record_event(0, "reset");
  send("");
  send("Grbl 1.1h ['$' for help]");
  if (state_ == GrblState::alarm) send("[MSG:'$H'|'$X' to unlock]");
}

void GrblSimulator::alarm(int code) {
  stop_motion();
  dwelling_ = false;
  state_ = GrblState::alarm;
  hold_decelerating_ = false;
  const std::string text = "ALARM:" + std::to_string(code);
  send(text);
  ++trace_.counters.alarms;
  record_event(0, text);
}

void GrblSimulator::connect() {
  const bool reset = options_.reset_on_connect;
  record_event(0, reset ? "connect (reset)" : "connect");
  if (reset) {
    ++trace_.counters.resets;
    power_on();
  }
}

// ------------------------------------------------------------------------------------------------
// Serial input: real-time bytes, the RX buffer, the line loop

void GrblSimulator::receive(std::string_view bytes) {
  for (const char ch : bytes) {
    const auto c = static_cast<unsigned char>(ch);
    ++trace_.counters.bytes_received;
    if (c == '?') {
      ++status_queries_;
      const bool every = options_.drop_status_every > 0 && status_queries_ % options_.drop_status_every == 0;
      const bool window = now_ >= options_.drop_status_from_s && now_ < options_.drop_status_until_s;
      if (every || window) {
        ++statuses_dropped_;  // fault: this `?` is never answered
        continue;
      }
      send(status_report());
      ++trace_.counters.status_reports;
      continue;
    }
    if (c == 0x18) {
      soft_reset();
      continue;
    }
    if (locked_until_reset_) {
      // The critical-event loop serves only '?' and reset; the RX ring still fills up.
      if (c != '!' && c != '~' && c < 0x80) {
        if (static_cast<int>(rx_.size()) >= options_.rx_buffer_bytes) {
          ++trace_.counters.overrun_bytes;
        } else {
          rx_.push_back(ch);
        }
      }
      continue;
    }
    if (c == '!') {
      feed_hold();
      continue;
    }
    if (c == '~') {
      cycle_start();
      continue;
    }
    if (c >= 0x80) continue;  // overrides (0x90-0x9F), jog cancel (0x85), ...: accepted, ignored
    if (static_cast<int>(rx_.size()) >= options_.rx_buffer_bytes) {
      ++trace_.counters.overrun_bytes;
      continue;
    }
    rx_.push_back(ch);
    if (c == '\n' || static_cast<int>(rx_.size()) >= options_.rx_buffer_bytes) pump();
  }
}

void GrblSimulator::pump() {
  while (!locked_until_reset_ && !dwelling_ && arc_pending_.empty()) {
    const auto nl = std::find(rx_.begin(), rx_.end(), '\n');
    if (nl == rx_.end()) {
      if (static_cast<int>(rx_.size()) >= options_.rx_buffer_bytes) {
        rx_.clear();  // a line longer than the whole buffer: its start is dropped
        discarding_ = true;
      }
      return;
    }
    if (options_.hang_at_line > 0 && lines_ + 1 == options_.hang_at_line && !hang_released_) {
      if (!hanging_) record_event(lines_ + 1, "hang (fault): line waits for ~");
      hanging_ = true;  // fault: the line stays in the RX buffer, unanswered
      return;
    }
    const std::string raw(rx_.begin(), nl);
    if (discarding_) {
      rx_.erase(rx_.begin(), nl + 1);
      discarding_ = false;
      ++lines_;
      ++trace_.counters.lines;
      reply(lines_, kOverflow);
      continue;
    }
    if (execute_line(raw) == Step::wait) return;
    rx_.erase(rx_.begin(), rx_.begin() + static_cast<std::ptrdiff_t>(raw.size() + 1));
    if (reset_after_line_) {
      reset_after_line_ = false;
      soft_reset();
    }
  }
}

GrblSimulator::Step GrblSimulator::execute_line(const std::string& raw) {
  // protocol.c: drop '\r', spaces, comments; upper-case; count what is stored.
  std::string line;
  bool paren = false, semicolon = false;
  for (const char c : raw) {
    if (semicolon) break;
    if (paren) {
      if (c == ')') paren = false;
      continue;
    }
    if (c == '(') {
      paren = true;
    } else if (c == ';') {
      semicolon = true;
    } else if (c == '\r' || c == ' ' || c == '\t' || static_cast<unsigned char>(c) < 0x20) {
      // whitespace and control characters are not stored
    } else {
      line += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    }
  }
  const std::int64_t number = lines_ + 1;
  const auto consume = [&] {
    lines_ = number;
    ++trace_.counters.lines;
  };

  if (static_cast<int>(line.size()) > options_.line_buffer_chars) {
    consume();
    reply(number, kOverflow);
    return Step::done;
  }
  if (options_.fault && options_.fault->line == number) {
    consume();
    const std::string& r = options_.fault->reply;
    if (r.rfind("ALARM:", 0) == 0) {
      alarm(std::atoi(r.c_str() + 6));
    } else {
      send(r);
      if (r.rfind("error:", 0) == 0) {
        ++trace_.counters.errors;
      } else if (r == "ok") {
        ++trace_.counters.oks;
      }
      record_event(number, "fault: " + r);
    }
    return Step::done;
  }
  if (line.empty()) {
    consume();
    reply(number, kOk);
    return Step::done;
  }
  if (line[0] == '$') {
    bool reset_after = false;
    const int code = system_line(line, reset_after);
    consume();
    reply(number, code);
    reset_after_line_ = reset_after;  // pump() resets once the line is out of the RX buffer
    return Step::done;
  }
  if (state_ == GrblState::alarm) {
    consume();
    reply(number, kSystemGcLock);
    return Step::done;
  }
  Parsed p;
  const int code = parse_gcode(line, p);
  if (code != kOk) {
    consume();
    reply(number, code);
    return Step::done;
  }
  // Soft limits are checked when the line is parsed, before it waits for a planner block.
  bool outside = p.has_axes && setting(20) != 0 && outside_limits(p.target);
  for (const auto& q : p.arc) outside = outside || (setting(20) != 0 && outside_limits(q));
  if (outside) {
    consume();
    alarm(2);
    send("[MSG:Reset to continue]");
    locked_until_reset_ = true;
    return Step::done;
  }
  if (run_gcode(p, number) == Step::wait) return Step::wait;
  consume();
  if (!dwelling_ && arc_pending_.empty()) reply(number, kOk);
  return Step::done;
}

// ------------------------------------------------------------------------------------------------
// G-code

bool GrblSimulator::outside_limits(const std::array<double, 3>& t) const {
  for (int a = 0; a < 3; ++a) {
    const double travel = setting(130 + a);
    if (travel <= 0) continue;  // an axis with no travel set is not limited
    if (t[a] < -1e-6 || t[a] > travel + 1e-6) return true;
  }
  return false;
}

double GrblSimulator::power_for(double s) const {
  if (s <= 0) return 0;
  return std::clamp(s, setting(31), setting(30));
}

void GrblSimulator::queue_block(const std::array<double, 3>& from, const std::array<double, 3>& to,
                                std::int64_t line) {
  Block b;
  b.from = from;
  b.to = to;
  double sq = 0;
  for (int a = 0; a < 3; ++a) sq += (b.to[a] - b.from[a]) * (b.to[a] - b.from[a]);
  b.length_mm = std::sqrt(sq);
  if (b.length_mm <= 1e-6) return;  // planner.c drops blocks without steps
  // planner.c: the nominal rate is limited so that no axis exceeds its $11x max rate.
  double rate = modal_.motion == 0 ? std::numeric_limits<double>::infinity() : modal_.feed_mm_min;
  for (int a = 0; a < 3; ++a) {
    const double share = std::fabs(b.to[a] - b.from[a]) / b.length_mm;
    if (share > 1e-12 && setting(110 + a) > 0) rate = std::min(rate, setting(110 + a) / share);
  }
  if (!std::isfinite(rate)) rate = 6000;
  b.feed_mm_min = rate;
  const bool spindle_on = modal_.spindle == 3 || modal_.spindle == 4;
  const bool laser_mode = setting(32) != 0;
  b.on = spindle_on && modal_.s > 0 && (modal_.motion != 0 || !laser_mode);
  b.power = b.on ? power_for(modal_.s) : 0;
  b.mode = modal_.spindle == 3 ? LaserMode::constant
           : modal_.spindle == 4 ? LaserMode::dynamic
                                 : LaserMode::none;
  b.line = line;
  planner_.push_back(b);
  if (state_ == GrblState::idle) state_ = GrblState::run;
}

GrblSimulator::Step GrblSimulator::run_gcode(const Parsed& p, std::int64_t line) {
  const bool check = state_ == GrblState::check;
  const bool sync = p.dwell || p.program_end || p.pause;
  if (!check) {
    if (sync && (!planner_.empty() || running_)) return Step::wait;
    if (p.has_axes && static_cast<int>(planner_.size()) >= options_.planner_blocks) {
      return Step::wait;
    }
  }
  modal_ = p.modal;
  if (p.has_axes) {
    if (check) {
      parser_pos_ = p.target;
    } else if (p.arc.empty()) {
      queue_block(parser_pos_, p.target, line);
      parser_pos_ = p.target;
    } else {
      std::array<double, 3> from = parser_pos_;
      for (const auto& q : p.arc) {
        // As mc_arc does, the line waits inside until every chord is in the planner.
        if (arc_pending_.empty() && static_cast<int>(planner_.size()) < options_.planner_blocks) {
          queue_block(from, q, line);
        } else {
          arc_pending_.emplace_back(from, q);
        }
        from = q;
      }
      parser_pos_ = p.target;
      if (!arc_pending_.empty()) arc_line_ = line;
    }
  }
  if (p.program_end) {
    // gcode.c, program end: G1 G17 G90 G94 G54 M5 M9 (feed and S kept).
    modal_.motion = 1;
    modal_.plane = 17;
    modal_.relative = false;
    modal_.spindle = 5;
    modal_.coolant = 9;
    send("[MSG:Pgm End]");
  }
  if (p.pause && !check) {
    state_ = GrblState::hold;
    hold_decelerating_ = false;
  }
  if (p.dwell && !check && p.dwell_s > 0) {
    dwelling_ = true;
    dwell_left_s_ = p.dwell_s;
    dwell_line_ = line;
  }
  return Step::done;
}

// ------------------------------------------------------------------------------------------------
// System ($) commands

int GrblSimulator::system_line(const std::string& line, bool& reset_after) {
  const bool busy = state_ == GrblState::run || state_ == GrblState::hold;
  if (line == "$") {
    send("[HLP:$$ $# $G $I $N $x=val $Nx=line $J=line $SLP $C $X $H ~ ! ? ctrl-x]");
    return kOk;
  }
  if (line == "$$") {
    if (busy) return kIdleError;
    for (const auto& [n, v] : settings_) {
      std::string value = integer_setting(n) ? std::to_string(static_cast<long>(std::lround(v)))
                          : (n == 30 || n == 31) ? fixed(v, 0)
                                                 : fixed(v, 3);
      std::string text = "$";
      text += std::to_string(n);
      text += '=';
      text += value;
      send(text);
    }
    return kOk;
  }
  if (line == "$I") {
    send("[VER:" + options_.version + ":]");
    send("[OPT:V," + std::to_string(options_.planner_blocks) + "," +
         std::to_string(options_.rx_buffer_bytes) + "]");
    return kOk;
  }
  if (line == "$G") {
    const auto g = [](double v) { return fixed(v, 0); };
    send("[GC:G" + std::to_string(modal_.motion) + " G54 G" + std::to_string(modal_.plane) +
         (modal_.inches ? " G20" : " G21") + (modal_.relative ? " G91" : " G90") + " G94 M" +
         std::to_string(modal_.spindle) + " M" + std::to_string(modal_.coolant) + " T0 F" +
         g(modal_.inches ? modal_.feed_mm_min / 25.4 : modal_.feed_mm_min) + " S" + g(modal_.s) +
         "]");
    return kOk;
  }
  if (line == "$#") {
    for (const char* name : {"G54", "G55", "G56", "G57", "G58", "G59", "G28", "G30", "G92"}) {
      send(std::string("[") + name + ":0.000,0.000,0.000]");
    }
    send("[TLO:0.000]");
    send("[PRB:0.000,0.000,0.000:0]");
    return kOk;
  }
  if (line == "$C") {
    if (state_ == GrblState::check) {
      send("[MSG:Disabled]");
      reset_after = true;
      return kOk;
    }
    if (state_ != GrblState::idle) return kIdleError;
    state_ = GrblState::check;
    send("[MSG:Enabled]");
    return kOk;
  }
  if (line == "$X") {
    if (state_ == GrblState::alarm) {
      send("[MSG:Caution: Unlocked]");
      state_ = GrblState::idle;
    }
    return kOk;
  }
  if (line == "$H") {
    if (setting(22) == 0) return kSettingDisabled;
    if (state_ != GrblState::idle && state_ != GrblState::alarm) return kIdleError;
    pos_ = parser_pos_ = {0, 0, 0};  // positive machine space: home is the origin
    state_ = GrblState::idle;
    position_lost_ = false;
    return kOk;
  }
  // $N=V
  std::size_t i = 1;
  double n = 0, v = 0;
  if (!read_number(line, i, n) || i >= line.size() || line[i] != '=') return kInvalidStatement;
  ++i;
  if (!read_number(line, i, v)) return kBadNumberFormat;
  if (i != line.size()) return kInvalidStatement;
  const int key = static_cast<int>(n);
  if (n != key || !settings_.count(key)) return kInvalidStatement;
  if (v < 0) return kNegativeValue;
  if (state_ != GrblState::idle && state_ != GrblState::alarm) return kIdleError;
  settings_[key] = v;
  return kOk;
}

// ------------------------------------------------------------------------------------------------
// Real-time commands

void GrblSimulator::feed_hold() {
  if (state_ == GrblState::run) {
    state_ = GrblState::hold;
    hold_decelerating_ = running_ && speed_mm_s_ > 0;
  } else if (state_ == GrblState::idle) {
    state_ = GrblState::hold;
    hold_decelerating_ = false;
  }
}

void GrblSimulator::cycle_start() {
  if (hanging_ && !options_.hang_ignores_cycle_start && state_ == GrblState::idle) {
    hanging_ = false;
    hang_released_ = true;
    record_event(lines_ + 1, "hang released by ~");
    pump();
    return;
  }
  if (state_ != GrblState::hold || hold_decelerating_) return;
  state_ = planner_.empty() ? GrblState::idle : GrblState::run;
  if (running_) {
    seg_from_ = pos_;
    seg_t0_ = now_;
  }
}

// ------------------------------------------------------------------------------------------------
// Motion

void GrblSimulator::finish_segment() {
  if (planner_.empty()) return;
  const Block& b = planner_.front();
  if (seg_from_ == pos_ && seg_t0_ == now_) return;
  Segment s;
  s.from = seg_from_;
  s.to = pos_;
  s.on = b.on;
  s.power = b.power;
  s.mode = b.mode;
  s.feed_mm_min = b.feed_mm_min;
  s.line = b.line;
  s.t_start_s = seg_t0_;
  s.t_end_s = now_;
  trace_.segments.push_back(s);
  seg_from_ = pos_;
  seg_t0_ = now_;
}

void GrblSimulator::stop_motion() {
  if (running_) finish_segment();
  planner_.clear();
  arc_pending_.clear();
  running_ = false;
  done_mm_ = 0;
  speed_mm_s_ = 0;
  parser_pos_ = pos_;
}

void GrblSimulator::start_next_block() {
  running_ = true;
  done_mm_ = 0;
  const Block& b = planner_.front();
  if (!hold_decelerating_) speed_mm_s_ = b.feed_mm_min / 60;
  seg_from_ = b.from;
  seg_t0_ = now_;
}

void GrblSimulator::advance(double seconds) {
  assert(seconds >= 0);
  double dt = seconds;
  while (dt > kEps) {
    if (dwelling_) {
      const double step = std::min(dt, dwell_left_s_);
      now_ += step;
      dt -= step;
      dwell_left_s_ -= step;
      if (dwell_left_s_ <= kEps) {
        dwelling_ = false;
        reply(dwell_line_, kOk);
        pump();
      }
      continue;
    }
    const bool may_move = state_ == GrblState::run || (state_ == GrblState::hold && hold_decelerating_);
    if (!may_move || planner_.empty()) {
      if (state_ == GrblState::run && planner_.empty()) state_ = GrblState::idle;
      if (state_ == GrblState::hold && hold_decelerating_) hold_decelerating_ = false;
      now_ += dt;
      break;
    }
    if (!running_) start_next_block();
    const Block& b = planner_.front();
    const double remaining = b.length_mm - done_mm_;
    bool block_done = false, stopped = false;
    double step = 0;
    if (hold_decelerating_) {
      const double a = std::max(setting(120), 1.0);
      const double v = speed_mm_s_;
      const double stop_dist = v * v / (2 * a);
      double t_event;
      if (stop_dist <= remaining) {
        t_event = v / a;
      } else {
        t_event = (v - std::sqrt(std::max(0.0, v * v - 2 * a * remaining))) / a;
      }
      step = std::min(dt, t_event);
      done_mm_ += v * step - a * step * step / 2;
      speed_mm_s_ = std::max(0.0, v - a * step);
      if (step >= t_event - kEps) {
        if (stop_dist <= remaining) {
          stopped = true;
        } else {
          block_done = true;
        }
      }
    } else {
      speed_mm_s_ = b.feed_mm_min / 60;
      const double t_left = remaining / speed_mm_s_;
      step = std::min(dt, t_left);
      done_mm_ += speed_mm_s_ * step;
      block_done = step >= t_left - kEps;
    }
    now_ += step;
    dt -= step;
    if (block_done) done_mm_ = b.length_mm;
    const double f = b.length_mm > 0 ? std::min(1.0, done_mm_ / b.length_mm) : 1.0;
    for (int a = 0; a < 3; ++a) pos_[a] = b.from[a] + (b.to[a] - b.from[a]) * f;
    if (block_done) {
      pos_ = b.to;
      finish_segment();
      planner_.pop_front();
      running_ = false;
      if (!arc_pending_.empty()) {
        while (!arc_pending_.empty() &&
               static_cast<int>(planner_.size()) < options_.planner_blocks) {
          queue_block(arc_pending_.front().first, arc_pending_.front().second, arc_line_);
          arc_pending_.pop_front();
        }
        if (arc_pending_.empty()) reply(arc_line_, kOk);  // the arc's line is all in
      }
      if (planner_.empty()) {
        if (state_ == GrblState::run) state_ = GrblState::idle;
        if (hold_decelerating_) {
          hold_decelerating_ = false;
          speed_mm_s_ = 0;
        }
      }
      pump();  // a planner block is free: a waiting line may go in
    } else if (stopped) {
      speed_mm_s_ = 0;
      hold_decelerating_ = false;
      finish_segment();
    }
  }
}

bool GrblSimulator::idle() const {
  return planner_.empty() && !dwelling_ && arc_pending_.empty() && std::find(rx_.begin(), rx_.end(), '\n') == rx_.end();
}

Trace GrblSimulator::trace() const {
  Trace t = trace_;
  t.max_power = setting(30);
  t.sim_time_s = now_;
  t.final_state = state_name();
  return t;
}

}  // namespace crdbrd::sim
