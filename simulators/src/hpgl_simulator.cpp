// HP-GL cut plotter core: input buffer with XON/XOFF, device-control (ESC .) answers, and the
// pen-plotter instruction subset crdbrd's HPGL writer uses. See hpgl_simulator.hpp.
#include "crdbrd/sim/hpgl_simulator.hpp"

#include <algorithm>
#include <cassert>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>

namespace crdbrd::sim {

namespace {
constexpr unsigned char kEsc = 0x1B, kXon = 0x11, kXoff = 0x13;
constexpr double kEps = 1e-9;

// HP-GL error numbers (ESC . E / OE).
constexpr int kUnknownInstruction = 1, kWrongParameterCount = 2, kBadParameter = 3;

bool is_terminator(char c) { return c == ';' || c == '\n'; }
}  // namespace

HpglSimulator::HpglSimulator(HpglOptions options) : options_(options) {
  assert(options_.buffer_bytes > 0 && options_.units_per_mm > 0);
  assert(options_.low_water < options_.high_water);
  trace_.machine = "hpgl";
  trace_.max_power = 0;
  reset_state();
}

void HpglSimulator::reset_state() {
  end_path();
  buffer_.clear();
  pending_.clear();
  moves_.clear();
  move_done_s_ = 0;
  esc_state_ = 0;
  statements_ = 0;
  pos_ = {0, 0};
  pen_down_ = false;
  absolute_ = true;
  pen_ = 0;
  velocity_cm_s_ = options_.default_velocity_cm_s;
  force_ = options_.default_force;
  last_error_ = 0;
  if (xoff_) {
    out_ += static_cast<char>(kXon);
    ++trace_.counters.xon_sent;
    xoff_ = false;
  }
}

std::string HpglSimulator::take_output() {
  std::string out;
  out.swap(out_);
  return out;
}

void HpglSimulator::connect() {
  const bool reset = options_.reset_on_connect;
  trace_.events.push_back({now_, 0, reset ? "connect (reset)" : "connect"});
  if (reset) {
    ++trace_.counters.resets;
    reset_state();
  }
}

// ------------------------------------------------------------------------------------------------
// Input

void HpglSimulator::receive(std::string_view bytes) {
  for (const char ch : bytes) byte_in(static_cast<unsigned char>(ch));
  run(0);  // instructions that take no time execute at once
}

void HpglSimulator::byte_in(unsigned char c) {
  ++trace_.counters.bytes_received;
  switch (esc_state_) {
    case 1:
      esc_state_ = c == '.' ? 2 : 0;
      return;
    case 2:
      // ESC . @ H I M N take parameters up to ':'; the others act at once.
      if (std::strchr("@HIMN", static_cast<char>(c)) != nullptr && c != 0) {
        esc_letter_ = static_cast<char>(c);
        esc_state_ = 3;
      } else {
        esc_state_ = 0;
        device_control(static_cast<char>(c));
      }
      return;
    case 3:
      if (c == ':') {
        esc_state_ = 0;
        device_control(esc_letter_);
      }
      return;
    default:
      break;
  }
  if (c == kEsc) {
    esc_state_ = 1;
    return;
  }
  if (c == kXon || c == kXoff) return;  // the host's own flow control bytes are not data
  if (buffer_fill() >= options_.buffer_bytes) {
    ++trace_.counters.overrun_bytes;
    return;
  }
  buffer_.push_back(static_cast<char>(c));
  flow_control();
}

void HpglSimulator::flow_control() {
  if (!options_.xon_xoff) return;
  if (!xoff_ && buffer_fill() >= options_.high_water) {
    out_ += static_cast<char>(kXoff);
    xoff_ = true;
    ++trace_.counters.xoff_sent;
  } else if (xoff_ && buffer_fill() <= options_.low_water) {
    out_ += static_cast<char>(kXon);
    xoff_ = false;
    ++trace_.counters.xon_sent;
  }
}

void HpglSimulator::device_control(char letter) {
  switch (letter) {
    case 'B':  // free buffer space
      out_ += std::to_string(buffer_free()) + "\r";
      ++trace_.counters.status_reports;
      break;
    case 'L':  // buffer size
      out_ += std::to_string(options_.buffer_bytes) + "\r";
      ++trace_.counters.status_reports;
      break;
    case 'O':  // extended status: 8 = buffer empty and ready, 0 = busy with data
      out_ += std::string(idle() && buffer_.empty() ? "8" : "0") + "\r";
      ++trace_.counters.status_reports;
      break;
    case 'E':  // last RS-232 / HP-GL error, then cleared
      out_ += std::to_string(last_error_) + "\r";
      last_error_ = 0;
      ++trace_.counters.status_reports;
      break;
    case 'K':  // abort graphics: drop the buffer
      buffer_.clear();
      pending_.clear();
      flow_control();
      trace_.events.push_back({now_, statements_, "abort (ESC . K)"});
      break;
    default:  // ESC . @ / H / I / M / N / R / ( / ) ...: configuration, accepted
      break;
  }
}

// ------------------------------------------------------------------------------------------------
// Instructions

bool HpglSimulator::take_statement() {
  const auto end = std::find_if(buffer_.begin(), buffer_.end(), is_terminator);
  if (end == buffer_.end()) {
    if (buffer_fill() >= options_.buffer_bytes) {  // garbage without a terminator: drop it
      buffer_.clear();
      last_error_ = kBadParameter;
      ++trace_.counters.errors;
      trace_.events.push_back({now_, statements_, "buffer full without a terminator"});
      flow_control();
    }
    return false;
  }
  const std::string text(buffer_.begin(), end);
  buffer_.erase(buffer_.begin(), end + 1);
  flow_control();
  // A statement may hold several instructions: a mnemonic (two letters) starts each.
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && !std::isalpha(static_cast<unsigned char>(text[i]))) ++i;
    if (i + 1 >= text.size() && i < text.size()) {
      pending_.push_back({std::string(1, static_cast<char>(std::toupper(text[i]))), ""});
      break;
    }
    if (i >= text.size()) break;
    Instruction ins;
    ins.mnemonic = {static_cast<char>(std::toupper(static_cast<unsigned char>(text[i]))),
                    static_cast<char>(std::toupper(static_cast<unsigned char>(text[i + 1])))};
    i += 2;
    const std::size_t start = i;
    while (i < text.size() && !std::isalpha(static_cast<unsigned char>(text[i]))) ++i;
    ins.params = text.substr(start, i - start);
    pending_.push_back(ins);
  }
  return true;
}

