#pragma once
// Writes a whole file atomically: temp file in the same directory, fsync, rename over the target.
#include <string>

namespace crdbrd::detail {
/// Throws Error(write_failed) naming the path and the system's reason.
void write_file_atomically(const std::string& path, const std::string& contents);
}  // namespace crdbrd::detail
