#pragma once
/// \file budget.hpp
/// A planning time budget: a wall-clock deadline that every stage checks cooperatively inside
/// its loops (a steady_clock read every few thousand triangles or once per insertion attempt),
/// so planning ends with Error(time_limit) naming the stage reached, on every thread, instead of
/// being killed. A default-constructed Budget has no limit and costs one pointer test per check.
#include <chrono>
#include <memory>
#include <string>

namespace crdbrd {

class Budget {
 public:
  using Clock = std::chrono::steady_clock;

  /// No limit.
  Budget() = default;
  /// `seconds` of wall time from now (> 0). `limit` says where the limit comes from and what to
  /// raise, for the message: e.g. "--time-limit" or "the station's limits.plan_seconds".
  explicit Budget(double seconds, std::string limit = "--time-limit");

  bool limited() const { return state_ != nullptr; }
  double seconds() const;          ///< the limit (0 when unlimited)
  double elapsed_seconds() const;  ///< since the budget was made (0 when unlimited)

  /// True once the deadline has passed or cancel() was called.
  bool expired() const;
  /// Throws Error(ExitCode::time_limit) naming `stage` when expired() (or, with the test hook,
  /// when `stage` is the hooked one). Cheap enough for a loop's every thousandth iteration.
  void check(const char* stage) const {
    if (state_) check_slow(stage);
  }
  /// Ends the budget now, for every copy of it (thread-safe).
  void cancel() const;

  /// Test hook: the budget runs out at the first check made in `stage` ("plane quality",
  /// "sampling", "slicing", "construction"), whatever the clock says.
  void expire_in_stage(std::string stage);

 private:
  struct State;
  void check_slow(const char* stage) const;
  std::shared_ptr<State> state_;
};

}  // namespace crdbrd
