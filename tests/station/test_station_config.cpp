// The station's config file: defaults, every field, and errors that name the file and the field.
#include <gtest/gtest.h>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/station/config.hpp"
#include "station_support.hpp"

namespace {

using namespace crdbrd;
using namespace crdbrd::station;

std::string error_of(const std::string& text) {
  try {
    parse_config(text, "station.json");
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::bad_format);
    return e.what();
  }
  ADD_FAILURE() << "no error for " << text;
  return "";
}

TEST(StationConfig, DefaultsAndEveryField) {
  const Config d = parse_config("{}", "station.json");
  EXPECT_EQ(d.listen, "127.0.0.1:8040");
  EXPECT_EQ(d.host(), "127.0.0.1");
  EXPECT_EQ(d.port(), 8040);
  EXPECT_TRUE(d.loopback());
  EXPECT_FALSE(d.token_required());
  EXPECT_EQ(d.data_dir, "./station-data");
  EXPECT_EQ(d.limits.upload_bytes, 64ull << 20);
  EXPECT_EQ(d.limits.triangles, 2000000u);
  EXPECT_EQ(d.limits.plan_seconds, 300);
  EXPECT_EQ(d.workers, 1);
  EXPECT_TRUE(d.machines.empty());

  const Config c = parse_config(R"({
    "listen": "0.0.0.0:9000", "data_dir": "data", "workers": 2, "require_token": true,
    "limits": {"upload_bytes": 1048576, "triangles": 1000, "plan_seconds": 30},
    "machines": [
      {"name": "laser-1", "device": "sim:grbl", "profile": "grbl-co2-600", "sim_time_scale": 200},
      {"name": "plotter", "device": "hpgl:serial:/dev/ttyS0?baud=9600"}]})",
                                "station.json", "/srv/station");
  EXPECT_EQ(c.port(), 9000);
  EXPECT_FALSE(c.loopback());
  EXPECT_TRUE(c.token_required());
  EXPECT_EQ(c.data_dir, "/srv/station/data");
  EXPECT_EQ(c.workers, 2);
  EXPECT_EQ(c.limits.upload_bytes, 1048576u);
  EXPECT_EQ(c.limits.triangles, 1000u);
  EXPECT_EQ(c.limits.plan_seconds, 30);
  ASSERT_EQ(c.machines.size(), 2u);
  EXPECT_EQ(c.machines[0].name, "laser-1");
  EXPECT_EQ(c.machines[0].profile, "grbl-co2-600");
  EXPECT_EQ(c.machines[0].sim_time_scale, 200);
  EXPECT_EQ(c.machines[1].profile, "");
  ASSERT_NE(c.machine("plotter"), nullptr);
  EXPECT_EQ(c.machine("nope"), nullptr);
  EXPECT_TRUE(parse_config(R"({"listen": "[::1]:80"})", "s").loopback());
  EXPECT_TRUE(parse_config(R"({"listen": "localhost:0"})", "s").loopback());
}

TEST(StationConfig, ErrorsNameTheFileAndTheField) {
  auto has = [](const std::string& msg, const std::string& part) {
    EXPECT_NE(msg.find(part), std::string::npos) << msg;
    EXPECT_NE(msg.find("station.json"), std::string::npos) << msg;
  };
  has(error_of("{"), "not valid JSON");
  has(error_of("[]"), "must be an object");
  has(error_of(R"({"listne": "x"})"), "listne: unknown field");
  has(error_of(R"({"listen": "8040"})"), "listen: must be HOST:PORT");
  has(error_of(R"({"listen": "127.0.0.1:70000"})"), "listen");
  has(error_of(R"({"listen": 8040})"), "listen: must be a string");
  has(error_of(R"({"workers": 0})"), "workers: must be between");
  has(error_of(R"({"workers": 1.5})"), "workers: must be a whole number");
  has(error_of(R"({"require_token": "yes"})"), "require_token: must be true or false");
  has(error_of(R"({"limits": {"upload": 5}})"), "limits.upload: unknown field");
  has(error_of(R"({"limits": {"triangles": -1}})"), "limits.triangles: must be between");
  has(error_of(R"({"limits": {"plan_seconds": "10"}})"), "limits.plan_seconds: must be a number");
  has(error_of(R"({"machines": {}})"), "machines: must be an array");
  has(error_of(R"({"machines": [{"device": "sim:grbl"}]})"), "machines[0].name: is required");
  has(error_of(R"({"machines": [{"name": "a b", "device": "sim:grbl"}]})"), "machines[0].name: use letters");
  has(error_of(R"({"machines": [{"name": "a", "device": "sim:grbl"}, {"name": "a", "device": "sim:grbl"}]})"),
      "machines[1].name: a second machine");
  has(error_of(R"({"machines": [{"name": "a", "device": "bogus:thing"}]})"), "machines[0].device");
  has(error_of(R"({"machines": [{"name": "a", "device": "sim:grbl", "profile": "no-such-profile"}]})"),
      "machines[0].profile");
  has(error_of(R"({"machines": [{"name": "a", "device": "sim:grbl", "colour": "red"}]})"),
      "machines[0].colour: unknown field");
}

TEST(StationConfig, LoadConfigReadsTheFileAndResolvesDataDirBesideIt) {
  station_test::Scratch s;
  const auto path = s.dir() / "station.json";
  std::ofstream(path) << R"({"data_dir": "d", "machines": [{"name": "m", "device": "sim:grbl"}]})";
  const Config c = load_config(path.string());
  EXPECT_EQ(std::filesystem::path(c.data_dir), (s.dir() / "d").lexically_normal());
  try {
    load_config((s.dir() / "missing.json").string());
    ADD_FAILURE() << "no error for a missing file";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::file_unreadable);
    EXPECT_NE(std::string(e.what()).find("missing.json"), std::string::npos);
  }
}

}  // namespace
