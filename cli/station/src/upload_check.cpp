// A submission's upload is read when it arrives, but not in the station's process: a worker
// process (`crdbrd station-worker`, source "check-mesh" / "check-job") reads it under the
// planning worker's memory limit and a short wall clock, so a file that makes a reader spin or
// grow is refused with a reason and costs the station nothing.
#include <sys/wait.h>

#include <algorithm>

#include "crdbrd/station/worker.hpp"
#include "station_impl.hpp"
#include "worker_process.hpp"

namespace crdbrd::station {

nlohmann::json Station::Impl::check_upload(const std::string& file, const std::string& name, bool job_folder) const {
  // Reading a 64 MiB mesh takes a few seconds; never more than a whole job may take.
  const double kSeconds = std::min(60.0, config.limits.plan_seconds);
  PlanRequest req;
  req.name = name;
  req.source_kind = job_folder ? "check-job" : "check-mesh";
  req.input = file;
  req.plan_seconds = kSeconds;
  req.plan_memory_bytes = config.limits.plan_memory_bytes;
  const std::unique_ptr<WorkerProcess> started = start_worker(req);
  WorkerProcess& child = *started;
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(kSeconds));
  nlohmann::json answer;
  bool timed_out = false;
  for (bool open = true; open;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      child.kill();
      break;
    }
    open = child.pump(std::min(left, std::chrono::milliseconds(250)), [&](const std::string& line) {
      const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_object() && (j.contains("result") || j.contains("error"))) answer = j;
    });
    if (child.overflowed()) break;
  }
  int status = 0;
  for (int i = 0; i < 500; ++i) {  // it ends at once once its pipes are closed
    if (const auto st = child.try_wait()) {
      status = *st;
      break;
    }
    if (i == 100) child.kill();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const auto scrub = [&](std::string s) { return replace_all(std::move(s), file, name); };
  if (timed_out)
    throw RequestError(400, name + ": reading it took longer than " + std::to_string(static_cast<int>(kSeconds)) +
                                " s; the file is malformed (e.g. a count far larger than its data) or far too large");
  if (answer.contains("result") && answer["result"].is_object()) return answer["result"];
  if (answer.contains("error") && answer["error"].is_object()) {
    const auto& e = answer["error"];
    if (e.value("kind", "") == "memory")
      throw RequestError(413, name + ": reading it needs more than " + mib(config.limits.plan_memory_bytes) +
                                  " (limits.plan_memory_bytes)");
    throw RequestError(400, scrub(e.value("message", name + ": cannot be read")));
  }
  if (WIFSIGNALED(status))
    throw RequestError(400, name + ": the reader crashed on it (" + describe_signal(WTERMSIG(status)) +
                                "); the file is malformed");
  throw RequestError(500, name + ": the station could not read the upload (its reader gave no answer)");
}


}  // namespace crdbrd::station
