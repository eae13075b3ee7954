// Transports against the simulators over real pseudo-terminals and TCP sockets: banner, round
// trips, a baud-limited line, XON/XOFF held by the kernel, timeouts, a lost link, open errors,
// sim:grbl / sim:hpgl through open_transport, and list_devices. Timing bounds are loose: the
// machine running the tests may be loaded.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "crdbrd/device/profile.hpp"
#include "crdbrd/device/transport.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/sim/grbl_simulator.hpp"
#include "crdbrd/sim/host.hpp"
#include "crdbrd/sim/hpgl_simulator.hpp"
#include "device_support.hpp"

namespace {

using crdbrd::Error;
using crdbrd::ExitCode;
using namespace crdbrd::device;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
namespace sim = crdbrd::sim;
namespace fs = std::filesystem;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::unique_ptr<sim::Host> grbl_host(sim::HostOptions o = {}) {
  auto h = std::make_unique<sim::Host>(std::make_unique<sim::GrblSimulator>(), o);
  h->start();
  return h;
}

std::unique_ptr<sim::Host> hpgl_host(sim::HostOptions o = {}, sim::HpglOptions ho = {}) {
  auto h = std::make_unique<sim::Host>(std::make_unique<sim::HpglSimulator>(ho), o);
  h->start();
  return h;
}

/// Reads until `needle` has arrived (returns everything read) or `limit` passes (returns what came).
std::string read_until(Transport& t, const std::string& needle, std::chrono::milliseconds limit = 5000ms) {
  std::string got;
  const auto deadline = Clock::now() + limit;
  while (got.find(needle) == std::string::npos && Clock::now() < deadline) got += t.read(100ms);
  return got;
}

void wait_connected(sim::Host& h) {
  const auto deadline = Clock::now() + 3s;
  while (!h.connected() && Clock::now() < deadline) std::this_thread::sleep_for(2ms);
}

using device_test::contains;
using device_test::thrown;

// ---- serial over a pty ---------------------------------------------------------------------------

TEST(SerialPty, BannerAndRoundTrip) {
  auto host = grbl_host();
  auto t = open_transport(parse_device_uri("grbl:serial:" + host->device_path()));
  EXPECT_TRUE(contains(t->describe(), "serial " + host->device_path() + " 115200 8N1 flow none")) << t->describe();
  EXPECT_TRUE(contains(read_until(*t, "Grbl 1.1h"), "Grbl 1.1h"));
  t->write("$I\n", 2000ms);
  const std::string reply = read_until(*t, "ok\r\n");
  EXPECT_TRUE(contains(reply, "[VER:1.1h")) << reply;
  EXPECT_TRUE(contains(reply, "ok")) << reply;
  t->set_dtr(false);  // a pty has no modem lines: no error
  t->set_dtr(true);
  t->close();
  t->close();  // idempotent
  EXPECT_EQ(thrown([&] { t->read(10ms); }).code(), ExitCode::device_error);
}

TEST(SerialPty, LineSettingsAndDiscardInput) {
  auto host = grbl_host();
  // A non-standard rate (termios2), hardware flow and DTR low: a pty takes them all.
  auto t = open_transport(parse_device_uri("grbl:serial:" + host->device_path() + "?baud=250000&flow=rtscts&dtr=off"));
  EXPECT_TRUE(contains(t->describe(), "250000 8N1 flow rtscts")) << t->describe();
  ASSERT_TRUE(contains(read_until(*t, "Grbl 1.1h"), "Grbl 1.1h"));
  t->write("$I\n", 2000ms);
  ASSERT_TRUE(host->wait_idle(5000ms));
  std::this_thread::sleep_for(50ms);
  t->discard_input();
  EXPECT_EQ(t->read(100ms), "");
  t->write("$I\n", 2000ms);
  EXPECT_TRUE(contains(read_until(*t, "ok\r\n"), "[VER:1.1h"));
}

TEST(SerialPty, BaudLimitedLine) {
  sim::HostOptions o;
  o.baud = 9600;  // 960 bytes/s each way
  auto host = grbl_host(o);
  auto t = open_transport(parse_device_uri("grbl:serial:" + host->device_path() + "?baud=9600"));
  ASSERT_TRUE(contains(read_until(*t, "Grbl 1.1h"), "Grbl 1.1h"));
  const auto t0 = Clock::now();
  t->write("$$\n", 2000ms);
  const std::string reply = read_until(*t, "ok\r\n", 10000ms);
  const double took = seconds_since(t0);
  ASSERT_TRUE(contains(reply, "$130=")) << reply;
  // The settings are some 400 bytes: at 960 bytes/s they cannot come in much less than 0.4 s.
  EXPECT_GT(took, reply.size() / 960.0 * 0.5) << reply.size() << " bytes in " << took << " s";
}

TEST(SerialPty, XonXoffHoldsTheSenderNoByteLost) {
  // A plotter slower than its line: its buffer fills, it sends XOFF at 256 bytes (256 bytes
  // before it is full), the kernel (IXON) holds our writes until XON. Without flow control
  // bytes would be lost (the next test).
  sim::HostOptions o;
  o.baud = 19200;
  o.time_scale = 50;  // a 100 mm move at 20 cm/s: 10 ms real
  sim::HpglOptions plotter;
  plotter.buffer_bytes = 512;
  plotter.high_water = 256;
  plotter.low_water = 128;
  auto host = hpgl_host(o, plotter);
  auto t = open_transport(parse_device_uri("hpgl:serial:" + host->device_path() + "?baud=19200"));
  EXPECT_TRUE(contains(t->describe(), "flow xonxoff")) << t->describe();
  wait_connected(*host);
  std::string program = "IN;SP1;";
  const int moves = 240;
  for (int i = 0; i < moves; ++i) program += i % 2 ? "PD0,0;" : "PD4000,0;";  // 100 mm each way
  const auto t0 = Clock::now();
  t->write(program, 60000ms);
  const double took = seconds_since(t0);
  ASSERT_TRUE(host->wait_idle(30000ms));
  const sim::Trace trace = host->trace();
  EXPECT_EQ(trace.counters.overrun_bytes, 0);
  EXPECT_EQ(trace.counters.bytes_received, static_cast<std::int64_t>(program.size()));
  EXPECT_EQ(trace.counters.lines, moves + 2);
  EXPECT_GE(trace.counters.xoff_sent, 1);
  EXPECT_GE(trace.counters.xon_sent, 1);
  EXPECT_EQ(trace.counters.errors, 0);
  // Held: the write could not finish before the plotter had worked off most of its moves.
  EXPECT_GT(took, 0.5) << took;
  EXPECT_TRUE(t->read(50ms).find_first_of("\x11\x13") == std::string::npos);  // XON/XOFF never reach us
}

TEST(SerialPty, WithoutFlowControlThePlotterLosesBytes) {
  // The control for the test above: the same plotter, flow none.
  // (Twice the baud rate and more moves, so that the loss is certain even on a loaded machine.)
  sim::HostOptions o;
  o.baud = 38400;
  o.time_scale = 50;
  auto host = hpgl_host(o);
  auto t = open_transport(parse_device_uri("hpgl:serial:" + host->device_path() + "?baud=38400&flow=none"));
  wait_connected(*host);
  std::string program = "IN;SP1;";
  for (int i = 0; i < 600; ++i) program += i % 2 ? "PD0,0;" : "PD4000,0;";
  t->write(program, 60000ms);
  // Bytes are lost as they arrive: no need to wait for the plotter to finish.
  const auto deadline = Clock::now() + 10s;
  while (host->trace().counters.bytes_received < static_cast<std::int64_t>(program.size()) && Clock::now() < deadline)
    std::this_thread::sleep_for(20ms);
  EXPECT_GT(host->trace().counters.overrun_bytes, 0);
}

TEST(SerialPty, ReadTimeoutReturnsEmpty) {
  auto host = hpgl_host();  // a plotter says nothing unasked
  auto t = open_transport(parse_device_uri("hpgl:serial:" + host->device_path()));
  const auto t0 = Clock::now();
  EXPECT_EQ(t->read(200ms), "");
  const double took = seconds_since(t0);
  EXPECT_GE(took, 0.15);
  EXPECT_LT(took, 5.0);
  EXPECT_EQ(t->read(0ms), "");
  // Asked, it answers: ESC . B is the free buffer space.
  t->write("\x1b.B", 1000ms);
  EXPECT_TRUE(contains(read_until(*t, "\r"), "1024")) << "ESC . B";
}

TEST(SerialPty, DroppedLinkIsADeviceErrorPromptly) {
  sim::HostOptions o;
  o.faults.drop_after_bytes = 8;  // the master closes: the device is gone
  auto host = grbl_host(o);
  auto t = open_transport(parse_device_uri("grbl:serial:" + host->device_path()));
  ASSERT_TRUE(contains(read_until(*t, "Grbl 1.1h"), "Grbl 1.1h"));
  const auto t0 = Clock::now();
  const Error e = thrown([&] {
    t->write("$I\n$I\n$I\n$I\n", 2000ms);
    for (int i = 0; i < 200; ++i) t->read(100ms);  // 20 s: the loose bound is checked below
  });
  EXPECT_EQ(e.code(), ExitCode::device_error);
  EXPECT_TRUE(contains(e.what(), "lost")) << e.what();
  EXPECT_TRUE(contains(e.what(), host->device_path())) << e.what();
  EXPECT_LT(seconds_since(t0), 5.0);
  // And it stays lost.
  EXPECT_EQ(thrown([&] { t->write("?", 500ms); }).code(), ExitCode::device_error);
}

TEST(Serial, OpenErrorsSayWhatAndTheFix) {
  const Error missing = thrown([] { open_transport(parse_device_uri("grbl:serial:/dev/ttyNOPE0")); });
  EXPECT_EQ(missing.code(), ExitCode::device_error);
  EXPECT_TRUE(contains(missing.what(), "/dev/ttyNOPE0")) << missing.what();
  EXPECT_TRUE(contains(missing.what(), "no such device")) << missing.what();
  EXPECT_TRUE(contains(missing.what(), "crdbrd devices")) << missing.what();

  const fs::path file = fs::temp_directory_path() / ("crdbrd-not-a-tty-" + std::to_string(::getpid()));
  std::ofstream(file) << "x";
  const Error not_tty = thrown([&] { open_transport(parse_device_uri("grbl:serial:" + file.string())); });
  fs::remove(file);
  EXPECT_EQ(not_tty.code(), ExitCode::device_error);
  EXPECT_TRUE(contains(not_tty.what(), "not a serial port")) << not_tty.what();

  auto host = grbl_host();
  auto first = open_transport(parse_device_uri("grbl:serial:" + host->device_path()));
  const Error busy = thrown([&] { open_transport(parse_device_uri("grbl:serial:" + host->device_path())); });
  EXPECT_EQ(busy.code(), ExitCode::device_error);
  EXPECT_TRUE(contains(busy.what(), "busy")) << busy.what();
}

// ---- TCP ------------------------------------------------------------------------------------------

sim::HostOptions tcp_options() {
  sim::HostOptions o;
  o.endpoint = sim::EndpointKind::tcp;
  return o;
}

std::string tcp_uri(const sim::Host& h) { return "grbl:tcp://127.0.0.1:" + std::to_string(h.tcp_port()); }

TEST(Tcp, BannerAndRoundTrip) {
  auto host = grbl_host(tcp_options());
  auto t = open_transport(parse_device_uri(tcp_uri(*host)));
  EXPECT_EQ(t->describe(), "tcp 127.0.0.1:" + std::to_string(host->tcp_port()));
  EXPECT_TRUE(contains(read_until(*t, "Grbl 1.1h"), "Grbl 1.1h"));
  t->write("$I\n", 2000ms);
  EXPECT_TRUE(contains(read_until(*t, "ok\r\n"), "[VER:1.1h"));
  EXPECT_EQ(t->read(100ms), "");
}

TEST(Tcp, ConnectRefused) {
  int port = 0;
  {
    auto host = grbl_host(tcp_options());
    port = host->tcp_port();
  }  // stopped: nothing listens there now
  const Error e = thrown([&] { open_transport(parse_device_uri("grbl:tcp://127.0.0.1:" + std::to_string(port))); });
  EXPECT_EQ(e.code(), ExitCode::device_error);
  EXPECT_TRUE(contains(e.what(), "refused")) << e.what();
  EXPECT_TRUE(contains(e.what(), std::to_string(port))) << e.what();
}

TEST(Tcp, UnknownHost) {
  OpenOptions oo;
  oo.connect_timeout = 3000ms;
  const Error e = thrown([&] { open_transport(parse_device_uri("grbl:tcp://no-such-host.invalid:23"), oo); });
  EXPECT_EQ(e.code(), ExitCode::device_error);
  EXPECT_TRUE(contains(e.what(), "no-such-host.invalid")) << e.what();
}

TEST(Tcp, PeerCloseIsADeviceError) {
  sim::HostOptions o = tcp_options();
  o.faults.drop_after_bytes = 4;
  auto host = grbl_host(o);
  auto t = open_transport(parse_device_uri(tcp_uri(*host)));
  ASSERT_TRUE(contains(read_until(*t, "Grbl 1.1h"), "Grbl 1.1h"));
  const auto t0 = Clock::now();
  const Error e = thrown([&] {
    t->write("$I\n$I\n", 2000ms);
    for (int i = 0; i < 200; ++i) t->read(100ms);
  });
  EXPECT_EQ(e.code(), ExitCode::device_error);
  EXPECT_TRUE(contains(e.what(), "lost")) << e.what();
  EXPECT_LT(seconds_since(t0), 5.0);
}

TEST(Tcp, StalledPeerReadsTimeOutWritesTimeOut) {
  sim::HostOptions o = tcp_options();
  o.faults.stall_at_line = 1;  // stops reading and answering for good
  auto host = grbl_host(o);
  auto t = open_transport(parse_device_uri(tcp_uri(*host)));
  ASSERT_TRUE(contains(read_until(*t, "Grbl 1.1h"), "Grbl 1.1h"));
  t->write("$I\n", 2000ms);
  std::this_thread::sleep_for(100ms);
  (void)t->read(50ms);  // whatever was under way
  const auto r0 = Clock::now();
  EXPECT_EQ(t->read(300ms), "");
  EXPECT_GE(seconds_since(r0), 0.25);
  // The kernel's buffers fill (a few hundred KB), then a write cannot finish in its time.
  const std::string chunk(64 << 10, '(');
  const auto t0 = Clock::now();
  const Error e = thrown([&] {
    for (int i = 0; i < 1024; ++i) t->write(chunk, 300ms);  // 64 MB would be far more than enough
  });
  EXPECT_EQ(e.code(), ExitCode::device_error);
  EXPECT_TRUE(contains(e.what(), "timed out")) << e.what();
  EXPECT_LT(seconds_since(t0), 10.0);
}

// ---- sim: through open_transport -------------------------------------------------------------------

TEST(SimTransport, GrblBannerInfoSettingsAndTrace) {
  const MachineProfile profile = find_profile("grbl-diode-400");
  OpenOptions oo;
  oo.profile = &profile;
  oo.sim_time_scale = 100;
  auto t = open_transport(parse_device_uri("sim:grbl"), oo);
  EXPECT_TRUE(contains(t->describe(), "simulated GRBL laser")) << t->describe();
  EXPECT_TRUE(contains(t->describe(), "serial /dev/pts/")) << t->describe();
  EXPECT_TRUE(contains(read_until(*t, "Grbl 1.1h"), "Grbl 1.1h"));
  t->write("$I\n", 2000ms);
  EXPECT_TRUE(contains(read_until(*t, "ok\r\n"), "[VER:1.1h"));
  t->write("$$\n", 2000ms);
  const std::string settings = read_until(*t, "ok\r\n");
  EXPECT_TRUE(contains(settings, "$130=400")) << settings;  // the profile's bed
  EXPECT_TRUE(contains(settings, "$30=1000")) << settings;  // its max S
  t->write("G1 X10 Y10 F3000 S500 M3\nM5\n", 2000ms);
  std::string oks = read_until(*t, "ok\r\nok\r\n");
  EXPECT_TRUE(contains(oks, "ok\r\nok\r\n")) << oks;
  const fs::path dir = fs::temp_directory_path() / ("crdbrd-sim-trace-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  EXPECT_TRUE(t->save_trace(dir.string(), "grbl-trace"));
  EXPECT_TRUE(fs::exists(dir / "grbl-trace.json"));
  EXPECT_TRUE(fs::exists(dir / "grbl-trace.svg"));
  EXPECT_TRUE(fs::exists(dir / "grbl-trace.png"));
  t->close();
  EXPECT_TRUE(t->save_trace(dir.string(), "after-close"));  // the trace outlives the line
  fs::remove_all(dir);
}

TEST(SimTransport, HpglWithDefaultProfile) {
  OpenOptions oo;
  oo.sim_time_scale = 1000;
  oo.sim_baud = 9600;
  auto t = open_transport(parse_device_uri("sim:hpgl"), oo);
  EXPECT_TRUE(contains(t->describe(), "simulated HPGL plotter (profile hpgl-vinyl-600")) << t->describe();
  EXPECT_TRUE(contains(t->describe(), "9600 8N1 flow xonxoff")) << t->describe();
  t->write("IN;SP1;PU0,0;PD400,0,400,400;PU;\x1b.B", 2000ms);
  EXPECT_TRUE(contains(read_until(*t, "\r"), "\r"));
  const fs::path dir = fs::temp_directory_path() / ("crdbrd-sim-hpgl-" + std::to_string(::getpid()));
  EXPECT_TRUE(t->save_trace(dir.string(), "hpgl-trace"));
  EXPECT_TRUE(fs::exists(dir / "hpgl-trace.svg"));
  fs::remove_all(dir);
}

TEST(SimTransport, ProfileOfTheWrongKindIsAUsageError) {
  const MachineProfile plotter = find_profile("hpgl-vinyl-600");
  OpenOptions oo;
  oo.profile = &plotter;
  EXPECT_EQ(thrown([&] { open_transport(parse_device_uri("sim:grbl"), oo); }).code(), ExitCode::usage);
}

TEST(RealTransports, SaveTraceIsFalseOutsideTheSimulator) {
  auto host = grbl_host();
  auto t = open_transport(parse_device_uri("grbl:serial:" + host->device_path()));
  EXPECT_FALSE(t->save_trace(fs::temp_directory_path().string(), "nothing"));
}

// ---- listing ------------------------------------------------------------------------------------------

TEST(ListDevices, RunsWithoutThrowing) {
  std::vector<DeviceInfo> devices;
  EXPECT_NO_THROW(devices = list_devices());
  for (const DeviceInfo& d : devices) {
    EXPECT_TRUE(d.kind == "serial" || d.kind == "usb") << d.kind;
    EXPECT_FALSE(d.path.empty());
  }
}

}  // namespace
