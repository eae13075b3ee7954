// The station's token file.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/station/station.hpp"

namespace crdbrd::station {

namespace fs = std::filesystem;

std::string load_or_create_token(const std::string& data_dir) {
  fs::create_directories(data_dir);
  const fs::path path = fs::path(data_dir) / "token";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd >= 0) {
    std::random_device rd;
    static const char* hex = "0123456789abcdef";
    std::string token;
    for (int i = 0; i < 32; ++i) {
      const unsigned v = rd() & 0xff;
      token += hex[v >> 4];
      token += hex[v & 15];
    }
    const std::string line = token + "\n";
    const bool ok = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()) && ::fsync(fd) == 0;
    ::close(fd);
    if (!ok) throw Error(ExitCode::write_failed, path.string() + ": cannot write the station's token");
    return token;
  }
  ::chmod(path.c_str(), 0600);  // whoever made it, it stays private
  std::ifstream in(path);
  std::string token;
  if (!in || !(in >> token) || token.size() < 16)
    throw Error(ExitCode::file_unreadable,
                path.string() + ": cannot read the station's token (delete the file to make a new one)");
  return token;
}

}  // namespace crdbrd::station