void HpglSimulator::end_path() {
  path_open_ = false;
}

void HpglSimulator::move_to(std::array<double, 2> target) {
  Move m;
  m.from = pos_;
  m.to = target;
  m.down = pen_down_;
  m.speed_cm_s = pen_down_ ? velocity_cm_s_ : options_.pen_up_speed_cm_s;
  m.statement = statements_;
  moves_.push_back(m);
  pos_ = target;
}

void HpglSimulator::execute(const std::string& mnemonic, const std::string& params) {
  ++statements_;
  ++trace_.counters.lines;
  // Parameters: numbers separated by commas and/or spaces.
  std::vector<double> v;
  bool bad = false;
  std::size_t i = 0;
  while (i < params.size()) {
    while (i < params.size() && (params[i] == ',' || params[i] == ' ' || params[i] == '\r' ||
                                 params[i] == '\t')) {
      ++i;
    }
    if (i >= params.size()) break;
    std::size_t j = i;
    if (params[j] == '+') ++i, ++j;
    double x = 0;
    const auto r = std::from_chars(params.data() + i, params.data() + params.size(), x);
    if (r.ec != std::errc() || r.ptr == params.data() + i) {
      bad = true;
      break;
    }
    v.push_back(x);
    i = static_cast<std::size_t>(r.ptr - params.data());
  }
  const auto error = [&](int code) {
    last_error_ = code;
    ++trace_.counters.errors;
    trace_.events.push_back({now_, statements_, "error " + std::to_string(code) + ": " +
                                                    mnemonic + params});
  };
  if (bad) {
    error(kBadParameter);
    return;
  }
  const auto moves = [&] {
    if (v.size() % 2 != 0) error(kWrongParameterCount);
    for (std::size_t k = 0; k + 1 < v.size(); k += 2) {
      move_to(absolute_ ? std::array<double, 2>{v[k], v[k + 1]}
                        : std::array<double, 2>{pos_[0] + v[k], pos_[1] + v[k + 1]});
    }
  };
  if (mnemonic == "PU" || mnemonic == "PD") {
    pen_down_ = mnemonic == "PD";
    if (!pen_down_) end_path();
    moves();
  } else if (mnemonic == "PA" || mnemonic == "PR") {
    absolute_ = mnemonic == "PA";
    moves();
  } else if (mnemonic == "IN") {
    end_path();
    pen_down_ = false;
    absolute_ = true;
    velocity_cm_s_ = options_.default_velocity_cm_s;
    force_ = options_.default_force;
  } else if (mnemonic == "DF") {
    end_path();
    absolute_ = true;
    velocity_cm_s_ = options_.default_velocity_cm_s;
    force_ = options_.default_force;
  } else if (mnemonic == "SP") {
    end_path();
    pen_ = v.empty() ? 0 : static_cast<int>(v[0]);
  } else if (mnemonic == "VS") {
    end_path();
    if (v.empty()) {
      velocity_cm_s_ = options_.default_velocity_cm_s;
    } else if (v[0] > 0) {
      velocity_cm_s_ = v[0];
    } else {
      error(kBadParameter);
    }
  } else if (mnemonic == "FS") {
    end_path();
    if (v.empty()) {
      force_ = options_.default_force;
    } else if (v[0] >= 0) {
      force_ = v[0];
    } else {
      error(kBadParameter);
    }
  } else if (mnemonic == "LT") {
    // line type: a cutter ignores it
  } else {
    error(kUnknownInstruction);
  }
}

