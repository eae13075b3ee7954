// What is plugged in: serial ports (libserialport, which reads /sys/class/tty — so a
// simulator's pseudo-terminal is not listed) and USB devices (libusb), with hints for the
// chips and makers of the machines crdbrd drives.
#include <libserialport.h>

#include <algorithm>

#include "crdbrd/device/transport.hpp"
#include "crdbrd/device/usb.hpp"
#include "transport_impl.hpp"

namespace crdbrd::device {

std::string detail::device_hint(std::uint16_t vid, std::uint16_t pid) {
  if (vid == 0x1a86 && (pid == 0x7523 || pid == 0x5523)) return "CH340 USB-serial: often a GRBL board";
  if (vid == 0x1a86 && pid == 0x55d4) return "CH9102 USB-serial: often a GRBL or FluidNC board";
  if (vid == 0x0403 && (pid == 0x6001 || pid == 0x6015 || pid == 0x6010 || pid == 0x6014))
    return "FTDI USB-serial: often a GRBL board or a plotter's serial cable";
  if (vid == 0x10c4 && pid == 0xea60) return "CP210x USB-serial: often a GRBL or FluidNC (ESP32) board";
  if (vid == 0x067b && pid == 0x2303) return "PL2303 USB-serial: a serial cable (plotters: flow xonxoff)";
  if (vid == 0x2341 || vid == 0x2a03) return "Arduino: often a GRBL board";
  if (vid == 0x0b4d) return "Graphtec / Silhouette cutter (raw USB)";
  return "";
}

std::vector<DeviceInfo> list_devices() {
  std::vector<DeviceInfo> out;
  sp_port** ports = nullptr;
  if (sp_list_ports(&ports) == SP_OK && ports != nullptr) {
    for (int i = 0; ports[i] != nullptr; ++i) {
      sp_port* p = ports[i];
      DeviceInfo d;
      d.kind = "serial";
      d.path = sp_get_port_name(p) ? sp_get_port_name(p) : "";
      if (sp_get_port_transport(p) == SP_TRANSPORT_USB) {
        int vid = 0, pid = 0;
        if (sp_get_port_usb_vid_pid(p, &vid, &pid) == SP_OK) {
          d.vid = static_cast<std::uint16_t>(vid);
          d.pid = static_cast<std::uint16_t>(pid);
        }
        const auto text = [](const char* s) { return s ? std::string(s) : std::string(); };
        d.manufacturer = text(sp_get_port_usb_manufacturer(p));
        d.product = text(sp_get_port_usb_product(p));
        d.serial = text(sp_get_port_usb_serial(p));
      } else if (const char* desc = sp_get_port_description(p)) {
        d.product = desc;
      }
      d.hint = detail::device_hint(d.vid, d.pid);
      d.uri = "grbl:serial:" + d.path;
      out.push_back(std::move(d));
    }
    sp_free_port_list(ports);
  }
  // USB devices that are serial adapters were listed above, as their ports.
  for (DeviceInfo& u : list_usb_devices()) {
    const bool is_port = std::any_of(out.begin(), out.end(), [&](const DeviceInfo& s) {
      return s.kind == "serial" && s.vid == u.vid && s.pid == u.pid && (s.serial.empty() || s.serial == u.serial);
    });
    if (!is_port) out.push_back(std::move(u));
  }
  return out;
}

}  // namespace crdbrd::device
