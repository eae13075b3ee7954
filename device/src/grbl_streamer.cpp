// Streaming G-code to GRBL 1.1 (and grblHAL), after doc/markdown/interface.md and
// doc/script/stream.py of the Grbl project.
//
// Safety of the beam when a job stops early:
// - abort: 0x18 at once (soft reset: motion stops, the spindle/laser output goes off, the RX
//   buffer and the planner are flushed), then the banner is awaited.
// - error:N: GRBL skips the bad line and goes on with the lines after it, and with character
//   counting those are already in its RX buffer: a skipped travel would become a burn straight to
//   the next contour. So when any line after the bad one is in flight, the streamer soft-resets
//   at once (as abort). When none is (send-response, or the bad line was the last one sent), the
//   moves already planned are the program's own, in order, before the bad line: they are let
//   finish (no reset, so no ALARM:3 and the position is kept) and the streamer waits for Idle
//   (GRBL's laser mode has the beam off when nothing moves).
// - ALARM:N: the machine has stopped by itself (motion halted, beam off); a soft reset then
//   flushes the lines left in its RX buffer so none can run after an unlock. `$X` is never sent.
// - lost link / stall: a 0x18 is tried (it reaches the machine if the link is still up).
//
// executed_through: `ok` means "planned", not "executed" (up to ~15 blocks behind). A line is
// known executed when (a) a status report's position lies on the path of a later answered line
// — searching the answered lines from the oldest one not yet known executed, so the answer is
// the earliest line the position fits (conservative when paths overlap) — then every line before
// that one is done; or (b) a status says Idle and its `?` was sent while every line sent had been
// answered — then every answered line is done (GRBL cannot be Idle with planned blocks once its
// RX buffer is empty). The bad line of an error or alarm caps it: nothing from there on is.
#include "crdbrd/device/grbl_streamer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <deque>

#include "crdbrd/planner/error.hpp"
#include "streamer_common.hpp"

namespace crdbrd::device {

namespace {

using namespace std::chrono_literals;
using detail::Clock;
using Ms = std::chrono::milliseconds;

constexpr char kReset = 0x18;

const char* const kErrors[] = {
    "unknown",
    "expected command letter: a G-code word without its letter",                        // 1
    "bad number format: a missing or malformed value",                                   // 2
    "invalid statement: a '$' system command not recognized or supported",               // 3
    "value < 0: a negative value where a positive one is expected",                      // 4
    "setting disabled: homing is not enabled in the settings",                           // 5
    "value < 3 usec: the step pulse must be longer than 3 microseconds",                 // 6
    "EEPROM read fail: settings restored to defaults",                                   // 7
    "not idle: a '$' command that needs GRBL to be idle",                                // 8
    "G-code lock: G-code is locked out during an alarm or a jog",                         // 9
    "homing not enabled: soft limits need homing",                                       // 10
    "line overflow: too many characters in the line, not executed",                      // 11
    "step rate > 30 kHz: a setting makes the step rate too high",                        // 12
    "check door: the safety door is open",                                               // 13
    "line length exceeded: build info or startup line too long for the EEPROM",          // 14
    "travel exceeded: the jog target is outside the machine's travel",                   // 15
    "invalid jog command: no '=' or a prohibited G-code",                                // 16
    "setting disabled: laser mode needs PWM output",                                     // 17
    "unknown", "unknown",                                                                // 18, 19
    "unsupported command: an unsupported or invalid G-code in the block",                // 20
    "modal group violation: two G-codes of the same modal group in the block",           // 21
    "undefined feed rate: no feed rate set",                                             // 22
    "invalid G-code: the command needs an integer value",                                // 23
    "invalid G-code: two commands in the block need axis words",                         // 24
    "invalid G-code: a word is repeated in the block",                                   // 25
    "invalid G-code: no axis words for a command that needs them",                       // 26
    "invalid G-code: invalid line number",                                               // 27
    "invalid G-code: a required value word is missing",                                  // 28
    "invalid G-code: G59.x work coordinate systems are not supported",                   // 29
    "invalid G-code: G53 only with G0 and G1",                                           // 30
    "invalid G-code: axis words that no command uses",                                   // 31
    "invalid G-code: G2/G3 arcs need at least one in-plane axis word",                   // 32
    "invalid G-code: the motion target is invalid",                                      // 33
    "invalid G-code: invalid arc radius",                                                // 34
    "invalid G-code: G2/G3 arcs need at least one in-plane offset word",                 // 35
    "invalid G-code: unused value words in the block",                                   // 36
    "invalid G-code: G43.1 tool length offset not on the tool length axis",              // 37
    "invalid G-code: tool number above the maximum",                                     // 38
};

const char* const kAlarms[] = {
    "unknown",
    "hard limit triggered: the position is likely lost, re-homing is recommended",               // 1
    "soft limit: a motion target exceeds the machine's travel (position kept)",                  // 2
    "reset while in motion: the position may be lost, re-homing is recommended",                 // 3
    "probe fail: the probe is not in the expected initial state",                                // 4
    "probe fail: the probe did not contact the workpiece",                                       // 5
    "homing fail: reset during the homing cycle",                                                // 6
    "homing fail: the safety door was opened during homing",                                     // 7
    "homing fail: the pull-off did not clear the limit switch",                                  // 8
    "homing fail: no limit switch found within the search distance",                            // 9
    "homing fail: the second limit switch of a dual axis was not found",                         // 10
};

bool starts_with(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }
bool is_banner(const std::string& l) { return starts_with(l, "Grbl") || starts_with(l, "GrblHAL"); }

/// A status report: `<State|MPos:x,y,z|...>` (or WPos with WCO).
struct Status {
  std::string state;
  Vec2 pos{};
  bool has_pos = false;
};

bool parse_xyz(const std::string& v, double out[3]) {
  const char* p = v.c_str();
  for (int i = 0; i < 3; ++i) {
    char* end = nullptr;
    out[i] = std::strtod(p, &end);
    if (end == p) return i >= 2;  // two axes are enough
    p = end;
    if (*p == ',') ++p;
  }
  return true;
}

/// The machine's reply lines, read through the transport, and the status position's state
/// (work coordinate offset of WPos reports).
class Link {
 public:
  Link(Transport& t, std::string& pending) : t_(t), pending_(pending) {}

