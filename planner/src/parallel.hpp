#pragma once
// parallel_for on a persistent pool of worker threads (one per core, the caller included).
// Results land by index, so callers stay deterministic. A parallel_for called from inside a
// task runs sequentially.
#include <cstddef>
#include <functional>

namespace crdbrd::detail {

/// Runs f(i) for every i in [0, n) on all cores and returns when all are done; the first
/// exception a task throws is rethrown here, and no task starts after it.
void parallel_for(std::size_t n, const std::function<void(std::size_t)>& f);

}  // namespace crdbrd::detail
