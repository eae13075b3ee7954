// The station's token file: DATA_DIR/token, 32 bytes from the kernel's random source as 64 hex
// digits, mode 0600, owned by the station's user. A token file that is a symbolic link, is not a
// regular file, belongs to another user, or holds a weak token is refused, never followed or
// "repaired": whoever can plant such a file must not choose the station's token.
#include <fcntl.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <set>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/station/station.hpp"

namespace crdbrd::station {

namespace fs = std::filesystem;

namespace {

/// 32 bytes (256 bits) from getrandom(2), as 64 lower-case hex digits.
std::string new_token() {
  unsigned char bytes[32];
  std::size_t got = 0;
  while (got < sizeof bytes) {
    const ssize_t n = ::getrandom(bytes + got, sizeof bytes - got, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw Error(ExitCode::write_failed, std::string("cannot make the station's token: getrandom: ") + std::strerror(errno));
    got += static_cast<std::size_t>(n);
  }
  static const char* hex = "0123456789abcdef";
  std::string token;
  for (unsigned char b : bytes) {
    token += hex[b >> 4];
    token += hex[b & 15];
  }
  return token;
}

struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

bool weak_token(const std::string& token) {
  if (token.size() < 32) return true;  // under 128 bits of hex
  for (char c : token)
    if (!std::isxdigit(static_cast<unsigned char>(c))) return true;
  // A made-up token ("0000…", "abab…") has few distinct digits; 32 random ones have ~14.
  return std::set<char>(token.begin(), token.end()).size() < 8;
}

std::string load_or_create_token(const std::string& data_dir) {
  fs::create_directories(data_dir);
  const fs::path path = fs::path(data_dir) / "token";
  const std::string fix = " (delete it: the station makes a new token on its next start)";
  Fd f;
  f.fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (f.fd >= 0) {
    const std::string line = new_token() + "\n";
    const bool ok = ::write(f.fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()) && ::fsync(f.fd) == 0;
    if (!ok) {
      ::unlink(path.c_str());
      throw Error(ExitCode::write_failed, path.string() + ": cannot write the station's token: " + std::strerror(errno));
    }
    return line.substr(0, line.size() - 1);
  }
  if (errno != EEXIST)
    throw Error(ExitCode::write_failed, path.string() + ": cannot make the station's token: " + std::strerror(errno));
  f.fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
  if (f.fd < 0 && errno == ELOOP)
    throw Error(ExitCode::file_unreadable, path.string() + ": is a symbolic link; the station refuses to follow it" + fix);
  if (f.fd < 0)
    throw Error(ExitCode::file_unreadable, path.string() + ": cannot read the station's token: " + std::strerror(errno) + fix);
  struct stat st {};
  if (::fstat(f.fd, &st) != 0 || !S_ISREG(st.st_mode))
    throw Error(ExitCode::file_unreadable, path.string() + ": is not a regular file" + fix);
  if (st.st_uid != ::geteuid())
    throw Error(ExitCode::file_unreadable, path.string() + ": belongs to user " + std::to_string(st.st_uid) +
                                               ", not to the station's user " + std::to_string(::geteuid()) + fix);
  if ((st.st_mode & 077) != 0) ::fchmod(f.fd, 0600);  // the file itself (no path is followed)
  char buf[256];
  const ssize_t n = ::read(f.fd, buf, sizeof buf);
  std::string token(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
  while (!token.empty() && (token.back() == '\n' || token.back() == '\r' || token.back() == ' ')) token.pop_back();
  if (weak_token(token))
    throw Error(ExitCode::file_unreadable,
                path.string() + ": holds no strong token (it needs at least 32 hex digits of random; this one is " +
                    std::to_string(token.size()) + " characters)" + fix);
  return token;
}

}  // namespace crdbrd::station