  /// Reads once (waiting at most `timeout`) and returns the complete lines (without CR LF).
  std::vector<std::string> read(Ms timeout) {
    pending_ += t_.read(timeout);
    std::vector<std::string> out;
    for (std::size_t nl; (nl = pending_.find('\n')) != std::string::npos;) {
      std::string l = pending_.substr(0, nl);
      pending_.erase(0, nl + 1);
      while (!l.empty() && (l.back() == '\r' || l.back() == ' ')) l.pop_back();
      // XON/XOFF or other control bytes a line may carry.
      l.erase(std::remove_if(l.begin(), l.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20; }), l.end());
      if (!l.empty()) out.push_back(std::move(l));
    }
    return out;
  }
  void write(std::string_view bytes) { t_.write(bytes, 5000ms); }

  bool parse_status(const std::string& l, Status& s) {
    if (l.size() < 2 || l.front() != '<' || l.back() != '>') return false;
    const std::string body = l.substr(1, l.size() - 2);
    std::vector<std::string> fields;
    for (std::size_t at = 0;;) {
      const std::size_t bar = body.find('|', at);
      fields.push_back(body.substr(at, bar == std::string::npos ? std::string::npos : bar - at));
      if (bar == std::string::npos) break;
      at = bar + 1;
    }
    s.state = fields[0];
    bool wpos = false;
    double xyz[3] = {0, 0, 0};
    for (std::size_t i = 1; i < fields.size(); ++i) {
      const std::string& f = fields[i];
      double v[3] = {0, 0, 0};
      if (starts_with(f, "MPos:") && parse_xyz(f.substr(5), v)) {
        std::copy(v, v + 3, xyz), s.has_pos = true, wpos = false;
      } else if (starts_with(f, "WPos:") && parse_xyz(f.substr(5), v)) {
        std::copy(v, v + 3, xyz), s.has_pos = true, wpos = true;
      } else if (starts_with(f, "WCO:") && parse_xyz(f.substr(4), v)) {
        wco_ = {v[0], v[1]};
      }
    }
    if (s.has_pos) s.pos = wpos ? Vec2{xyz[0] + wco_.x, xyz[1] + wco_.y} : Vec2{xyz[0], xyz[1]};
    return true;
  }

