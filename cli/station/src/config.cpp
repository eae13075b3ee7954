// The station's config file: strict JSON (unknown fields are errors, so a typo is not ignored).
#include "crdbrd/station/config.hpp"

#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "crdbrd/device/profile.hpp"
#include "crdbrd/device/transport.hpp"
#include "crdbrd/planner/error.hpp"

namespace crdbrd::station {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct Parser {
  std::string source;

  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw Error(ExitCode::bad_format, source + ": " + field + ": " + what);
  }

  void only(const json& obj, const std::string& where, const std::set<std::string>& known) const {
    if (!obj.is_object()) fail(where.empty() ? "(top level)" : where, "must be an object");
    for (const auto& [k, v] : obj.items())
      if (!known.count(k)) {
        std::string list;
        for (const auto& n : known) list += (list.empty() ? "" : ", ") + n;
        fail(where.empty() ? k : where + "." + k, "unknown field (known: " + list + ")");
      }
  }

  std::string text(const json& obj, const std::string& key, const std::string& field, const std::string& fallback,
                   bool required = false) const {
    if (!obj.contains(key)) {
      if (required) fail(field, "is required");
      return fallback;
    }
    const json& v = obj.at(key);
    if (!v.is_string()) fail(field, "must be a string");
    if (v.get<std::string>().empty()) fail(field, "must not be empty");
    return v.get<std::string>();
  }

  double number(const json& obj, const std::string& key, const std::string& field, double fallback, double min,
                double max) const {
    if (!obj.contains(key)) return fallback;
    const json& v = obj.at(key);
    if (!v.is_number()) fail(field, "must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < min || x > max) {
      std::ostringstream s;
      s << "must be between " << min << " and " << max << ", got " << v.dump();
      fail(field, s.str());
    }
    return x;
  }

  /// A whole number within [min, max].
  double whole(const json& obj, const std::string& key, const std::string& field, double fallback, double min,
               double max) const {
    const double x = number(obj, key, field, fallback, min, max);
    if (std::floor(x) != x) fail(field, "must be a whole number, got " + obj.at(key).dump());
    return x;
  }

  bool flag(const json& obj, const std::string& key, const std::string& field, bool fallback) const {
    if (!obj.contains(key)) return fallback;
    if (!obj.at(key).is_boolean()) fail(field, "must be true or false");
    return obj.at(key).get<bool>();
  }
};

bool valid_machine_name(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) return false;
  return true;
}

/// A DNS name: labels of letters, digits and '-', joined by dots; at most 253 characters.
bool valid_host_name(const std::string& s) {
  if (s.empty() || s.size() > 253 || s.front() == '.' || s.back() == '.' || s.find("..") != std::string::npos) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.')) return false;
  return true;
}

/// Splits HOST:PORT ([V6]:PORT too); false when malformed.
bool split_listen(const std::string& s, std::string& host, int& port) {
  std::size_t colon;
  if (!s.empty() && s[0] == '[') {
    const std::size_t close = s.find(']');
    if (close == std::string::npos || close + 1 >= s.size() || s[close + 1] != ':') return false;
    host = s.substr(1, close - 1);
    colon = close + 1;
  } else {
    colon = s.rfind(':');
    if (colon == std::string::npos || colon == 0) return false;
    host = s.substr(0, colon);
    if (host.find(':') != std::string::npos) return false;
  }
  const std::string p = s.substr(colon + 1);
  if (p.empty() || p.size() > 5 || p.find_first_not_of("0123456789") != std::string::npos) return false;
  port = std::stoi(p);
  return port <= 65535 && !host.empty();
}

}  // namespace

std::string Config::host() const {
  std::string h;
  int p = 0;
  split_listen(listen, h, p);
  return h;
}

unsigned short Config::port() const {
  std::string h;
  int p = 0;
  split_listen(listen, h, p);
  return static_cast<unsigned short>(p);
}

bool Config::loopback() const {
  const std::string h = host();
  return h == "localhost" || h == "::1" || h.rfind("127.", 0) == 0;
}

const MachineConfig* Config::machine(const std::string& name) const {
  for (const auto& m : machines)
    if (m.name == name) return &m;
  return nullptr;
}

