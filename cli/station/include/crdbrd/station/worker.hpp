#pragma once
/// \file worker.hpp
/// The planning worker: `crdbrd station-worker --station-pid PID`, the child process in which the
/// station prepares one job (docs/station.md, *Jobs and their states*). A mesh is read, planned, laid
/// out, written as a job folder and programmed for the job's machine; a finished job folder
/// (source "job") is rendered and programmed. Whatever that costs — memory, time, a crash — is
/// the child's: the station (and every cut it streams) lives on, and the child cannot outlive it.
///
/// The station writes one PlanRequest as a JSON object on the child's stdin and closes it. The
/// child answers on stdout with JSON lines:
///   {"progress":{"stage":"construction","fraction":0.5}}          (the planner's stages, then
///   {"progress":{"stage":"layout","fraction":0,"time_limit_s":4.5}}  "layout", "writing",
///   {"progress":{"stage":"programs","fraction":0}}                   "programs")
///   {"result":{"pieces":25,"sheets":1,"message":"25 pieces on 1 sheet(s) of 600x400 for ..."}}
/// or, instead of the result, {"error":{"kind":"error"|"memory","message":"..."}} and a non-zero
/// exit code. Anything else the libraries print goes to stderr.
///
/// The same child also starts a job's design editor (station.hpp, Station::edit): given
/// {"editor":{"args":["edit",DESIGN,...],"memory_bytes":N}} it limits itself (address space N, no
/// core file, no processor-time limit: an editing session lasts as long as the operator edits;
/// SCHED_IDLE), gives its stdout back and becomes `crdbrd ARGS` (execv of this program, so the
/// limits and the death with the station carry over). Its stdout is then the editor's.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

namespace crdbrd::station {

/// What a planning worker is asked to do.
struct PlanRequest {
  std::int64_t job = 0;
  std::string name;                  ///< the job's display name (messages name the upload by it)
  /// "mesh" (plan and lay out) or "job" (a finished job folder); "check-mesh" / "check-job": only
  /// read the upload and answer {"result": {"triangles": N}} / {"result": {"pieces": N}}.
  std::string source_kind = "mesh";
  std::string input;                 ///< the stored upload: the mesh, or the job's JSON
  std::string options_json = "{}";   ///< plan and layout options (mesh jobs)
  std::string job_dir;               ///< the job folder to write
  std::string machine;               ///< the machine's name (for the message)
  std::string profile;               ///< its profile (a name or a file); empty: no machine, no programs
  double plan_seconds = 300;         ///< the whole job's wall-clock limit, s (the layout gets what is left)
  std::uint64_t plan_memory_bytes = 4ull << 30;  ///< the child's address space, bytes (RLIMIT_AS)
};

nlohmann::json plan_request_to_json(const PlanRequest& request);
/// Throws nlohmann::json::exception when a field is missing or of the wrong type.
PlanRequest plan_request_from_json(const nlohmann::json& j);

/// The processor-time limit the worker sets on itself (RLIMIT_CPU), s: a second bound besides the
/// station's wall clock (the layout runs on several threads).
double worker_cpu_seconds(double plan_seconds);

/// `crdbrd station-worker`: ends at once if `station_pid` is not its parent any more, and is
/// killed when the station goes away; reads the request on stdin; limits itself (address space,
/// processor time, no core file; the processors only when nothing else wants them: SCHED_IDLE,
/// an upload check nice 10); does the job and answers on stdout as above. Returns the exit code;
/// never throws.
int run_station_worker(long station_pid);

}  // namespace crdbrd::station