  /// Waits for the banner; other lines are dropped. False when it does not come in time.
  bool wait_banner(Ms timeout) {
    const auto until = Clock::now() + timeout;
    while (Clock::now() < until) {
      for (const std::string& l : read(20ms))
        if (is_banner(l)) return true;
    }
    return false;
  }

  /// Sends `?` and waits for a status report (other lines go to `other`).
  bool status(Ms timeout, Status& s, std::vector<std::string>* other = nullptr) {
    write("?");
    const auto until = Clock::now() + timeout;
    while (Clock::now() < until) {
      for (const std::string& l : read(20ms)) {
        Status st;
        if (parse_status(l, st)) {
          s = st;
          return true;
        }
        if (other) other->push_back(l);
      }
    }
    return false;
  }

 private:
  Transport& t_;
  std::string& pending_;
  Vec2 wco_{};
};

std::string decode(const std::string& reply) {
  const bool alarm = starts_with(reply, "ALARM:");
  const int code = std::atoi(reply.c_str() + 6);  // after "ALARM:" or "error:"
  return reply + " (" + (alarm ? grbl_alarm_message(code) : grbl_error_message(code)) + ")";
}

}  // namespace

const char* grbl_error_message(int code) {
  return code >= 1 && code <= 38 ? kErrors[code] : "unknown";
}

const char* grbl_alarm_message(int code) {
  return code >= 1 && code <= 10 ? kAlarms[code] : "unknown";
}

double GrblInfo::max_s() const {
  const auto it = settings.find(30);
  return it == settings.end() ? 1000 : it->second;
}
bool GrblInfo::laser_mode() const {
  const auto it = settings.find(32);
  return it != settings.end() && it->second != 0;
}
Vec2 GrblInfo::travel_mm() const {
  const auto a = settings.find(130), b = settings.find(131);
  return {a == settings.end() ? 0 : a->second, b == settings.end() ? 0 : b->second};
}

GrblStreamer::GrblStreamer(Transport& transport, GrblStreamOptions options)
    : t_(transport), options_(std::move(options)) {}

const GrblInfo& GrblStreamer::connect() {
  Link link(t_, pending_);
  // GRBL clears its RX buffer at reset: nothing is sent before the banner.
  if (!link.wait_banner(options_.banner_timeout)) {
    link.write(std::string(1, kReset));
    if (!link.wait_banner(options_.banner_timeout))
      throw Error(ExitCode::device_error, t_.describe() + ": no GRBL banner (\"Grbl 1.1h ['$' for help]\") within " +
                                              std::to_string(options_.banner_timeout.count()) +
                                              " ms, nor after a soft reset; check the port, the baud rate and that "
                                              "the machine is powered");
  }
  const auto command = [&](const std::string& line, std::vector<std::string>& out) {
    link.write(line + "\n");
    const auto until = Clock::now() + options_.reply_timeout;
    while (Clock::now() < until) {
      for (const std::string& l : link.read(20ms)) {
        if (l == "ok") return true;
        if (starts_with(l, "error:")) return false;
        if (starts_with(l, "ALARM:")) continue;
        out.push_back(l);
      }
    }
    throw Error(ExitCode::device_error, t_.describe() + ": no answer to `" + line + "` within " +
                                            std::to_string(options_.reply_timeout.count()) + " ms");
  };
  info_ = GrblInfo{};
  std::vector<std::string> lines;
  if (command("$I", lines)) {
    for (const std::string& l : lines) {
      if (starts_with(l, "[VER:")) {
        const std::string v = l.substr(5, l.size() - 6);
        info_.version = v.substr(0, v.find(':'));
      } else if (starts_with(l, "[OPT:")) {
        std::vector<std::string> f;
        const std::string v = l.substr(5, l.size() - 6);
        for (std::size_t at = 0;;) {
          const std::size_t c = v.find(',', at);
          f.push_back(v.substr(at, c == std::string::npos ? std::string::npos : c - at));
          if (c == std::string::npos) break;
          at = c + 1;
        }
        if (f.size() >= 2 && std::atoi(f[1].c_str()) > 0) info_.planner_blocks = std::atoi(f[1].c_str());
        if (f.size() >= 3 && std::atoi(f[2].c_str()) > 0) info_.rx_buffer_bytes = std::atoi(f[2].c_str());
      }
    }
  }
  lines.clear();
  if (command("$$", lines)) {
    for (const std::string& l : lines) {
      if (l.size() < 4 || l[0] != '$') continue;
      const std::size_t eq = l.find('=');
      if (eq == std::string::npos) continue;
      char* end = nullptr;
      const long n = std::strtol(l.c_str() + 1, &end, 10);
      if (end != l.c_str() + eq) continue;
      info_.settings[static_cast<int>(n)] = std::strtod(l.c_str() + eq + 1, nullptr);
    }
  }
  return info_;
}

