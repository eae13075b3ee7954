// Serial lines — real ports (/dev/ttyUSB0, /dev/ttyACM0, /dev/ttyS0) and pseudo-terminals
// (/dev/pts/N, the simulators') through the same code: Boost.Asio's serial_port opens the
// device and sets 8N1, the baud rate and the flow control (termios); reads and writes then run
// on its native descriptor with poll (FdStream), so no io_context needs to run.
//
// Pseudo-terminals differ from a UART in two ways that matter, both handled here:
// - they have no line speed: the kernel takes ~64 KB ahead, which XOFF cannot stop. Writes to
//   a pty are therefore paced at the line's baud rate (SerialParams::pty_pace_baud).
// - the peer can change the line's termios (the simulator host makes the pair raw when it
//   notices the open, which clears IXON): with flow=xonxoff the settings are checked before
//   every write and put back.
#include <fcntl.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <termios.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/serial_port.hpp>
#include <cerrno>
#include <cstring>

#include "crdbrd/planner/error.hpp"
#include "transport_impl.hpp"

namespace crdbrd::device::detail {

namespace {

namespace asio = boost::asio;

std::string open_failure(const std::string& path, int e) {
  const std::string head = "serial " + path + ": cannot open";
  switch (e) {
    case ENOENT:
    case ENODEV:
    case ENXIO:
      return head + ": no such device; is it plugged in and switched on? `crdbrd devices` lists the ports "
                    "this machine sees (USB adapters are usually /dev/ttyUSB0 or /dev/ttyACM0)";
    case EACCES:
    case EPERM:
      return head + ": no permission; add yourself to the group that owns it (usually dialout: "
                    "`sudo usermod -aG dialout $USER`, then log in again)";
    case EBUSY:
      return head + ": busy; another program has it open (a serial monitor, another sender, "
                    "ModemManager); close that program and try again";
    case ENOTTY:
      return head + ": not a serial port (it is a file or another kind of device); give the tty, e.g. "
                    "grbl:serial:/dev/ttyUSB0";
    default:
      return head + ": " + std::strerror(e);
  }
}

bool is_pty_slave(int fd) {
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISCHR(st.st_mode)) return false;
  const unsigned m = major(st.st_rdev);
  return m >= 136 && m <= 143;  // UNIX98_PTY_SLAVE_MAJOR .. + UNIX98_PTY_MAJOR_COUNT - 1
}

class SerialTransport : public Transport {
 public:
  explicit SerialTransport(const SerialParams& p) : params_(p), port_(io_), stream_(-1, "", false) {
    boost::system::error_code ec;
    port_.open(p.path, ec);
    if (ec) throw Error(ExitCode::device_error, open_failure(p.path, ec.value()));
    const int fd = port_.native_handle();
    // Exclusive use: a second sender on the same line would interleave bytes with ours.
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK) {
      port_.close(ec);
      throw Error(ExitCode::device_error, open_failure(p.path, EBUSY));
    }
    ::ioctl(fd, TIOCEXCL);
    pty_ = is_pty_slave(fd);
    configure();
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
    set_dtr(p.dtr);
    who_ = "serial " + p.path;
    describe_ = who_ + " " + std::to_string(p.baud) + " 8N1 flow " + p.flow + (pty_ ? " (pseudo-terminal)" : "");
    stream_ = FdStream(fd, who_, false);
    stream_.set_lost_hint("the device was unplugged, switched off or reset; check the cable and power, then "
                          "open it again");
    stream_.set_timeout_hint(p.flow == "xonxoff"  ? "it sent XOFF and no XON: busy, paused or in an error state?"
                             : p.flow == "rtscts" ? "it dropped CTS: busy, paused, or is the cable wired for RTS/CTS?"
                                                  : "its buffer is full: busy or paused?");
    const int pace = p.pty_pace_baud < 0 ? p.baud : p.pty_pace_baud;
    // 3 % under the line's rate: should the peer fall behind for a moment (a loaded machine),
    // the backlog in the kernel drains again instead of staying there ahead of an XOFF.
    if (pty_ && pace > 0) stream_.set_pace(pace / 10.0 * 0.97);
    if (p.flow == "xonxoff") stream_.set_before_write([this] { keep_software_flow(); });
    // No flush of the input here: a machine that answers the open at once (GRBL's banner after
    // its DTR reset, a simulator that noticed the open) may already have spoken.
  }
  ~SerialTransport() override { close(); }

  void write(std::string_view bytes, std::chrono::milliseconds timeout) override { stream_.write(bytes, timeout); }
  std::string read(std::chrono::milliseconds timeout) override { return stream_.read(timeout); }
  void discard_input() override {
    if (!port_.is_open()) return;
    ::tcflush(port_.native_handle(), TCIFLUSH);
    stream_.drain();
  }
  void set_dtr(bool on) override {
    if (!port_.is_open()) return;
    int bits = TIOCM_DTR;
    // Pseudo-terminals have no modem lines (ENOTTY / EINVAL): nothing to do there.
    if (::ioctl(port_.native_handle(), on ? TIOCMBIS : TIOCMBIC, &bits) != 0 && errno == EIO)
      throw Error(ExitCode::device_error, who_ + ": cannot set DTR: the device is gone; check the cable");
  }
  void close() override {
    if (!port_.is_open()) return;
    const int fd = port_.native_handle();
    ::ioctl(fd, TIOCNXCL);
    ::flock(fd, LOCK_UN);
    boost::system::error_code ec;
    port_.close(ec);
    stream_.detach();
  }
  std::string describe() const override { return describe_; }

 private:
  void configure() {
    using asio::serial_port_base;
    boost::system::error_code ec;
    port_.set_option(serial_port_base::baud_rate(static_cast<unsigned>(params_.baud)), ec);
    if (ec && !set_custom_baud(port_.native_handle(), params_.baud))
      fail_config("the baud rate " + std::to_string(params_.baud) + " is not supported by this port (" +
                  ec.message() + "); use a standard rate such as 115200 or 9600");
    port_.set_option(serial_port_base::character_size(8), ec);
    if (!ec) port_.set_option(serial_port_base::parity(serial_port_base::parity::none), ec);
    if (!ec) port_.set_option(serial_port_base::stop_bits(serial_port_base::stop_bits::one), ec);
    if (ec) fail_config("cannot set 8N1: " + ec.message());
    const auto flow = params_.flow == "xonxoff"  ? serial_port_base::flow_control::software
                      : params_.flow == "rtscts" ? serial_port_base::flow_control::hardware
                                                 : serial_port_base::flow_control::none;
    port_.set_option(serial_port_base::flow_control(flow), ec);
    if (ec) fail_config("cannot set flow control " + params_.flow + ": " + ec.message());
  }
  [[noreturn]] void fail_config(const std::string& what) {
    boost::system::error_code ec;
    port_.close(ec);
    throw Error(ExitCode::device_error, "serial " + params_.path + ": " + what);
  }
  void keep_software_flow() {
    termios t{};
    const int fd = port_.native_handle();
    if (::tcgetattr(fd, &t) == 0 && (t.c_iflag & (IXON | IXOFF)) != (IXON | IXOFF)) {
      t.c_iflag |= IXON | IXOFF;
      ::tcsetattr(fd, TCSANOW, &t);
    }
  }

  SerialParams params_;
  asio::io_context io_;
  asio::serial_port port_;
  FdStream stream_;
  bool pty_ = false;
  std::string who_, describe_;
};

}  // namespace

std::unique_ptr<Transport> open_serial(const SerialParams& params) {
  return std::make_unique<SerialTransport>(params);
}

}  // namespace crdbrd::device::detail