Config parse_config(const std::string& text, const std::string& source, const std::string& base_dir) {
  const Parser p{source};
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw Error(ExitCode::bad_format, source + ": not valid JSON: " + e.what());
  }
  p.only(j, "", {"listen", "data_dir", "machines", "hosts", "limits", "workers", "require_token"});
  Config c;
  c.listen = p.text(j, "listen", "listen", c.listen);
  {
    std::string h;
    int port = 0;
    if (!split_listen(c.listen, h, port)) p.fail("listen", "must be HOST:PORT, e.g. 127.0.0.1:8040, got " + c.listen);
  }
  c.data_dir = p.text(j, "data_dir", "data_dir", c.data_dir);
  if (!base_dir.empty() && fs::path(c.data_dir).is_relative()) c.data_dir = (fs::path(base_dir) / c.data_dir).lexically_normal().string();
  c.workers = static_cast<int>(p.whole(j, "workers", "workers", c.workers, 1, 64));
  if (j.contains("hosts")) {
    if (!j["hosts"].is_array()) p.fail("hosts", "must be an array of host names, e.g. [\"workshop.local\"]");
    std::size_t i = 0;
    for (const json& h : j["hosts"]) {
      const std::string where = "hosts[" + std::to_string(i++) + "]";
      if (!h.is_string() || !valid_host_name(h.get<std::string>()))
        p.fail(where, "must be a host name of letters, digits, '-' and '.', e.g. \"workshop.local\"");
      std::string name = h.get<std::string>();
      for (char& ch : name) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      c.hosts.push_back(name);
    }
  }
  c.require_token = p.flag(j, "require_token", "require_token", false);
  if (j.contains("limits")) {
    const json& l = j["limits"];
    p.only(l, "limits", {"upload_bytes", "triangles", "plan_seconds", "plan_memory_bytes", "connections",
                         "idle_seconds", "queued_jobs", "data_bytes"});
    c.limits.upload_bytes = static_cast<std::uint64_t>(
        p.number(l, "upload_bytes", "limits.upload_bytes", static_cast<double>(c.limits.upload_bytes), 1024, 4.0e9));
    c.limits.triangles = static_cast<std::uint64_t>(
        p.number(l, "triangles", "limits.triangles", static_cast<double>(c.limits.triangles), 4, 1.0e9));
    c.limits.plan_seconds = p.number(l, "plan_seconds", "limits.plan_seconds", c.limits.plan_seconds, 1, 86400);
    c.limits.plan_memory_bytes = static_cast<std::uint64_t>(p.number(
        l, "plan_memory_bytes", "limits.plan_memory_bytes", static_cast<double>(c.limits.plan_memory_bytes), 256.0 * (1 << 20), 1.0e12));
    c.limits.connections = static_cast<int>(p.whole(l, "connections", "limits.connections", c.limits.connections, 4, 10000));
    c.limits.idle_seconds = p.number(l, "idle_seconds", "limits.idle_seconds", c.limits.idle_seconds, 1, 3600);
    c.limits.queued_jobs = static_cast<int>(p.whole(l, "queued_jobs", "limits.queued_jobs", c.limits.queued_jobs, 1, 1000000));
    c.limits.data_bytes = static_cast<std::uint64_t>(
        p.number(l, "data_bytes", "limits.data_bytes", static_cast<double>(c.limits.data_bytes), 1 << 20, 1.0e15));
  }
  if (j.contains("machines")) {
    if (!j["machines"].is_array()) p.fail("machines", "must be an array of {name, device, profile}");
    std::size_t i = 0;
    for (const json& m : j["machines"]) {
      const std::string where = "machines[" + std::to_string(i++) + "]";
      p.only(m, where, {"name", "device", "profile", "sim_time_scale"});
      MachineConfig mc;
      mc.name = p.text(m, "name", where + ".name", "", true);
      if (!valid_machine_name(mc.name)) p.fail(where + ".name", "use letters, digits, - and _ (at most 64), got " + mc.name);
      if (c.machine(mc.name)) p.fail(where + ".name", "a second machine named " + mc.name);
      mc.device = p.text(m, "device", where + ".device", "", true);
      try {
        device::parse_device_uri(mc.device);
      } catch (const Error& e) {
        p.fail(where + ".device", e.what());
      }
      mc.profile = p.text(m, "profile", where + ".profile", "");
      if (!mc.profile.empty()) {
        if (!base_dir.empty() && mc.profile.find('/') != std::string::npos && fs::path(mc.profile).is_relative())
          mc.profile = (fs::path(base_dir) / mc.profile).lexically_normal().string();
        try {
          device::find_profile(mc.profile);
        } catch (const Error& e) {
          p.fail(where + ".profile", e.what());
        }
      }
      mc.sim_time_scale = p.number(m, "sim_time_scale", where + ".sim_time_scale", 1, 0.001, 1e7);
      c.machines.push_back(std::move(mc));
    }
  }
  return c;
}

Config load_config(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ExitCode::file_unreadable, path + ": cannot read the station config");
  std::stringstream ss;
  ss << in.rdbuf();
  const fs::path parent = fs::absolute(path).parent_path();
  return parse_config(ss.str(), path, parent.string());
}

}  // namespace crdbrd::station