void GrblStreamer::check(const MachineProgram& program) const {
  const std::string who = t_.describe();
  const Vec2 travel = info_.travel_mm();
  const double eps = 1e-6;
  const auto mm = [](double v) { return detail::LineMap::format(v); };
  if ((travel.x > 0 && (program.min_mm.x < -eps || program.max_mm.x > travel.x + eps)) ||
      (travel.y > 0 && (program.min_mm.y < -eps || program.max_mm.y > travel.y + eps)))
    throw Error(ExitCode::program_refused,
                who + ": the program reaches X " + mm(program.min_mm.x) + " to " + mm(program.max_mm.x) + ", Y " +
                    mm(program.min_mm.y) + " to " + mm(program.max_mm.y) + " mm but the machine's travel ($130/$131) is " +
                    mm(travel.x) + " x " + mm(travel.y) + " mm; use a profile of this machine or a smaller sheet offset");
  if (info_.settings.count(30)) {
    double s_max = 0;
    for (const Move& m : program.moves)
      if (m.cut) {
        const double s = std::min(program.profile.max_s, program.profile.op(m.operation).power_percent / 100.0 * program.profile.max_s);
        s_max = std::max(s_max, s);
      }
    if (s_max > info_.max_s() + eps)
      throw Error(ExitCode::program_refused, who + ": the program asks for S" + mm(s_max) + " but the machine's $30 (max S) is " +
                                                 mm(info_.max_s()) + "; set the profile's max_s to " + mm(info_.max_s()) +
                                                 " or $30 on the machine");
  }
  if (program.profile.kind == MachineKind::grbl_laser && info_.settings.count(32) && !info_.laser_mode() && !options_.force)
    throw Error(ExitCode::program_refused,
                who + ": the machine is not in laser mode ($32=0): the beam would stay on during travel moves; set $32=1 "
                      "(or force it if this is not a laser)");
}

void GrblStreamer::unlock() {
  Link link(t_, pending_);
  link.write("$X\n");
  const auto until = Clock::now() + options_.reply_timeout;
  while (Clock::now() < until)
    for (const std::string& l : link.read(20ms)) {
      if (l == "ok") return;
      if (starts_with(l, "error:")) throw Error(ExitCode::machine_error, t_.describe() + ": $X: " + decode(l));
    }
  throw Error(ExitCode::device_error, t_.describe() + ": no answer to $X");
}

