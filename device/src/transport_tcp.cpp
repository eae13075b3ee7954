// TCP: GRBL over WiFi / telnet (FluidNC, ESP3D, grblHAL: port 23) and plotters' raw ports.
// Boost.Asio resolves and connects under the connect timeout; reads and writes then run on the
// socket's descriptor with poll (FdStream). The send buffer is kept small (32 KB) so that a
// write that "succeeded" is close to what the machine took, and a stalled machine makes
// writes time out instead of disappearing into megabytes of kernel buffers. Keep-alive probes
// notice a board that vanished from the network while we only read.
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/address.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <optional>

#include "crdbrd/planner/error.hpp"
#include "transport_impl.hpp"

namespace crdbrd::device::detail {

namespace {

namespace asio = boost::asio;
using asio::ip::tcp;

class TcpTransport : public Transport {
 public:
  TcpTransport(const std::string& host, int port, std::chrono::milliseconds connect_timeout)
      : socket_(io_), stream_(-1, "", false) {
    const std::string name = (host.find(':') != std::string::npos ? "[" + host + "]" : host) + ":" + std::to_string(port);
    who_ = "tcp " + name;
    const auto deadline = std::chrono::steady_clock::now() + connect_timeout;
    const auto left = [&] {
      return std::max(std::chrono::steady_clock::duration::zero(), deadline - std::chrono::steady_clock::now());
    };

    // An IP address needs no resolver (and no thread). A name is resolved under the same
    // deadline, though a resolver stuck in DNS is only given up when getaddrinfo returns.
    tcp::resolver::results_type endpoints;
    boost::system::error_code address_ec;
    const auto address = asio::ip::make_address(host, address_ec);
    if (!address_ec) {
      endpoints = tcp::resolver::results_type::create(tcp::endpoint(address, static_cast<unsigned short>(port)),
                                                      host, std::to_string(port));
    } else {
      tcp::resolver resolver(io_);
      std::optional<boost::system::error_code> resolved;
      resolver.async_resolve(host, std::to_string(port), asio::ip::resolver_base::numeric_service,
                             [&](const boost::system::error_code& ec, tcp::resolver::results_type r) {
                               resolved = ec;
                               endpoints = std::move(r);
                             });
      io_.run_for(left());
      if (!resolved) {
        resolver.cancel();
        io_.restart();
        io_.run();
        throw Error(ExitCode::device_error, who_ + ": cannot resolve \"" + host + "\" within " +
                                                std::to_string(connect_timeout.count()) +
                                                " ms; check the name, or give the machine's IP address");
      }
      if (*resolved) {
        throw Error(ExitCode::device_error, who_ + ": unknown host \"" + host + "\" (" + resolved->message() +
                                                "); check the name, or give the machine's IP address");
      }
    }

    std::optional<boost::system::error_code> connected;
    io_.restart();
    asio::async_connect(socket_, endpoints,
                        [&](const boost::system::error_code& ec, const tcp::endpoint&) { connected = ec; });
    io_.run_for(left());
    if (!connected) {
      boost::system::error_code ignored;
      socket_.close(ignored);  // cancels the connect
      io_.restart();
      io_.run();
      throw Error(ExitCode::device_error,
                  who_ + ": no answer within " + std::to_string(connect_timeout.count()) +
                      " ms; is the machine on and on this network, and is the address right?");
    }
    if (*connected) {
      const auto& ec = *connected;
      std::string why = ec.message();
      if (ec == asio::error::connection_refused)
        why = "connection refused: nothing listens on port " + std::to_string(port) +
              " there; is the machine's telnet / raw port enabled (FluidNC, ESP3D and grblHAL: 23)?";
      else if (ec == asio::error::host_unreachable || ec == asio::error::network_unreachable)
        why = ec.message() + ": check the address and that this computer is on the machine's network";
      throw Error(ExitCode::device_error, who_ + ": cannot connect: " + why);
    }

    boost::system::error_code ec;
    socket_.native_non_blocking(true, ec);
    const int fd = socket_.native_handle();
    const int one = 1, idle_s = 10, interval_s = 5, count = 3, sndbuf = 32 << 10;
    const unsigned user_timeout_ms = 20000;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    ::setsockopt(fd, SOL_SOCKET, SO_KEEPALIVE, &one, sizeof one);
    ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPIDLE, &idle_s, sizeof idle_s);
    ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPINTVL, &interval_s, sizeof interval_s);
    ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPCNT, &count, sizeof count);
    ::setsockopt(fd, IPPROTO_TCP, TCP_USER_TIMEOUT, &user_timeout_ms, sizeof user_timeout_ms);
    ::setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf);
    stream_ = FdStream(fd, who_, true);
    stream_.set_lost_hint("the machine closed the connection, restarted or left the network; check it, then "
                          "connect again");
    stream_.set_timeout_hint("it stopped reading: busy, paused, or in an error state?");
  }
  ~TcpTransport() override { close(); }

  void write(std::string_view bytes, std::chrono::milliseconds timeout) override { stream_.write(bytes, timeout); }
  std::string read(std::chrono::milliseconds timeout) override { return stream_.read(timeout); }
  void discard_input() override { stream_.drain(); }
  void close() override {
    if (!socket_.is_open()) return;
    boost::system::error_code ec;
    socket_.shutdown(tcp::socket::shutdown_both, ec);
    socket_.close(ec);
    stream_.detach();
  }
  std::string describe() const override { return who_; }

 private:
  asio::io_context io_;
  tcp::socket socket_;
  FdStream stream_;
  std::string who_;
};

}  // namespace

std::unique_ptr<Transport> open_tcp(const std::string& host, int port, std::chrono::milliseconds connect_timeout) {
  return std::make_unique<TcpTransport>(host, port, connect_timeout);
}

}  // namespace crdbrd::device::detail
