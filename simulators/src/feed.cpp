// The ideal in-process host: the dry run of a whole program on a simulator core.
#include "crdbrd/sim/feed.hpp"

#include <deque>
#include <sstream>

namespace crdbrd::sim {

namespace {

FeedResult feed_grbl(MachineCore& core, const std::string& program, const FeedOptions& o) {
  FeedResult r;
  const double t0 = core.now();
  std::vector<std::string> lines;
  std::istringstream in(program);
  for (std::string l; std::getline(in, l);) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    lines.push_back(l + "\n");
  }
  core.take_output();  // the banner
  std::deque<std::pair<std::size_t, std::size_t>> in_flight;  // (line index, bytes)
  std::size_t next = 0, used = 0;
  const std::size_t budget = static_cast<std::size_t>(std::max(2, o.rx_buffer_bytes - 1));
  std::string pending;
  double quiet_since = core.now();
  while (true) {
    while (next < lines.size() && used + lines[next].size() <= budget) {
      core.receive(lines[next]);
      used += lines[next].size();
      in_flight.emplace_back(next, lines[next].size());
      ++next, ++r.lines_sent;
    }
    core.advance(o.step_s);
    pending += core.take_output();
    bool answered = false;
    for (std::size_t nl; (nl = pending.find('\n')) != std::string::npos;) {
      std::string reply = pending.substr(0, nl);
      pending.erase(0, nl + 1);
      if (!reply.empty() && reply.back() == '\r') reply.pop_back();
      if (reply == "ok" || reply.rfind("error:", 0) == 0) {
        answered = true;
        const std::size_t line = in_flight.empty() ? 0 : in_flight.front().first + 1;
        if (reply == "ok") ++r.oks;
        else r.errors.push_back("line " + std::to_string(line) + ": " + reply + " (" +
                                (line > 0 ? lines[line - 1].substr(0, lines[line - 1].size() - 1) : "") + ")");
        if (!in_flight.empty()) used -= in_flight.front().second, in_flight.pop_front();
      } else if (reply.rfind("ALARM:", 0) == 0) {
        const std::size_t line = in_flight.empty() ? 0 : in_flight.front().first + 1;
        r.errors.push_back("line " + std::to_string(line) + ": " + reply);
        r.alarm = true;
      }
    }
    if (r.alarm) break;
    if (answered || !core.idle()) quiet_since = core.now();
    if (next == lines.size() && in_flight.empty() && core.idle()) break;
    // Lines in flight, nothing moving, no answer for a minute of machine time: stalled.
    if (core.now() - quiet_since > 60 || core.now() - t0 > o.max_seconds) {
      r.stalled = true;
      break;
    }
  }
  r.seconds = core.now() - t0;
  return r;
}

FeedResult feed_hpgl(MachineCore& core, const std::string& program, const FeedOptions& o) {
  FeedResult r;
  const double t0 = core.now();
  bool paused = false;
  std::size_t at = 0;
  double quiet_since = core.now();
  while (true) {
    // Small chunks, each followed by a look at the answer: XOFF stops the sender at once.
    while (!paused && at < program.size()) {
      const std::size_t n = std::min<std::size_t>(16, program.size() - at);
      core.receive(std::string_view(program).substr(at, n));
      at += n, r.lines_sent += static_cast<std::int64_t>(n);
      for (char c : core.take_output()) {
        if (c == 0x13) paused = true;
        if (c == 0x11) paused = false;
      }
    }
    core.advance(o.step_s);
    for (char c : core.take_output()) {
      if (c == 0x13) paused = true;
      if (c == 0x11) paused = false;
    }
    if (!core.idle() || !paused) quiet_since = core.now();
    if (at == program.size() && core.idle()) break;
    if (core.now() - quiet_since > 60 || core.now() - t0 > o.max_seconds) {
      r.stalled = true;
      break;
    }
  }
  r.seconds = core.now() - t0;
  return r;
}

}  // namespace

FeedResult feed_program(MachineCore& core, const std::string& program, const FeedOptions& options) {
  return options.protocol == FeedOptions::Protocol::grbl ? feed_grbl(core, program, options)
                                                         : feed_hpgl(core, program, options);
}

}  // namespace crdbrd::sim
