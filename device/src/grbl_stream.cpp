// Streaming G-code to GRBL 1.1 (and grblHAL), after doc/markdown/interface.md and
// doc/script/stream.py of the Grbl project.
//
// Safety of the beam when a job stops early:
// - abort (the operator, or a failure on this side): feed hold `!` first, then the status is
//   polled until Hold:0 (the machine has decelerated along its path and stopped; GRBL's laser
//   mode has the beam off while held), at most stop_hold_timeout; then 0x18 (soft reset: the
//   spindle/laser output goes off, the RX buffer and the planner are flushed) and the banner is
//   awaited. A reset in Hold:0 keeps GRBL's position (no ALARM:3); when Hold:0 does not come in
//   time, the reset is sent anyway.
// - error:N: GRBL skips the bad line and goes on with the lines after it, and with character
//   counting those are already in its RX buffer: a skipped travel would become a burn straight to
//   the next contour. So when any line after the bad one is in flight, the streamer soft-resets
//   at once (no hold: the deceleration could already run on a line after the bad one). When none
//   is (send-response, or the bad line was the last one sent), the moves already planned are the
//   program's own, in order, before the bad line: they are let finish (no reset, so no ALARM:3
//   and the position is kept) and the streamer waits for Idle (the beam is off when nothing moves).
// - ALARM:N: the machine has stopped by itself (motion halted, beam off); a soft reset then
//   flushes the lines left in its RX buffer so none can run after an unlock. `$X` is never sent.
// - Idle with lines unanswered (GRBL 1.1's hang at the end of a program): after
//   idle_hang_timeout one cycle start `~`; still no answer after as long again: a stall naming
//   the line, soft reset (the machine is Idle: no alarm).
// - lost link / stall: a 0x18 is tried (it reaches the machine if the link is still up).
//
// executed_through: `ok` means "planned", not "executed" (up to ~15 blocks behind). A line is
// known executed when (a) a status report's position lies on the path of a later answered line
// — searching the answered lines from the oldest one not yet known executed, so the answer is
// the earliest line the position fits (conservative when paths overlap) — then every line before
// that one is done; or (b) a status report says Idle: GRBL writes its replies in order, so every
// line answered before that report on the wire had been planned before the report was made, and
// Idle means the planner was empty — every such line is done; or (c) more than the planner's
// blocks + 10 (the stepper's segment buffer; grblHAL's is 10) lines that move at least 0.5 mm
// were answered after it: its block has left the planner and the segment buffer. (c) keeps
// progress and the resume point moving when status reports are lost. The bad line of an error
// or alarm caps it: nothing from there on is.
//
// Status polling goes on through lost reports: a `?` unanswered for status_loss is counted
// lost, and at most two are outstanding. A stall is declared by time only (stall_timeout
// without any ok, error or status report).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <optional>

#include "crdbrd/device/grbl_streamer.hpp"
#include "crdbrd/planner/error.hpp"
#include "grbl_link.hpp"
#include "streamer_common.hpp"

