#pragma once
// Shared by the simulator tests: the GRBL core driven by hand (bytes in, simulated time advanced,
// bytes out) and counting what came back.
#include <string>
#include <utility>

#include "crdbrd/sim/grbl_simulator.hpp"

namespace sim_test {

/// A simulator with its power-on banner already read (kept in `banner`).
struct Grbl {
  explicit Grbl(crdbrd::sim::GrblOptions o = {}) : sim(std::move(o)) { banner = sim.take_output(); }
  /// Sends bytes and returns what came back at once.
  std::string send(const std::string& bytes) {
    sim.receive(bytes);
    return sim.take_output();
  }
  /// Advances simulated time by `seconds` and returns what came back meanwhile.
  std::string run(double seconds) {
    sim.advance(seconds);
    return sim.take_output();
  }
  crdbrd::sim::GrblSimulator sim;
  std::string banner;
};

/// How often `what` occurs in `text` (overlapping occurrences counted).
inline int count(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t i = text.find(what); i != std::string::npos; i = text.find(what, i + 1)) ++n;
  return n;
}

}  // namespace sim_test
