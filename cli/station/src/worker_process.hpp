#pragma once
// A child process the station talks to through its standard descriptors: the planning worker is
// one (planning.cpp starts one per job). Everything read from it is bounded, so nothing in the
// station grows with what the child does. Internal to crdbrd::station.
#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace crdbrd::station {

class WorkerProcess {
 public:
  static constexpr std::size_t kMaxLine = 64 * 1024;    ///< bytes of one stdout line
  static constexpr std::size_t kMaxOutput = 4u << 20;   ///< bytes of stdout in all
  static constexpr std::size_t kStderrTail = 4096;      ///< bytes of stderr kept (the last ones)

  /// Starts `program` with `argv` (argv[0] first: the name `ps` shows) by posix_spawn (never a plain fork: the station has
  /// threads): in a process group of its own (a terminal's Ctrl-C reaches the station only, which
  /// then stops its workers), with an empty signal mask and the default signal actions, stdin a
  /// socket and stdout and stderr pipes to this process, no other descriptor inherited. `input`
  /// goes to its stdin as it reads it (pump), then stdin is closed. Throws crdbrd::Error
  /// (write_failed) naming the program and why when it cannot start.
  WorkerProcess(const std::string& program, const std::vector<std::string>& argv, std::string input);
  /// Kills it if it still runs, reaps it (no zombie) and closes the descriptors.
  ~WorkerProcess();
  WorkerProcess(const WorkerProcess&) = delete;
  WorkerProcess& operator=(const WorkerProcess&) = delete;

  pid_t pid() const { return pid_; }
  /// Waits up to `timeout` for the child: writes what is left of its input, calls `on_line` for
  /// every whole line of its stdout (without the newline) and keeps the end of its stderr. False
  /// once its stdout and stderr are both closed. A line over kMaxLine, or more than kMaxOutput of
  /// stdout in all, kills it and sets overflowed().
  bool pump(std::chrono::milliseconds timeout, const std::function<void(const std::string&)>& on_line);
  bool overflowed() const { return overflowed_; }
  /// The last kStderrTail bytes of its stderr.
  const std::string& stderr_tail() const { return stderr_; }
  /// SIGKILL to its process group, unless it has been reaped (the ids could be another's by
  /// then). From any thread.
  void kill();
  /// Its wait status (sys/wait.h) once it has ended, reaped here; nothing while it runs.
  std::optional<int> try_wait();
  /// Its address space now, bytes (0 once it has ended).
  std::uint64_t address_space_bytes() const;

 private:
  void close_fd(int& fd);
  /// Reads what `fd` has now (a bounded amount) into `take`; closes it at its end.
  void read_from(int& fd, const std::function<void(const char*, std::size_t)>& take);
  void read_stdout(const std::function<void(const std::string&)>& on_line);
  void read_stderr();

  pid_t pid_ = -1;
  int in_ = -1, out_ = -1, err_ = -1;
  std::string input_;
  std::size_t input_sent_ = 0;
  std::string line_;
  std::size_t output_bytes_ = 0;
  bool overflowed_ = false;
  std::string stderr_;
  std::mutex mutex_;  // pid_'s reaping against kill()
  bool reaped_ = false;
  int status_ = 0;
};

/// "signal 11, SIGSEGV"
std::string describe_signal(int signal_number);

}  // namespace crdbrd::station
