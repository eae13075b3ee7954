// open_transport: the URI's kind picks the transport.
#include "crdbrd/planner/error.hpp"
#include "transport_impl.hpp"

namespace crdbrd::device {

std::unique_ptr<Transport> open_transport(const DeviceUri& uri, const OpenOptions& options) {
  switch (uri.kind) {
    case DeviceUri::Kind::serial: {
      detail::SerialParams p;
      p.path = uri.path;
      p.baud = uri.baud;
      p.flow = uri.flow;
      p.dtr = uri.dtr;
      return detail::open_serial(p);
    }
    case DeviceUri::Kind::tcp:
      return detail::open_tcp(uri.host, uri.port, options.connect_timeout);
    case DeviceUri::Kind::usb:
      return detail::open_usb(uri, options);
    case DeviceUri::Kind::sim:
      return detail::open_sim(uri, options);
  }
  throw Error(ExitCode::usage, "device " + uri.text + ": unknown kind of connection");
}

}  // namespace crdbrd::device