StreamResult GrblStreamer::stream(const MachineProgram& program, const ProgramText& text, StreamControl& control,
                                  const std::function<void(const Progress&)>& on_progress) {
  Link link(t_, pending_);
  StreamResult r;
  const auto t_start = Clock::now();
  std::vector<std::string> lines = detail::split_lines(text.text);
  for (std::string& l : lines)  // real-time characters never go inside a line
    l.erase(std::remove_if(l.begin(), l.end(),
                           [](char c) {
                             const auto u = static_cast<unsigned char>(c);
                             return u >= 0x80 || c == '?' || c == '!' || c == '~' || u < 0x20;
                           }),
            l.end());
  const std::size_t n = lines.size();
  const int rx = std::max(16, info_.rx_buffer_bytes);

  // Where the machine is, and whether it can run at all.
  Status st;
  try {
    std::vector<std::string> other;
    if (!link.status(options_.reply_timeout, st, &other)) {
      r.outcome = StreamOutcome::timeout;
      r.message = t_.describe() + ": no status report before the job; nothing was sent";
      return r;
    }
  } catch (const Error& e) {
    r.outcome = StreamOutcome::lost;
    r.message = e.what();
    return r;
  }
  r.last_position_mm = st.pos;
  if (starts_with(st.state, "Alarm")) {
    r.outcome = StreamOutcome::alarm;
    r.message = "the machine is in Alarm before the job (nothing was sent): check it, then home or unlock ($X)";
    return r;
  }
  detail::LineMap map(program, text, n, st.pos);

  std::size_t next = 0;          // next line to send
  std::size_t answered = 0;      // lines answered (ok or error), in order
  std::size_t oks = 0;
  std::deque<std::pair<std::size_t, int>> in_flight;  // (line, bytes)
  int used = 0;
  std::int64_t executed = -1;    // executed_through
  std::int64_t cap = static_cast<std::int64_t>(n) - 1;  // nothing after the bad line
  std::int64_t executing = -1;
  Status last = st;
  std::deque<std::pair<std::size_t, bool>> polls;  // per `?` in flight: answered count, nothing in flight
  const double hz = std::clamp(options_.status_hz, 0.2, 5.0);
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
  auto next_poll = Clock::now();
  auto last_heard = Clock::now();
  bool hold_sent = false, stopping = false, finishing = false;
  Clock::time_point resume_sent{};

  const auto mark = [&](std::int64_t through) { executed = std::max(executed, std::min(through, cap)); };
  const auto match = [&](Vec2 p) {
    for (std::size_t i = static_cast<std::size_t>(executed + 1); i < answered; ++i)
      if (map.on_line(i, p, options_.position_tolerance_mm)) {
        mark(static_cast<std::int64_t>(i) - 1);
        return static_cast<std::int64_t>(i);
      }
    return static_cast<std::int64_t>(-1);
  };
  const auto report = [&] {
    Progress p;
    p.lines_total = n;
    p.lines_sent = next;
    p.lines_acked = oks;
    p.executing_line = executing;
    p.state = last.state;
    p.position_mm = last.pos;
    double done_s = map.done_after(executed);
    if (executing >= 0) {
      map.describe(static_cast<std::size_t>(executing), p);
      done_s = std::max(done_s, map.done_at(static_cast<std::size_t>(executing), last.pos));
    } else {
      p.operation = "travel";
    }
    map.fill_time(done_s, detail::seconds_since(t_start), p);
    if (on_progress) on_progress(p);
  };
  // Returns true for an Idle report whose `?` went out with every line sent answered.
  const auto on_status = [&](const Status& s) {
    last_heard = Clock::now();
    last = s;
    r.last_position_mm = s.pos;
    bool all_answered = false;
    std::size_t answered_then = 0;
    if (!polls.empty()) {
      answered_then = polls.front().first;
      all_answered = polls.front().second;
      polls.pop_front();
    }
    const bool settled = s.state == "Idle" && all_answered;
    if (settled) {
      mark(static_cast<std::int64_t>(answered_then) - 1);
      executing = answered_then < n ? -1 : static_cast<std::int64_t>(n) - 1;
    } else if (s.has_pos) {
      const std::int64_t m = match(s.pos);
      if (m >= 0) executing = m;
    }
    report();
    return settled;
  };
  // After a stop: the final position, and everything answered before it is matched.
  const auto final_status = [&] {
    Status s;
    std::vector<std::string> other;
    try {
      if (link.status(options_.reply_timeout, s, &other)) {
        // A reset flushed the planner, an alarm stopped it: the position is where motion ended.
        last = s;
        r.last_position_mm = s.pos;
        if (s.has_pos) match(s.pos);
      }
    } catch (const Error&) {
    }
  };
  const auto soft_reset = [&] {
    link.write(std::string(1, kReset));
    const bool banner = link.wait_banner(options_.reply_timeout);
    polls.clear();
    return banner;
  };
  const auto line_text = [&](std::int64_t i) {
    return i >= 0 && static_cast<std::size_t>(i) < n ? ": " + lines[static_cast<std::size_t>(i)] : std::string();
  };
  const auto finish = [&](StreamOutcome o) {
    r.outcome = o;
    r.lines_acked = oks;
    r.executed_through = std::min(executed, cap);
    if (o == StreamOutcome::done) r.executed_through = static_cast<std::int64_t>(n) - 1;
    return r;
  };
  // This side failed (a progress handler could not write its state: disk full, no descriptors
  // left; memory): stop as for an abort, whatever else is broken, and say how far it got.
  const auto host_failure = [&](const std::string& what) {
    r.message = "the cut stopped because the computer running it failed: " + what;
    try {
      soft_reset();
      final_status();
      r.message += "; soft reset (beam off)";
    } catch (...) {
      try {
        t_.write(std::string(1, kReset), 200ms);  // beam off, if the link still takes it
        r.message += "; soft reset sent (beam off)";
      } catch (...) {
        r.message += "; the soft reset could not be sent: check the machine";
      }
    }
    return finish(StreamOutcome::host_error);
  };

  try {
    for (;;) {
      const auto now = Clock::now();
      if (control.abort.load()) {
        soft_reset();  // motion stops, beam off, RX buffer flushed
        final_status();
        r.message = "aborted by the operator: soft reset (beam off)";
        if (starts_with(last.state, "Alarm"))
          r.message += "; the machine is in Alarm (reset during motion): check it, then home or unlock ($X)";
        return finish(StreamOutcome::aborted);
      }
      // Feed hold and resume.
      if (control.hold.load() && !hold_sent && !stopping) {
        link.write("!");
        hold_sent = true;
      } else if (!control.hold.load() && hold_sent) {
        link.write("~");
        hold_sent = false;
        resume_sent = now;
      } else if (!hold_sent && starts_with(last.state, "Hold:0") && now - resume_sent > 2 * period &&
                 resume_sent != Clock::time_point{}) {
        link.write("~");  // the first `~` came while it was still decelerating
        resume_sent = now;
      }
      // Lines: as many as fit GRBL's RX buffer (character counting), or one at a time.
      if (!stopping && !hold_sent) {
        while (next < n) {
          const int bytes = static_cast<int>(lines[next].size()) + 1;
          const bool fits = options_.character_counting ? used + bytes <= rx - 1 : in_flight.empty();
          if (!fits && !in_flight.empty()) break;
          link.write(lines[next] + "\n");
          in_flight.emplace_back(next, bytes);
          used += bytes;
          ++next;
          if (!options_.character_counting) break;
        }
      }
      // Status polling, between lines, at most status_hz.
      if (now >= next_poll && polls.size() < 2) {
        link.write("?");
        polls.emplace_back(answered, in_flight.empty());
        next_poll = now + period;
      } else if (now >= next_poll) {
        next_poll = now + period;
      }
      const auto wait = std::clamp(std::chrono::duration_cast<Ms>(next_poll - Clock::now()), Ms(1), Ms(20));
      for (const std::string& l : link.read(wait)) {
        Status s;
        if (link.parse_status(l, s)) {
          const bool settled = on_status(s);
          if (settled && !stopping && executed >= static_cast<std::int64_t>(n) - 1 && next == n && in_flight.empty())
            return finish(StreamOutcome::done);
          if (settled && finishing) return finish(StreamOutcome::error);
          continue;
        }
        if (l == "ok" || starts_with(l, "error:")) {
          last_heard = Clock::now();
          if (in_flight.empty()) continue;  // not ours
          const auto [line, bytes] = in_flight.front();
          in_flight.pop_front();
          used -= bytes;
          ++answered;
          if (l == "ok") {
            ++oks;
            continue;
          }
          if (stopping) continue;
          // error:N: stop sending.
          stopping = true;
          cap = static_cast<std::int64_t>(line) - 1;
          r.error_line = static_cast<std::int64_t>(line);
          r.message = decode(l) + " at line " + std::to_string(line + 1) + line_text(static_cast<std::int64_t>(line));
          if (!in_flight.empty()) {
            // Lines after the bad one are in GRBL's buffer and would run without it.
            soft_reset();
            final_status();
            r.message += "; soft reset (beam off, the lines after it dropped)";
            return finish(StreamOutcome::error);
          }
          finishing = true;  // the planned moves are the program's own: let them finish
          r.message += "; the moves before it were finished";
          continue;
        }
        if (starts_with(l, "ALARM:")) {
          last_heard = Clock::now();
          r.error_line = in_flight.empty() ? -1 : static_cast<std::int64_t>(in_flight.front().first);
          if (r.error_line >= 0) cap = std::min(cap, r.error_line - 1);
          r.message = decode(l) + (r.error_line >= 0 ? " at line " + std::to_string(r.error_line + 1) + line_text(r.error_line) : "");
          soft_reset();  // flush the lines in its RX buffer; the alarm stays (never `$X` here)
          final_status();
          r.message += "; the machine is in Alarm: check it, then home or unlock ($X)";
          return finish(StreamOutcome::alarm);
        }
        if (is_banner(l)) {
          r.message = t_.describe() + ": the machine reset itself during the job (\"" + l + "\")";
          final_status();
          return finish(StreamOutcome::lost);
        }
        last_heard = Clock::now();  // [MSG:...], [GC:...]: it is alive
      }
      if (Clock::now() - last_heard > options_.stall_timeout) {
        r.message = t_.describe() + ": the machine stopped answering (no ok, error or status for " +
                    std::to_string(options_.stall_timeout.count()) + " ms)";
        try {
          t_.write(std::string(1, kReset), 200ms);  // beam off, if it still listens
        } catch (const Error&) {
        }
        return finish(StreamOutcome::timeout);
      }
    }
  } catch (const Error& e) {
    if (e.code() != ExitCode::device_error) return host_failure(e.what());
    r.message = e.what();
    try {
      t_.write(std::string(1, kReset), 200ms);
    } catch (const Error&) {
    }
    return finish(StreamOutcome::lost);
  } catch (const std::exception& e) {
    return host_failure(e.what());
  } catch (...) {
    return host_failure("an unknown exception");
  }
}

