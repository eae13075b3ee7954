#pragma once
/// \file device_lock.hpp
/// "A job is running on this machine": an advisory lock (flock(2)) on a lock file per device,
/// taken by `crdbrd cut` / `frame` (run_cut, also in the station) for their whole run and by
/// `crdbrd unlock` / `home`, so an operator's `$X` or `$H` never lands in the middle of a cut.
/// The lock goes with the process: a killed crdbrd leaves no stale lock.
///
/// Lock files live in $CRDBRD_LOCK_DIR, else $XDG_RUNTIME_DIR/crdbrd, else /tmp/crdbrd-locks-UID,
/// named after the device: a serial port by its resolved path (a symlink and its /dev/pts/N are one
/// device), TCP by host:port, USB by VID:PID[:serial]. Simulated devices (`sim:`) are a fresh
/// machine each time and take no lock. A lock file holds the pid and the command that holds it.
#include <string>

#include "crdbrd/device/transport.hpp"

namespace crdbrd::device {

class DeviceLock {
 public:
  /// Takes the device's lock or throws Error(device_error) naming who holds it ("a cut is running
  /// on it: pid 1234, crdbrd cut JOB"). `what` says what this process will do ("crdbrd cut JOB").
  /// A `sim:` device gives an empty lock (nothing held).
  DeviceLock(const DeviceUri& uri, const std::string& what);
  ~DeviceLock();
  DeviceLock(const DeviceLock&) = delete;
  DeviceLock& operator=(const DeviceLock&) = delete;

  /// The lock file ("" for `sim:` devices).
  const std::string& path() const { return path_; }

 private:
  int fd_ = -1;
  std::string path_;
};

/// The lock file of a device (see above); "" for simulated devices.
std::string device_lock_path(const DeviceUri& uri);

}  // namespace crdbrd::device
