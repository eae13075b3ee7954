#pragma once
// Private to crdbrd::device: GRBL's reply lines as the streamer reads them — the status report,
// the banner, the line reader over a Transport, the decoded error and alarm messages.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <string>
#include <vector>

#include "crdbrd/device/transport.hpp"
#include "crdbrd/planner/geometry.hpp"
#include "streamer_common.hpp"

namespace crdbrd::device::grbl {

using namespace std::chrono_literals;
using detail::Clock;
using Ms = std::chrono::milliseconds;

constexpr char kReset = 0x18;

inline bool starts_with(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }
inline bool is_banner(const std::string& l) { return starts_with(l, "Grbl") || starts_with(l, "GrblHAL"); }

/// A status report: `<State|MPos:x,y,z|...>` (or WPos with WCO).
struct Status {
  std::string state;
  Vec2 pos{};
  bool has_pos = false;
};

inline bool parse_xyz(const std::string& v, double out[3]) {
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

/// "error:22 (undefined feed rate: no feed rate set)", "ALARM:3 (reset while in motion: ...)".
std::string decode(const std::string& reply);

}  // namespace crdbrd::device::grbl
