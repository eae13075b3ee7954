#pragma once
/// \file config.hpp
/// The station's configuration file (JSON, docs/station.md): where it listens, where it keeps its
/// data, its machines, the upload limits and the planning workers.
#include <cstdint>
#include <string>
#include <vector>

namespace crdbrd::station {

struct MachineConfig {
  std::string name;     ///< [A-Za-z0-9_-], unique
  std::string device;   ///< a device URI (device/transport.hpp): "sim:grbl", "grbl:serial:/dev/ttyUSB0?baud=115200"
  std::string profile;  ///< built-in profile name or profile file; empty: the dialect's default
  double sim_time_scale = 1;  ///< simulated devices: motion this many times faster than real
};

struct Limits {
  std::uint64_t upload_bytes = 64ull << 20;  ///< largest request body (a mesh upload), bytes
  std::uint64_t triangles = 2'000'000;       ///< largest mesh accepted
  double plan_seconds = 300;                 ///< wall-clock time of a job's planning worker (plan, layout, programs), s
  std::uint64_t plan_memory_bytes = 4ull << 30;  ///< address space of a job's planning worker, bytes
  int connections = 128;                     ///< HTTP connections open at once (event streams included)
  double idle_seconds = 30;                  ///< an HTTP read that gets no byte for this long ends the connection, s
  int queued_jobs = 200;                     ///< jobs waiting (queued, planning, ready, interrupted) at once
  std::uint64_t data_bytes = 20ull << 30;    ///< the data folder's size (uploads, job folders, store), bytes
};

struct Config {
  std::string listen = "127.0.0.1:8040";  ///< HOST:PORT (port 0: any free port)
  std::string data_dir = "./station-data";  ///< relative paths: from the config file's folder
  std::vector<MachineConfig> machines;
  /// Host names (besides IP addresses and `localhost`) that requests may name in their `Host`
  /// header: the station's LAN name, e.g. "workshop.local". Others are refused (DNS rebinding).
  std::vector<std::string> hosts;
  Limits limits;
  int workers = 1;              ///< jobs planned at once, each in a worker process
  bool require_token = false;   ///< also require the token on a loopback address
  /// The program run as each job's planning worker (`PROGRAM station-worker`, worker.hpp). Not
  /// read from the config file; empty: this very program (/proc/self/exe). Tests that run a
  /// Station inside their own binary set it to the crdbrd program.
  std::string worker_executable;

  std::string host() const;      ///< of listen
  unsigned short port() const;   ///< of listen
  bool loopback() const;         ///< listen is 127.0.0.0/8, ::1 or localhost
  bool token_required() const { return require_token || !loopback(); }
  const MachineConfig* machine(const std::string& name) const;
};

/// Parses the JSON text of a config file; `source` (the file name) and the field appear in every
/// error. Relative data_dir and profile files are resolved against `base_dir` when it is not empty.
/// Throws crdbrd::Error (bad_format) for malformed JSON, unknown fields and bad values.
Config parse_config(const std::string& text, const std::string& source, const std::string& base_dir = "");

/// Reads and parses a config file (Error file_unreadable when it cannot be read).
Config load_config(const std::string& path);

}  // namespace crdbrd::station
