#pragma once
/// \file atomic_file.hpp
/// Every output file crdbrd writes goes through here: a temporary file in the same directory,
/// fsync, then a rename over the target, so a reader never sees half a file.
#include <string>

namespace crdbrd {
/// Writes `contents` to `path` atomically. Throws Error(write_failed) naming the path and the
/// system's reason.
void write_file_atomically(const std::string& path, const std::string& contents);
}  // namespace crdbrd