StreamResult GrblStreamer::frame(const MachineProgram& program, StreamControl& control) {
  Link link(t_, pending_);
  Status st;
  try {
    if (!link.status(options_.reply_timeout, st)) {
      StreamResult r;
      r.outcome = StreamOutcome::timeout;
      r.message = t_.describe() + ": no status report; nothing was sent";
      return r;
    }
  } catch (const Error& e) {
    StreamResult r;
    r.outcome = StreamOutcome::lost;
    r.message = e.what();
    return r;
  }
  MachineProgram box = program;
  box.moves.clear();
  // The box of what the beam will cut (the program's whole reach when it cuts nothing).
  Vec2 a = program.min_mm, b = program.max_mm;
  bool any = false;
  Vec2 at{0, 0};
  for (const Move& m : program.moves) {
    if (m.cut) {
      for (const Vec2 p : {at, m.to}) {
        if (!any) a = b = p, any = true;
        a = {std::min(a.x, p.x), std::min(a.y, p.y)};
        b = {std::max(b.x, p.x), std::max(b.y, p.y)};
      }
    }
    at = m.to;
  }
  for (Vec2 p : {a, Vec2{b.x, a.y}, b, Vec2{a.x, b.y}, a, st.pos}) box.moves.push_back(Move{false, p, layout::Operation::cut_outer, -1});
  box.estimated_s = 0;
  ProgramText text;
  const auto add = [&](const std::string& l, int move) {
    text.text += l + "\n";
    text.line_move.push_back(move);
  };
  add("G21 G90", -1);
  add("M5", -1);  // beam off; G0 never burns in laser mode anyway
  for (std::size_t k = 0; k < box.moves.size(); ++k)
    add("G0 X" + detail::LineMap::format(box.moves[k].to.x) + " Y" + detail::LineMap::format(box.moves[k].to.y),
        static_cast<int>(k));
  return stream(box, text, control);
}

}  // namespace crdbrd::device
