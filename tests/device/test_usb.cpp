// USB: enumeration and open errors with libusb (this machine may have no USB devices at all),
// and the USB Transport over a replay link: bulk OUT recorded, scripted answers (GP-GL's
// status query), timeouts, a device gone mid-transfer.
#include <gtest/gtest.h>

#include <chrono>

#include "crdbrd/device/transport.hpp"
#include "crdbrd/device/usb.hpp"
#include "crdbrd/planner/error.hpp"
#include "device_support.hpp"

namespace {

using crdbrd::Error;
using crdbrd::ExitCode;
using namespace crdbrd::device;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

using device_test::contains;
using device_test::thrown;

TEST(UsbLibusb, EnumerationNeverThrows) {
  std::vector<DeviceInfo> devices;
  EXPECT_NO_THROW(devices = list_usb_devices());
  for (const DeviceInfo& d : devices) EXPECT_EQ(d.kind, "usb");
}

TEST(UsbLibusb, MissingDeviceListsWhatIsThere) {
  const Error e = thrown([] { open_transport(parse_device_uri("hpgl:usb:0b4d:fff7")); });
  EXPECT_EQ(e.code(), ExitCode::device_error);
  EXPECT_TRUE(contains(e.what(), "0b4d:fff7")) << e.what();
  // Either "no such device; found: …" / "no USB devices found", or USB is not there at all.
  EXPECT_TRUE(contains(e.what(), "found") || contains(e.what(), "not available")) << e.what();
}

struct Replay {
  ReplayUsbLink* link = nullptr;
  std::unique_ptr<Transport> transport;
};

Replay replay() {
  auto link = std::make_unique<ReplayUsbLink>("0b4d:1121 replay");
  Replay r;
  r.link = link.get();
  r.transport = make_usb_transport(std::move(link));
  return r;
}

TEST(UsbReplay, GpglStatusQueryAndRecordedBulkOut) {
  Replay r = replay();
  r.link->answer("\x1b\x05", "0\x03");  // GP-GL: ESC ENQ → "0" ready, ETX
  EXPECT_EQ(r.transport->describe(), "usb 0b4d:1121 replay");
  r.transport->write("\x1b\x05", 1000ms);
  EXPECT_EQ(r.transport->read(1000ms), "0\x03");
  const std::string program = "FN0,&100,100,100,\\0,0,Z0,0,L0,M100,100,D200,200,";
  r.transport->write(program, 1000ms);
  EXPECT_EQ(r.link->sent(), std::string("\x1b\x05") + program);
  r.transport->write("\x1b\x05", 1000ms);
  EXPECT_EQ(r.transport->read(1000ms), "0\x03");
}

TEST(UsbReplay, LargeWritesGoInPieces) {
  Replay r = replay();
  r.link->set_max_transfer(64);
  const std::string program(1000, 'x');
  r.transport->write(program, 2000ms);
  EXPECT_EQ(r.link->sent(), program);
  EXPECT_GE(r.link->out_transfers(), 16);
}

TEST(UsbReplay, ReadTimeoutReturnsEmpty) {
  Replay r = replay();
  const auto t0 = Clock::now();
  EXPECT_EQ(r.transport->read(150ms), "");
  EXPECT_GE(Clock::now() - t0, 100ms);
  r.link->queue_input("ready\r");
  EXPECT_EQ(r.transport->read(1000ms), "ready\r");
  r.link->queue_input("stale");
  r.transport->discard_input();
  EXPECT_EQ(r.transport->read(10ms), "");
}

TEST(UsbReplay, DeviceThatStopsTakingBytesTimesOut) {
  Replay r = replay();
  r.link->take_at_most(10);
  const auto t0 = Clock::now();
  const Error e = thrown([&] { r.transport->write(std::string(100, 'y'), 300ms); });
  EXPECT_EQ(e.code(), ExitCode::device_error);
  EXPECT_TRUE(contains(e.what(), "timed out")) << e.what();
  EXPECT_TRUE(contains(e.what(), "10 of 100")) << e.what();
  EXPECT_LT(Clock::now() - t0, 5s);
}

TEST(UsbReplay, DeviceGoneMidTransfer) {
  Replay r = replay();
  r.link->vanish_after(50);
  const Error e = thrown([&] { r.transport->write(std::string(100, 'z'), 1000ms); });
  EXPECT_EQ(e.code(), ExitCode::device_error);
  EXPECT_TRUE(contains(e.what(), "gone")) << e.what();
  EXPECT_EQ(r.link->sent().size(), 50u);
  EXPECT_EQ(thrown([&] { r.transport->read(100ms); }).code(), ExitCode::device_error);
}

TEST(UsbReplay, CloseReleasesTheLink) {
  Replay r = replay();
  r.transport->close();
  EXPECT_TRUE(r.link->closed());
  r.transport->close();  // idempotent
  EXPECT_EQ(thrown([&] { r.transport->write("x", 100ms); }).code(), ExitCode::device_error);
}

}  // namespace
