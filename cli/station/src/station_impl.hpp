#pragma once
// The station's runner, inside: what station.cpp (the public API), planning.cpp (the workers)
// and machines.cpp (the machine threads) share. Internal to crdbrd::station.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "crdbrd/device/stream.hpp"
#include "crdbrd/layout/layout.hpp"
#include "crdbrd/station/station.hpp"

namespace crdbrd::station {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

/// The job folder's files the station serves.
const std::regex& served_file();
/// The built-in profile for a device URI's dialect.
std::string default_profile(const std::string& device_uri);
/// `s` with every `what` replaced by `with`.
std::string replace_all(std::string s, const std::string& what, const std::string& with);

/// How often an offline machine is tried again.
constexpr std::chrono::seconds kReconnectInterval{3};

struct Machine {
  MachineConfig config;
  std::string profile;
  MachineStatus status;  // guarded by Impl::mutex
  device::StreamControl control;
  std::int64_t pending = 0;
  bool resume = false;
  std::condition_variable wake;
  std::thread thread;
};

struct Station::Impl {
  Station* self = nullptr;
  Config config;
  fs::path data_dir;
  std::unique_ptr<Store> store;

  mutable std::mutex mutex;  // machines' status and pending work
  std::atomic<bool> stopping{false};
  bool shut = false;
  std::condition_variable work;
  std::uint64_t work_generation = 0;
  std::vector<std::thread> workers;
  std::vector<std::unique_ptr<Machine>> machines;

  std::mutex subscribers_mutex;
  std::map<int, std::function<void(const StationEvent&)>> subscribers;
  int next_subscriber = 1;

  void publish(const std::string& kind, json data);
  void publish_job(std::int64_t id);
  /// Publishes the job as a transition wrote it (so no state is skipped when the next one
  /// follows quickly); false when the transition did not happen.
  bool publish_job(const std::optional<Job>& j);
  void publish_machine(const Machine& m);
  Machine* machine(const std::string& name) const;
  /// The machine cutting job `id` (under `mutex`).
  Machine* machine_of(std::int64_t id) const;

  // ---- planning (planning.cpp) ----
  void worker_loop();
  /// The job folder is written: program every sheet for the job's machine, and the job is ready
  /// (waiting for the operator's start). The message: `what` + "K sheet(s)" + `sheet` + the machine.
  void program_and_wait(const Job& j, const layout::Layout& lay, const std::string& what, const std::string& sheet);
  /// A finished job (source "job"): rendered into its folder and programmed for the machine.
  void prepare_job(const Job& j);
  void plan_job(const Job& j);

  // ---- cutting (machines.cpp) ----
  /// Whether the machine's device opens now (a simulator always does); `why` says what failed.
  /// Opening is all it does: a serial GRBL board may reset on it, as with any sender.
  static bool device_opens(const Machine& m, std::string& why);
  void machine_loop(Machine& m);
  void finish(Machine& m, std::int64_t id, MachineState machine_state, const std::string& machine_message,
              const std::function<void(Job&)>& change);
  void cut(Machine& m, std::int64_t id, bool resume);
  /// Pause (feed hold) or resume the cut of job `id`.
  void hold(std::int64_t id, bool on);
};


}  // namespace crdbrd::station
