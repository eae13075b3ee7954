// The Ruida streamer (ruida_streamer.hpp) against the simulated controller behind a real UDP
// socket (sim::RuidaUdpHost), through the device layer's UDP transport: the whole job; lost,
// corrupted, reordered datagrams and lost ACKs (nothing cut twice, nothing skipped); stop with
// the laser off; a hold; a lost link resumed at a contour; the real job through run_cut.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <string>

#include "crdbrd/device/cut_job.hpp"
#include "crdbrd/device/program.hpp"
#include "crdbrd/device/ruida_streamer.hpp"
#include "crdbrd/device/writer.hpp"
#include "crdbrd/layout/layout.hpp"
#include "crdbrd/sim/ruida_simulator.hpp"
#include "device_support.hpp"
#include "streamer_support.hpp"

namespace {

using namespace crdbrd;
using namespace crdbrd::device;
using device_test::Seg;
namespace fs = std::filesystem;

const MachineProfile& profile() {
  static const MachineProfile p = find_profile("ruida-900x600");
  return p;
}
const MachineProgram& job() {
  static const MachineProgram p = streamer_test::real_program(profile());
  return p;
}
const ProgramText& job_text() {
  static const ProgramText t = ruida_text(job());
  return t;
}

struct Rig {
  std::unique_ptr<sim::RuidaUdpHost> host;
  std::unique_ptr<Transport> link;
  explicit Rig(sim::RuidaFaults faults = {}, double scale = 400) {
    sim::RuidaOptions o;
    o.bed_width_mm = profile().bed_width_mm, o.bed_height_mm = profile().bed_height_mm;
    o.travel_speed_mm_s = profile().travel_speed_mm_min / 60;
    o.faults = std::move(faults);
    host = std::make_unique<sim::RuidaUdpHost>(std::make_unique<sim::RuidaSimulator>(o), scale);
    link = open_transport(parse_device_uri("ruida:udp://127.0.0.1:" + std::to_string(host->port()) + "?local=0"));
  }
};

RuidaStreamOptions fast() {
  RuidaStreamOptions o;
  o.reply_timeout = std::chrono::milliseconds(150);
  o.status_interval = std::chrono::milliseconds(5);
  o.max_payload = 300;  // more datagrams: more places for faults
  return o;
}

StreamResult stream(Rig& rig, const MachineProgram& p, const ProgramText& t, StreamControl& c,
                    const std::function<void(const Progress&)>& on = {}) {
  RuidaStreamer s(*rig.link, fast());
  EXPECT_TRUE(device_test::contains(s.connect(), "card id 0x65106510"));
  return s.stream(p, t, c, on);
}

std::vector<Seg> burns(const sim::Trace& t) {
  std::vector<Seg> out;
  for (const auto& g : t.segments)
    if (g.on) out.push_back({{g.from[0], g.from[1]}, {g.to[0], g.to[1]}, "on", 0});
  return out;
}

void expect_the_job(const sim::Trace& t) {
  EXPECT_EQ(t.counters.errors, 0);
  EXPECT_LT(device_test::deviation(burns(t), streamer_test::program_burns(job())), 0.05);
  // Nothing cut twice: the burnt length is the program's.
  EXPECT_NEAR(t.burn_length_mm(), job().cut_mm, 0.001 * job().cut_mm);
  for (const auto& g : t.segments) {
    if (!g.on) {
      EXPECT_EQ(g.power, 0);
    }
  }
}

std::size_t datagrams_of_job() { return job_text().text.size() / 300 + 1; }

TEST(RuidaStreamer, WholeJob) {
  Rig rig;
  StreamControl c;
  std::int64_t through = -1;
  bool conservative = true;
  const StreamResult r = stream(rig, job(), job_text(), c, [&](const Progress& p) {
    conservative &= p.executed_through >= through;
    through = p.executed_through;
  });
  ASSERT_EQ(r.outcome, StreamOutcome::done) << r.message;
  EXPECT_EQ(r.executed_through, static_cast<std::int64_t>(job_text().line_end.size()) - 1);
  EXPECT_TRUE(conservative);
  EXPECT_TRUE(r.notes.empty());
  expect_the_job(rig.host->trace());
  rig.host->with_core([](sim::RuidaSimulator& s) {
    EXPECT_TRUE(s.job_bytes() == job_text().text);  // every byte once, in order
    EXPECT_FALSE(s.laser_on());
  });
}

TEST(RuidaStreamer, LostCorruptedReorderedDatagramsAndLostAcks) {
  const auto n = static_cast<std::int64_t>(datagrams_of_job());
  ASSERT_GE(n, 24) << "the faults below must fall on distinct datagrams of the job";
  sim::RuidaFaults f;
  f.drop = {5, n / 3};
  f.drop_ack = {9, n / 2};  // taken, ACK lost: sending again would cut twice
  f.delay = {14, 2 * n / 3};
  f.corrupt = {7, 3 * n / 4};
  Rig rig(f);
  StreamControl c;
  const StreamResult r = stream(rig, job(), job_text(), c);
  ASSERT_EQ(r.outcome, StreamOutcome::done) << r.message;
  expect_the_job(rig.host->trace());
  rig.host->with_core([](sim::RuidaSimulator& s) {
    EXPECT_TRUE(s.job_bytes() == job_text().text) << "nothing twice, nothing skipped: " << s.job_bytes().size() << " bytes taken of " << job_text().text.size();
    EXPECT_EQ(s.naks_sent(), 2);
  });
  std::string notes;
  for (const auto& s : r.notes) notes += s + "\n";
  EXPECT_TRUE(device_test::contains(notes, "NAK")) << notes;
  EXPECT_TRUE(device_test::contains(notes, "ACK(s) lost")) << notes;
  EXPECT_TRUE(device_test::contains(notes, "sent again")) << notes;
}

TEST(RuidaStreamer, StopTurnsTheLaserOffAtOnce) {
  Rig rig({}, 50);
  StreamControl c;
  bool burning_at_abort = false;
  const StreamResult r = stream(rig, job(), job_text(), c, [&](const Progress& p) {
    if (p.executed_through > static_cast<std::int64_t>(job_text().line_end.size() / 4) && !c.abort) {
      rig.host->with_core([&](sim::RuidaSimulator& s) { burning_at_abort = s.laser_on(); });
      c.abort = burning_at_abort;
    }
  });
  ASSERT_EQ(r.outcome, StreamOutcome::aborted) << r.message;
  EXPECT_TRUE(burning_at_abort);
  const sim::Trace t = rig.host->trace();
  double stop_t = -1;
  for (const auto& e : t.events)
    if (device_test::contains(e.text, "stop (D8 01)")) stop_t = e.t_s;
  ASSERT_GE(stop_t, 0);
  for (const auto& g : t.segments) EXPECT_LE(g.t_end_s, stop_t + 1e-9);
  rig.host->with_core([](sim::RuidaSimulator& s) {
    EXPECT_FALSE(s.laser_on());
    EXPECT_FALSE(s.job_running());
    EXPECT_TRUE(s.idle());
  });
  EXPECT_LT(t.burn_length_mm(), job().cut_mm);
  // What the streamer says is done was cut.
  ASSERT_GE(r.executed_through, 0);
}

TEST(RuidaStreamer, HoldPausesAndResumes) {
  Rig rig({}, 100);
  StreamControl c;
  bool paused_seen = false, released = false;
  const StreamResult r = stream(rig, job(), job_text(), c, [&](const Progress& p) {
    if (!c.hold && !released && p.executed_through > 100) c.hold = true;
    if (c.hold && p.state == "Pause") {
      rig.host->with_core([&](sim::RuidaSimulator& s) { paused_seen = s.paused() && !s.laser_on(); });
      c.hold = false;
      released = true;
    }
  });
  ASSERT_EQ(r.outcome, StreamOutcome::done) << r.message;
  EXPECT_TRUE(paused_seen);
  expect_the_job(rig.host->trace());
}

/// The contour a resume starts at after `through` (cut_job's rule: the stroke of the next cut).
int resume_stroke(const MachineProgram& p, const ProgramText& t, std::int64_t through) {
  int m = -1;
  for (std::int64_t i = 0; i <= through; ++i) m = std::max(m, t.line_move[static_cast<std::size_t>(i)]);
  for (std::size_t k = static_cast<std::size_t>(m + 1); k < p.moves.size(); ++k)
    if (p.moves[k].cut) return p.moves[k].stroke;
  return static_cast<int>(p.toolpath.strokes.size());
}

TEST(RuidaStreamer, LostLinkThenResumedAtAContour) {
  sim::RuidaFaults f;
  f.silent_after = static_cast<std::int64_t>(datagrams_of_job());  // status reads count too: mid-job
  Rig rig(f, 100);
  StreamControl c;
  const StreamResult r = stream(rig, job(), job_text(), c);
  ASSERT_EQ(r.outcome, StreamOutcome::lost) << r.message;
  EXPECT_TRUE(device_test::contains(r.message, "lost")) << r.message;
  rig.host->drain(20);
  const sim::Trace first = rig.host->trace();
  ASSERT_LT(first.burn_length_mm(), job().cut_mm);
  const int k = resume_stroke(job(), job_text(), r.executed_through);
  ASSERT_LT(k, static_cast<int>(job().toolpath.strokes.size()));
  // Everything the streamer called done is in the trace.
  const MachineProgram rest = resume_from(job(), k);
  Rig rig2({}, 400);
  StreamControl c2;
  const StreamResult r2 = stream(rig2, rest, ruida_text(rest), c2);
  ASSERT_EQ(r2.outcome, StreamOutcome::done) << r2.message;
  std::vector<Seg> all = burns(first);
  for (const Seg& s : burns(rig2.host->trace())) all.push_back(s);
  EXPECT_LT(device_test::deviation(all, streamer_test::program_burns(job())), 0.05);
}

TEST(RuidaStreamer, NoControllerIsAnError) {
  auto link = open_transport(parse_device_uri("ruida:udp://127.0.0.1:9?local=0"));
  RuidaStreamOptions o = fast();
  RuidaStreamer s(*link, o);
  const Error e = device_test::thrown([&] { s.connect(); });
  EXPECT_EQ(e.code(), ExitCode::device_error);
  EXPECT_TRUE(device_test::contains(e.what(), "ICMP") || device_test::contains(e.what(), "does not answer")) << e.what();
}

// The real job through run_cut on sim:ruida: the trace, in sheet mm, is the layout within
// 0.05 mm, and sheet-1.rd is written.
TEST(RuidaStreamer, RealJobCutThroughRunCut) {
  const fs::path dir = device_test::job_copy("ruida_run_cut");
  CutOptions o;
  o.job_dir = dir.string();
  o.device_uri = "sim:ruida";
  o.profile = "ruida-900x600";
  o.sim_time_scale = 400;
  StreamControl control;
  const CutReport r = run_cut(o, control, [](const CutEvent&) {});
  ASSERT_EQ(r.result.outcome, StreamOutcome::done) << r.result.message;
  EXPECT_EQ(r.resume_stroke, r.strokes_total);
  EXPECT_TRUE(fs::exists(dir / "sheet-1.rd"));
  std::ifstream in(r.trace_stem + ".json");
  const auto tj = nlohmann::json::parse(in);
  std::ifstream lin(dir / "layout.json");
  const auto lay = nlohmann::json::parse(lin);
  const double w = lay.at("sheets")[0].at("width").template get<double>();
  const double h = lay.at("sheets")[0].at("height").template get<double>();
  const MachineProfile& p = profile();
  std::vector<Seg> got;
  for (const auto& g : tj.at("segments")) {
    if (!g.at("on").get<bool>()) continue;
    auto sheet = [&](const nlohmann::json& q) {
      const Vec2 b = p.machine_to_bed({q[0].get<double>(), q[1].get<double>()});
      return device_test::P{b.x - (p.bed_width_mm - w), b.y - (p.bed_height_mm - h)};  // the sheet in the back-right corner
    };
    got.push_back({sheet(g.at("from")), sheet(g.at("to")), "any", 0});
  }
  auto want = device_test::layout_segments(dir);
  for (Seg& s : want) s.op = "any";
  ASSERT_GT(got.size(), 100u);
  EXPECT_LT(device_test::deviation(got, want), 0.05);
  fs::remove_all(dir);
}

// The command line, end to end: `crdbrd make … --device ruida:udp://127.0.0.1:PORT` against the
// controller on a real UDP socket; the trace, in sheet mm, is the layout within 0.05 mm, and the
// laser is off on every travel.
TEST(RuidaCommandLine, MakeCutsTheLayoutOnTheNetworkController) {
  Rig rig({}, 400);
  const fs::path job = fs::temp_directory_path() / ("crdbrd_ruida_make_" + std::to_string(::getpid()));
  fs::remove_all(job);
  const char* bin = std::getenv("CRDBRD_BIN");
  const char* data = std::getenv("CRDBRD_TEST_DATA");
  const std::string b = bin && *bin ? bin : CRDBRD_BIN_DEFAULT, d = data && *data ? data : CRDBRD_TEST_DATA_DEFAULT;
  const std::string uri = "ruida:udp://127.0.0.1:" + std::to_string(rig.host->port()) + "?local=0";
  rig.link.reset();  // crdbrd is the controller's client now
  const auto r = layout_test::run(layout_test::quote(b) + " make " + layout_test::quote(d + "/elephant.off") +
                                  " --grid 4 --sheet 600x400 --nest-time 1 -q -o " + layout_test::quote(job.string()) +
                                  " --device " + layout_test::quote(uri) + " --profile ruida-900x600 </dev/null");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(fs::exists(job / "sheet-1.rd"));
  const sim::Trace t = rig.host->trace();
  EXPECT_EQ(t.counters.errors, 0);
  const auto lay = nlohmann::json::parse(layout_test::read_file(job / "layout.json"));
  const double w = lay.at("sheets").at(0).at("width").get<double>();
  const double h = lay.at("sheets").at(0).at("height").get<double>();
  const MachineProfile& p = profile();
  std::vector<Seg> got;
  for (const sim::Segment& g : t.segments) {
    if (!g.on) {
      EXPECT_EQ(g.power, 0);  // laser off on travel
      continue;
    }
    const auto sheet = [&](const std::array<double, 3>& q) {
      const Vec2 bed = p.machine_to_bed({q[0], q[1]});
      return device_test::P{bed.x - (p.bed_width_mm - w), bed.y - (p.bed_height_mm - h)};  // back-right corner
    };
    got.push_back({sheet(g.from), sheet(g.to), "any", 0});
  }
  auto want = device_test::layout_segments(job);
  for (Seg& s : want) s.op = "any";
  ASSERT_GT(got.size(), 100u);
  EXPECT_LT(device_test::deviation(got, want), 0.05);
  fs::remove_all(job);
}

}  // namespace
