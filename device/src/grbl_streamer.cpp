// GRBL 1.1 (and grblHAL) over any Transport: the banner, `$I`/`$$`, the checks before a job, the
// operator's `$` commands (`$X`, `$H`) and framing. Streaming itself is in grbl_stream.cpp, the
// reply lines and their decoding in grbl_link.hpp and grbl_messages.cpp.
#include "crdbrd/device/grbl_streamer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "crdbrd/planner/error.hpp"
#include "grbl_link.hpp"
#include "streamer_common.hpp"

namespace crdbrd::device {

using namespace grbl;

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
                      "(or, if this machine is not a laser, give --force to run it anyway)");
}

void GrblStreamer::unlock() {
  const GrblAnswer a = command("$X", options_.reply_timeout);
  if (a.ok()) return;
  if (a.reply.empty()) throw Error(ExitCode::device_error, t_.describe() + ": no answer to $X");
  throw Error(ExitCode::machine_error, t_.describe() + ": $X: " + a.decoded);
}

GrblAnswer GrblStreamer::command(const std::string& line, std::chrono::milliseconds timeout) {
  Link link(t_, pending_);
  link.write(line + "\n");
  GrblAnswer a;
  const auto until = Clock::now() + timeout;
  while (Clock::now() < until)
    for (const std::string& l : link.read(20ms)) {
      if (l == "ok" || starts_with(l, "error:") || starts_with(l, "ALARM:")) {
        a.reply = l;
        a.decoded = l == "ok" ? l : decode(l);
        // After an ALARM GRBL may still answer the line: take that too when it comes at once.
        if (starts_with(l, "ALARM:"))
          for (const std::string& more : link.read(100ms))
            if (!more.empty() && more.front() != '<') a.messages.push_back(more);
        return a;
      }
      Status s;
      if (link.parse_status(l, s)) continue;
      a.messages.push_back(l);
    }
  return a;
}

std::string GrblStreamer::state() {
  Link link(t_, pending_);
  Status s;
  return link.status(options_.reply_timeout, s) ? s.state : std::string();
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