void HpglSimulator::run(double seconds) {
  double dt = seconds;
  for (;;) {
    if (!moves_.empty()) {
      if (dt <= kEps) break;
      const Move& m = moves_.front();
      const double dist = std::hypot(m.to[0] - m.from[0], m.to[1] - m.from[1]);
      const double speed_units_s = std::max(m.speed_cm_s, 1e-6) * 10 * options_.units_per_mm;
      const double duration = dist / speed_units_s;
      const double step = std::min(dt, duration - move_done_s_);
      move_done_s_ += step;
      now_ += step;
      dt -= step;
      if (move_done_s_ >= duration - kEps) {
        const double k = 1.0 / options_.units_per_mm;
        Segment s;
        s.from = {m.from[0] * k, m.from[1] * k, 0};
        s.to = {m.to[0] * k, m.to[1] * k, 0};
        s.on = m.down;
        s.power = m.down ? force_ : 0;
        s.tool = pen_;
        s.feed_mm_min = m.speed_cm_s * 600;
        s.line = m.statement;
        s.t_end_s = now_;
        s.t_start_s = now_ - duration;
        trace_.segments.push_back(s);
        if (m.down) {
          trace_.max_power = std::max(trace_.max_power, force_);
          if (!path_open_) {
            PenPath p;
            p.pen = pen_;
            p.velocity_cm_s = velocity_cm_s_;
            p.force = force_;
            p.points_units.push_back(m.from);
            p.points_mm.push_back({m.from[0] * k, m.from[1] * k});
            trace_.pen_paths.push_back(p);
            path_open_ = true;
          }
          trace_.pen_paths.back().points_units.push_back(m.to);
          trace_.pen_paths.back().points_mm.push_back({m.to[0] * k, m.to[1] * k});
        }
        moves_.pop_front();
        move_done_s_ = 0;
      }
      continue;
    }
    if (!pending_.empty()) {
      const Instruction ins = pending_.front();
      pending_.pop_front();
      execute(ins.mnemonic, ins.params);
      continue;
    }
    if (!take_statement()) break;
  }
  if (dt > 0) now_ += dt;
}

void HpglSimulator::advance(double seconds) {
  assert(seconds >= 0);
  run(seconds);
}

bool HpglSimulator::idle() const {
  return moves_.empty() && pending_.empty() &&
         std::find_if(buffer_.begin(), buffer_.end(), is_terminator) == buffer_.end();
}

Trace HpglSimulator::trace() const {
  Trace t = trace_;
  if (t.max_power <= 0) t.max_power = 1;
  t.sim_time_s = now_;
  t.final_state = idle() ? "ready" : "busy";
  return t;
}

}  // namespace crdbrd::sim
