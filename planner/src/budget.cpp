#include "crdbrd/planner/budget.hpp"

#include <atomic>
#include <cmath>
#include <cstdio>

#include "crdbrd/planner/error.hpp"

namespace crdbrd {

struct Budget::State {
  Clock::time_point start, deadline;
  double seconds = 0;
  std::string limit;
  std::string expire_stage;  // test hook
  std::atomic<bool> cancelled{false};
};

Budget::Budget(double seconds, std::string limit) : state_(std::make_shared<State>()) {
  if (!(seconds > 0) || !std::isfinite(seconds))
    throw Error(ExitCode::usage, limit + " must be a positive number of seconds");
  state_->start = Clock::now();
  state_->deadline = state_->start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  state_->seconds = seconds;
  state_->limit = std::move(limit);
}

double Budget::seconds() const { return state_ ? state_->seconds : 0; }

double Budget::elapsed_seconds() const {
  return state_ ? std::chrono::duration<double>(Clock::now() - state_->start).count() : 0;
}

bool Budget::expired() const {
  return state_ && (state_->cancelled.load(std::memory_order_relaxed) || Clock::now() >= state_->deadline);
}

void Budget::cancel() const {
  if (state_) state_->cancelled.store(true);
}

void Budget::expire_in_stage(std::string stage) {
  if (!state_) *this = Budget(1e9, "the test's budget");
  state_->expire_stage = std::move(stage);
}

void Budget::check_slow(const char* stage) const {
  const bool hooked = !state_->expire_stage.empty() && state_->expire_stage == stage;
  if (!hooked && !expired()) return;
  state_->cancelled.store(true);  // every other thread stops at its next check
  char figures[96];
  std::snprintf(figures, sizeof figures, "after %.1f s (the limit is %g s, %s)", elapsed_seconds(), state_->seconds,
                state_->limit.c_str());
  throw Error(ExitCode::time_limit,
              std::string("planning ran out of time in the ") + stage + " stage " + figures + "; raise " +
                  state_->limit + ", or ask for less: fewer planes (a smaller --grid or --planes quality:N), a smaller "
                  "--beam, or a simplified mesh (fewer triangles)");
}

}  // namespace crdbrd
