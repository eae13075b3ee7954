#include "crdbrd/planner/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "crdbrd/planner/error.hpp"

namespace crdbrd {

void write_file_atomically(const std::string& path, const std::string& contents) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  int saved_errno = 0;  // what failed, before the clean-up's calls can change errno
  auto fail = [&](const std::string& what) {
    throw Error(ExitCode::write_failed, path + ": cannot write (" + what + ": " + std::strerror(saved_errno ? saved_errno : errno) +
                                            "); check that the folder exists, is writable and has room");
  };
  std::string tmpl = (dir / ("." + target.filename().string() + ".XXXXXX")).string();
  int fd = ::mkostemp(tmpl.data(), O_CLOEXEC);  // never inherited by a child process
  if (fd < 0) fail("creating a temporary file");
  const char* p = contents.data();
  std::size_t left = contents.size();
  while (left > 0) {
    ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      saved_errno = errno;
      ::close(fd);
      ::unlink(tmpl.c_str());
      fail("writing");
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  ::fchmod(fd, 0644);
  const bool synced = ::fsync(fd) == 0;
  if (!synced) saved_errno = errno;
  if (::close(fd) != 0 && synced) saved_errno = errno;
  if (saved_errno != 0) {  // the descriptor is closed either way
    ::unlink(tmpl.c_str());
    fail("flushing");
  }
  if (std::rename(tmpl.c_str(), path.c_str()) != 0) {
    saved_errno = errno;
    ::unlink(tmpl.c_str());
    fail("renaming into place");
  }
}

}  // namespace crdbrd
