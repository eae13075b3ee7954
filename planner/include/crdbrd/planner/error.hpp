#pragma once
/// \file error.hpp
/// crdbrd's one error type. Library code throws crdbrd::Error; the CLI catches it at its edge,
/// prints what() and exits with exit_code(). Contract violations are assertions, not Errors.
#include <stdexcept>
#include <string>

namespace crdbrd {

/// Process exit codes (documented in README.md, "Exit codes").
enum class ExitCode : int {
  ok = 0,
  usage = 2,          ///< bad command line (CLI11 reports these)
  file_unreadable = 3,///< missing, unreadable or empty input file
  bad_format = 4,     ///< unknown format, garbage, truncated data, non-finite numbers
  bad_mesh = 5,       ///< mesh topology unusable: no triangles, open boundary, non-manifold
  plan_failed = 6,    ///< nothing constructible could be made from the input
  write_failed = 7,   ///< an output file could not be written
  bad_design = 8,     ///< a design file is malformed
  layout_failed = 9,  ///< the parts cannot be laid out (a part larger than the sheet)
  program_refused = 10,  ///< a program would leave the machine's bed or exceed its power cap
  machine_error = 11,    ///< the machine (or its simulator) reported an error or alarm, or stalled
  device_error = 12,     ///< a device cannot be opened, is busy, was lost, or stopped answering
  interrupted = 13,      ///< the operator aborted a cut (the job can be resumed)
  time_limit = 14,       ///< planning ran out of its time budget (--time-limit, the station's limits.plan_seconds)
};

/// An error a user can act on: the message says the file, the problem and the fix.
class Error : public std::runtime_error {
 public:
  Error(ExitCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ExitCode code() const noexcept { return code_; }
  int exit_code() const noexcept { return static_cast<int>(code_); }

 private:
  ExitCode code_;
};

}  // namespace crdbrd
