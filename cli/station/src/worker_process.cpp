// A child process with its standard descriptors as pipes to the station (worker_process.hpp).
#include "worker_process.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <thread>

#include "crdbrd/planner/error.hpp"

extern char** environ;

namespace crdbrd::station {

namespace {

void set_nonblocking(int fd) { ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK); }

/// posix_spawn's attributes and file actions, released on scope exit.
struct SpawnSetup {
  posix_spawnattr_t attr;
  posix_spawn_file_actions_t actions;
  SpawnSetup() {
    ::posix_spawnattr_init(&attr);
    ::posix_spawn_file_actions_init(&actions);
  }
  ~SpawnSetup() {
    ::posix_spawn_file_actions_destroy(&actions);
    ::posix_spawnattr_destroy(&attr);
  }
};

}  // namespace

std::string describe_signal(int signal_number) {
  const char* abbrev = ::sigabbrev_np(signal_number);
  return "signal " + std::to_string(signal_number) + (abbrev ? std::string(", SIG") + abbrev : std::string());
}

WorkerProcess::WorkerProcess(const std::string& program, const std::vector<std::string>& argv_in, std::string input)
    : input_(std::move(input)) {
  int in[2] = {-1, -1}, out[2] = {-1, -1}, err[2] = {-1, -1};
  auto close_all = [&] {
    for (int fd : {in[0], in[1], out[0], out[1], err[0], err[1]})
      if (fd >= 0) ::close(fd);
  };
  // stdin is a socket so that writing to a child that has gone is EPIPE, not a SIGPIPE that
  // would end the station (MSG_NOSIGNAL).
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, in) != 0 || ::pipe2(out, O_CLOEXEC) != 0 ||
      ::pipe2(err, O_CLOEXEC) != 0) {
    const std::string why = std::strerror(errno);
    close_all();
    throw Error(ExitCode::write_failed, "cannot start the planning worker: no descriptors for its pipes (" + why +
                                            "); the station has too many open files");
  }
  SpawnSetup s;
  ::posix_spawn_file_actions_adddup2(&s.actions, in[1], STDIN_FILENO);
  ::posix_spawn_file_actions_adddup2(&s.actions, out[1], STDOUT_FILENO);
  ::posix_spawn_file_actions_adddup2(&s.actions, err[1], STDERR_FILENO);
  ::posix_spawn_file_actions_addclosefrom_np(&s.actions, STDERR_FILENO + 1);
  sigset_t none, defaults;
  sigemptyset(&none);  // the station blocks SIGINT and SIGTERM for its sigwait: the child must not
  sigfillset(&defaults);
  ::posix_spawnattr_setsigmask(&s.attr, &none);
  ::posix_spawnattr_setsigdefault(&s.attr, &defaults);
  ::posix_spawnattr_setpgroup(&s.attr, 0);
  ::posix_spawnattr_setflags(&s.attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETPGROUP);
  std::vector<std::string> argv_text = argv_in;
  std::vector<char*> argv;
  for (auto& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int rc = ::posix_spawn(&pid_, program.c_str(), &s.actions, &s.attr, argv.data(), environ);
  ::close(in[1]);
  ::close(out[1]);
  ::close(err[1]);
  in_ = in[0];
  out_ = out[0];
  err_ = err[0];
  if (rc != 0) {
    close_fd(in_);
    close_fd(out_);
    close_fd(err_);
    pid_ = -1;
    throw Error(ExitCode::write_failed, "cannot start the planning worker: " + std::string(std::strerror(rc)) +
                                            " (the station's worker program is missing or not executable)");
  }
  for (int fd : {in_, out_, err_}) set_nonblocking(fd);
  if (input_.empty()) close_fd(in_);
}

WorkerProcess::~WorkerProcess() {
  kill();
  while (!try_wait()) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  close_fd(in_);
  close_fd(out_);
  close_fd(err_);
}

void WorkerProcess::close_fd(int& fd) {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

bool WorkerProcess::pump(std::chrono::milliseconds timeout,
                         const std::function<void(const std::string&)>& on_line) {
  if (out_ < 0 && err_ < 0) return false;
  pollfd fds[3];
  nfds_t n = 0;
  int* which[3];
  for (int* fd : {&in_, &out_, &err_}) {
    if (*fd < 0) continue;
    fds[n] = {*fd, static_cast<short>(fd == &in_ ? POLLOUT : POLLIN), 0};
    which[n++] = fd;
  }
  const int ready = ::poll(fds, n, static_cast<int>(std::max<long>(0, timeout.count())));
  if (ready <= 0) return true;  // the time is up (or a signal): the caller looks at the clock
  for (nfds_t i = 0; i < n; ++i) {
    if (fds[i].revents == 0) continue;
    if (which[i] == &in_) {
      const ssize_t w = ::send(in_, input_.data() + input_sent_, input_.size() - input_sent_, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (w > 0) input_sent_ += static_cast<std::size_t>(w);
      if ((w < 0 && errno != EAGAIN && errno != EINTR) || input_sent_ == input_.size()) {
        close_fd(in_);
        std::string().swap(input_);
      }
    } else if (which[i] == &out_) {
      read_stdout(on_line);
    } else {
      read_stderr();
    }
  }
  return out_ >= 0 || err_ >= 0;
}

void WorkerProcess::read_from(int& fd, const std::function<void(const char*, std::size_t)>& take) {
  char buf[16384];
  // A bounded amount per call, so a chatty child cannot keep the caller from its clock.
  for (int round = 0; round < 16 && fd >= 0; ++round) {
    const ssize_t r = ::read(fd, buf, sizeof buf);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0 && errno == EAGAIN) return;
    if (r <= 0) {
      close_fd(fd);
      return;
    }
    take(buf, static_cast<std::size_t>(r));
  }
}

void WorkerProcess::read_stdout(const std::function<void(const std::string&)>& on_line) {
  read_from(out_, [&](const char* bytes, std::size_t n) {
    output_bytes_ += n;
    for (std::size_t k = 0; k < n; ++k) {
      if (bytes[k] != '\n') {
        line_ += bytes[k];
        continue;
      }
      on_line(line_);
      line_.clear();
    }
    if (line_.size() > kMaxLine || output_bytes_ > kMaxOutput) {
      overflowed_ = true;
      kill();
      close_fd(out_);  // read_from stops: the descriptor is gone
      std::string().swap(line_);
    }
  });
}

void WorkerProcess::read_stderr() {
  read_from(err_, [&](const char* bytes, std::size_t n) {
    stderr_.append(bytes, n);
    if (stderr_.size() > kStderrTail) stderr_.erase(0, stderr_.size() - kStderrTail);
  });
}

void WorkerProcess::kill() {
  std::lock_guard lock(mutex_);
  if (pid_ > 0 && !reaped_) ::kill(-pid_, SIGKILL);
}

std::optional<int> WorkerProcess::try_wait() {
  std::lock_guard lock(mutex_);
  if (pid_ <= 0) return 0;
  if (reaped_) return status_;
  int st = 0;
  const pid_t r = ::waitpid(pid_, &st, WNOHANG);
  if (r == 0 || (r < 0 && errno == EINTR)) return std::nullopt;
  reaped_ = true;
  status_ = r == pid_ ? st : (255 << 8);  // reaped by someone else (ECHILD): an exit code of 255
  return status_;
}

std::uint64_t WorkerProcess::address_space_bytes() const {
  std::ifstream statm("/proc/" + std::to_string(pid_) + "/statm");
  std::uint64_t pages = 0;
  statm >> pages;
  return pages * static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
}

}  // namespace crdbrd::station
