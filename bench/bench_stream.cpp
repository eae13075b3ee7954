// Streaming efficiency on a baud-limited link: the GRBL simulator behind a pseudo-terminal at
// 115200 baud, fed by crdbrd's GRBL streamer over the real serial transport. A job of many short
// segments (1 mm at 3000 mm/min, a zig-zag); character counting vs send-response:
//  - machine-paced (time scale 1): the time the machine starves for data (gaps between moves);
//  - link-paced (time scale 40: the machine could take lines faster than the link carries them):
//    bytes per second delivered vs the link's rate (11520 B/s at 115200 baud, 10 bits a byte).
//   crdbrd_bench_stream [--segments N] [--link-only]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "crdbrd/device/grbl_streamer.hpp"
#include "crdbrd/device/program.hpp"
#include "crdbrd/device/transport.hpp"
#include "crdbrd/device/writer.hpp"
#include "crdbrd/sim/grbl_simulator.hpp"
#include "crdbrd/sim/host.hpp"

using namespace crdbrd;
using namespace crdbrd::device;

namespace {

MachineProgram zigzag(int segments) {
  MachineProgram p;
  p.profile = find_profile("grbl-diode-400");
  for (auto& op : p.profile.operations) op.speed_mm_min = 3000, op.passes = 1;
  p.moves.push_back({false, {10, 10}, layout::Operation::cut_outer, -1});
  double x = 10, y = 10, dir = 1;
  for (int i = 0; i < segments; ++i) {
    // 1 mm moves turning 60 degrees left and right: every move a new line. At the bed's edge the
    // zig-zag turns back (a 1 mm step up), so every move is 1 mm long.
    if ((dir > 0 && x > 390) || (dir < 0 && x < 10)) {
      dir = -dir;
      y += 1;
    } else {
      const double a = (i % 2 ? 30.0 : -30.0) * 3.14159265358979 / 180;
      x += dir * std::cos(a), y += std::sin(a);
    }
    p.moves.push_back({true, {x, y}, layout::Operation::cut_outer, 0});
  }
  p.moves.push_back({false, {0, 0}, layout::Operation::cut_outer, -1});
  p.estimated_s = estimate_seconds(p);
  return p;
}

void run(const char* label, const MachineProgram& prog, bool counting, double time_scale) {
  sim::GrblOptions go;
  sim::HostOptions ho;
  ho.baud = 115200;
  ho.time_scale = time_scale;
  sim::Host host(std::make_unique<sim::GrblSimulator>(go), ho);
  host.start();
  auto t = open_transport(parse_device_uri("grbl:serial:" + host.device_path() + "?baud=115200"));
  GrblStreamOptions so;
  so.character_counting = counting;
  GrblStreamer grbl(*t, so);
  grbl.connect();
  const ProgramText text = gcode_text(prog);
  StreamControl control;
  const auto t0 = std::chrono::steady_clock::now();
  const StreamResult r = grbl.stream(prog, text, control);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  host.wait_idle(std::chrono::seconds(30));
  const sim::Trace trace = host.trace();
  host.stop();
  // Starvation: simulated time between the end of one move and the start of the next.
  double gaps = 0, motion = 0;
  for (std::size_t i = 1; i < trace.segments.size(); ++i) {
    gaps += std::max(0.0, trace.segments[i].t_start_s - trace.segments[i - 1].t_end_s);
    motion += trace.segments[i].t_end_s - trace.segments[i].t_start_s;
  }
  // Delivery: the program's bytes over the real time from the first move's start to the last
  // move's start (each move starts once its line is in: the link's pace when the link is the
  // limit). The wall time also holds the wait for the machine to report Idle at the end.
  const double bytes = static_cast<double>(text.text.size());
  const double span_s = trace.segments.size() > 1
                            ? (trace.segments.back().t_start_s - trace.segments.front().t_start_s) / time_scale
                            : wall;
  std::printf("%-34s %-8s %6.2f s wall, delivered %6.0f B/s over %5.2f s (%5.1f %% of 11520); starved %7.3f s of %6.1f s "
              "machine time\n",
              label, stream_outcome_name(r.outcome), wall, bytes / span_s, span_s, 100 * bytes / span_s / 11520, gaps,
              motion);
}

}  // namespace

int main(int argc, char** argv) {
  int segments = 1500;
  bool link_only = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--segments") && i + 1 < argc) segments = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--link-only")) link_only = true;
  }
  const MachineProgram prog = zigzag(segments);
  std::printf("%d segments of 1 mm at 3000 mm/min, %zu bytes of G-code, link 115200 baud\n", segments,
              gcode_text(prog).text.size());
  if (!link_only) {
    run("machine-paced, character counting", prog, true, 1);
    run("machine-paced, send-response", prog, false, 1);
  }
  run("link-paced x40, character counting", prog, true, 40);
  run("link-paced x40, send-response", prog, false, 40);
  return 0;
}
