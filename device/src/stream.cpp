// What the streamers share: outcome names.
#include "crdbrd/device/stream.hpp"

namespace crdbrd::device {

const char* stream_outcome_name(StreamOutcome outcome) {
  switch (outcome) {
    case StreamOutcome::done: return "done";
    case StreamOutcome::aborted: return "aborted";
    case StreamOutcome::error: return "error";
    case StreamOutcome::alarm: return "alarm";
    case StreamOutcome::lost: return "lost";
    case StreamOutcome::timeout: return "timeout";
    case StreamOutcome::host_error: return "host-error";
  }
  return "unknown";
}

}  // namespace crdbrd::device
