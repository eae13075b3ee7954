#pragma once
// Shared by the mesh-file tests (test_mesh_*.cpp): a fixture with a fresh temporary folder to
// write mesh files into, and the few checks they all make on load_mesh's errors and warnings.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"

namespace crdbrd::mesh_test {

/// A test with its own folder under /tmp (short, so a socket's path fits in sockaddr_un's 108
/// bytes), removed afterwards with whatever permissions a test left on it.
class MeshFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = "/tmp/crdbrd_mesh_XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::permissions(dir_, fs::perms::owner_all, ec);
    for (const auto& e : fs::directory_iterator(dir_, ec)) fs::permissions(e.path(), fs::perms::owner_all, ec);
    fs::remove_all(dir_, ec);
  }
  /// Writes `content` to `name` in the folder; its path.
  std::string write(const std::string& name, const std::string& content) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << content;
    return path;
  }
  std::string at(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

/// Coordinates as in the file: no centring, no scaling.
inline MeshLoadOptions in_file_units() {
  MeshLoadOptions o;
  o.center = false;
  return o;
}

/// The message of the crdbrd::Error (with `code`, naming the file) that loading `path` throws;
/// "" and a test failure when it loads or throws something else.
inline std::string load_error(const std::string& path, ExitCode code, const MeshLoadOptions& options = in_file_units()) {
  try {
    load_mesh(path, options);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    const std::string msg = e.what();
    EXPECT_NE(msg.find(std::filesystem::path(path).filename().string()), std::string::npos)
        << "message does not name the file: " << msg;
    return msg;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a crdbrd::Error: " << e.what();
    return {};
  }
  ADD_FAILURE() << path << " loaded without error";
  return {};
}

/// Whether one of the report's warnings contains `phrase`.
inline bool has_warning(const MeshReport& r, const std::string& phrase) {
  for (const auto& w : r.warnings)
    if (w.find(phrase) != std::string::npos) return true;
  return false;
}

}  // namespace crdbrd::mesh_test