namespace crdbrd::device {

using namespace grbl;

namespace {

std::string seconds_text(Ms ms) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", static_cast<double>(ms.count()) / 1000.0);
  return buf;
}

}  // namespace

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
    r.message = "the machine is in Alarm before the job (nothing was sent): check it, then home or unlock "
                "(`crdbrd home` / `crdbrd unlock`)";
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
  std::deque<Clock::time_point> polls;  // `?` sent and not yet answered, oldest first
  std::int64_t polls_lost = 0;
  // Answered lines that move >= 0.5 mm (a planner block each), not yet known executed by (c).
  std::deque<std::size_t> planned;
  const std::size_t blocks_bound = static_cast<std::size_t>(std::max(1, info_.planner_blocks)) + 10;
  const double hz = std::clamp(options_.status_hz, 0.2, 5.0);
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
  auto next_poll = Clock::now();
  auto last_heard = Clock::now();
  auto last_report = Clock::now();
  bool hold_sent = false, stopping = false, finishing = false;
  Clock::time_point resume_sent{};
  std::optional<Clock::time_point> idle_since;  // Idle reported with lines unanswered, since
  bool nudged = false;                          // a `~` was sent for it

  const auto mark = [&](std::int64_t through) { executed = std::max(executed, std::min(through, cap)); };
  const auto match = [&](Vec2 p) {
    for (std::size_t i = static_cast<std::size_t>(std::max<std::int64_t>(executed + 1, 0)); i < answered; ++i)
      if (map.on_line(i, p, options_.position_tolerance_mm)) {
        mark(static_cast<std::int64_t>(i) - 1);
        return static_cast<std::int64_t>(i);
      }
    return static_cast<std::int64_t>(-1);
  };
  const auto report = [&] {
    last_report = Clock::now();
    Progress p;
    p.lines_total = n;
    p.lines_sent = next;
    p.lines_acked = oks;
    p.executing_line = executing;
    p.executed_through = std::min(executed, cap);
    p.state = last.state;
    p.position_mm = last.pos;
    double done_s = map.done_after(executed);
    if (executing >= 0) {
      map.describe(static_cast<std::size_t>(executing), p);
      done_s = std::max(done_s, map.done_at(static_cast<std::size_t>(executing), last.pos));
    } else if (executed + 1 < static_cast<std::int64_t>(n)) {
      map.describe(static_cast<std::size_t>(executed + 1), p);  // the first line not known done
    } else {
      p.operation = "travel";
    }
    map.fill_time(done_s, detail::seconds_since(t_start), p);
    if (on_progress) on_progress(p);
  };
  // Returns true for an Idle report with every line sent answered before it.
  const auto on_status = [&](const Status& s) {
    last_heard = Clock::now();
    last = s;
    r.last_position_mm = s.pos;
    if (!polls.empty()) polls.pop_front();
    const bool idle = s.state == "Idle";
    if (idle) {
      mark(static_cast<std::int64_t>(answered) - 1);  // (b): every line answered before this report
      executing = in_flight.empty() && answered >= n ? static_cast<std::int64_t>(n) - 1 : -1;
      if (!in_flight.empty() && !idle_since) idle_since = Clock::now();
    } else {
      idle_since.reset();
      if (s.has_pos) {
        const std::int64_t m = match(s.pos);
        if (m >= 0) executing = m;
      }
    }
    report();
    return idle && in_flight.empty();
  };
  const auto take_answer = [&](const std::string& l) {
    const auto [line, bytes] = in_flight.front();
    in_flight.pop_front();
    used -= bytes;
    ++answered;
    if (l == "ok") ++oks;
    return line;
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
  // The gentle stop: feed hold, wait for Hold:0 (bounded), then the soft reset. Says what it did.
  const auto hold_then_reset = [&] {
    link.write("!");
    const auto until = Clock::now() + options_.stop_hold_timeout;
    auto next_query = Clock::now() + 20ms;  // a stop from Run takes a moment; ask after it
    bool stopped = false;
    while (!stopped && Clock::now() < until) {
      if (Clock::now() >= next_query) {
        link.write("?");
        next_query = Clock::now() + 50ms;
      }
      for (const std::string& l : link.read(10ms)) {
        Status s;
        if (link.parse_status(l, s)) {
          last = s;
          r.last_position_mm = s.pos;
          if (s.has_pos) match(s.pos);
          if (s.state == "Hold:0" || starts_with(s.state, "Alarm")) stopped = true;
        } else if ((l == "ok" || starts_with(l, "error:")) && !in_flight.empty()) {
          take_answer(l);
        } else if (starts_with(l, "ALARM:")) {
          stopped = true;  // it stopped by itself
        }
      }
    }
    soft_reset();
    if (stopped)
      return std::string("feed hold, stopped (") + last.state + "), then soft reset (beam off); the position is kept";
    return "feed hold, but Hold:0 did not come within " + seconds_text(options_.stop_hold_timeout) +
           " s: soft reset (beam off) anyway; the machine may be in Alarm";
  };
  const auto line_text = [&](std::int64_t i) {
    return i >= 0 && static_cast<std::size_t>(i) < n ? ": " + lines[static_cast<std::size_t>(i)] : std::string();
  };
  const auto finish = [&](StreamOutcome o) {
    r.outcome = o;
    r.lines_acked = oks;
    r.executed_through = std::min(executed, cap);
    if (o == StreamOutcome::done) r.executed_through = static_cast<std::int64_t>(n) - 1;
    if (polls_lost > 0)
      r.notes.push_back(std::to_string(polls_lost) + " status report(s) did not come (each `?` waited " +
                        seconds_text(options_.status_loss) + " s); progress followed the machine's oks");
    return r;
  };
  // This side failed (a progress handler could not write its state: disk full, no descriptors
  // left; memory): stop as for an abort, whatever else is broken, and say how far it got.
  const auto host_failure = [&](const std::string& what) {
    r.message = "the cut stopped because the computer running it failed: " + what;
    try {
      r.message += "; " + hold_then_reset();
      final_status();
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
        r.message = "aborted by the operator: " + hold_then_reset();
        final_status();
        if (starts_with(last.state, "Alarm"))
          r.message += "; the machine is in Alarm: check it, then `crdbrd home` or `crdbrd unlock`";
        return finish(StreamOutcome::aborted);
      }
      // Feed hold and resume.
      if (control.hold.load() && !hold_sent && !stopping) {
        link.write("!");
        hold_sent = true;
        idle_since.reset();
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
      // Status polling at most status_hz, through lost reports (a `?` older than status_loss no
      // longer counts as outstanding).
      while (!polls.empty() && now - polls.front() > options_.status_loss) {
        polls.pop_front();
        ++polls_lost;
      }
      if (now >= next_poll) {
        if (polls.size() < 2) {
          link.write("?");
          polls.push_back(now);
        }
        next_poll = now + period;
      }
      // Idle with lines unanswered: one cycle start, then a stall naming the line.
      if (idle_since && !hold_sent && !in_flight.empty() && now - *idle_since >= options_.idle_hang_timeout) {
        const std::int64_t line = static_cast<std::int64_t>(in_flight.front().first);
        if (!nudged) {
          link.write("~");
          nudged = true;
          idle_since = now;
        } else {
          r.error_line = line;
          cap = std::min(cap, line - 1);
          r.message = t_.describe() + ": the machine is Idle but has not answered line " + std::to_string(line + 1) +
                      line_text(line) + " for " + seconds_text(2 * options_.idle_hang_timeout) +
                      " s, not even after a cycle start (~): it has stalled (GRBL 1.1 can hang so at the end of "
                      "a program); soft reset (beam off, the unanswered lines dropped)";
          soft_reset();
          final_status();
          return finish(StreamOutcome::timeout);
        }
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
          idle_since.reset();
          if (in_flight.empty()) continue;  // not ours
          if (nudged) {
            const std::size_t k = in_flight.front().first;
            r.notes.push_back("the machine was Idle with line " + std::to_string(k + 1) + line_text(static_cast<std::int64_t>(k)) +
                              " unanswered for " + seconds_text(options_.idle_hang_timeout) +
                              " s; a cycle start (~) released it");
            nudged = false;
          }
          const std::size_t line = take_answer(l);
          if (l == "ok") {
            // (c): the oldest answered block line with enough answered after it has run.
            if (map.path_mm(line) >= 0.5) planned.push_back(line);
            const std::int64_t before = executed;
            while (planned.size() > blocks_bound) {
              mark(static_cast<std::int64_t>(planned.front()));
              planned.pop_front();
            }
            if (executed != before && Clock::now() - last_report >= period) report();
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
          r.message += "; the machine is in Alarm: check it, then `crdbrd home` or `crdbrd unlock` ($H / $X)";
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
                    seconds_text(options_.stall_timeout) + " s)";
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

}  // namespace crdbrd::device
