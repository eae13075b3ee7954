// Non-standard baud rates (e.g. 250000) with Linux's termios2 and BOTHER, which Asio's
// serial_port cannot set. Kept apart: <asm/termbits.h> clashes with <termios.h>.
#include <asm/termbits.h>
#include <sys/ioctl.h>

#include "transport_impl.hpp"

namespace crdbrd::device::detail {

bool set_custom_baud(int fd, int baud) {
  if (baud <= 0) return false;
  struct termios2 t {};
  if (::ioctl(fd, TCGETS2, &t) != 0) return false;
  t.c_cflag &= ~static_cast<tcflag_t>(CBAUD | (CBAUD << IBSHIFT));
  t.c_cflag |= BOTHER | (BOTHER << IBSHIFT);
  t.c_ispeed = static_cast<speed_t>(baud);
  t.c_ospeed = static_cast<speed_t>(baud);
  return ::ioctl(fd, TCSETS2, &t) == 0;
}

}  // namespace crdbrd::device::detail
