// The design editor's HTTP API from the outside (issue 19, docs/editor.md): `crdbrd edit
// elephant.off --grid 4 --port 0` in a child process, its URL read from its stdout, then plain
// HTTP over POSIX sockets (tests/station/load_driver.hpp: no Beast, written apart from the
// server). What the editor answers is checked against what does not share its code path:
//  * the mesh's counts against the OFF file's header;
//  * a plan's pieces and area against `crdbrd plan --grid 0 --planes-file OUT/planes.txt` (the
//    saved planes, and the very command /api/save answers);
//  * the saved design against the independent assembly check (tests/assembly);
//  * the preview against the PDF signature.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <thread>

#include "../station/load_driver.hpp"
#include "assembly_check.hpp"
#include "editor_process.hpp"

namespace {

namespace fs = std::filesystem;
using crdbrd::station_load::Client;
using crdbrd::station_load::Response;
using nlohmann::json;

using crdbrd::editor_test::crdbrd_bin;
using crdbrd::editor_test::EditorProcess;
using crdbrd::test_support::run_capture;

fs::path mesh_path() {
  return fs::path(crdbrd::station_load::env_or("CRDBRD_TEST_DATA", CRDBRD_TEST_DATA_DEFAULT)) / "elephant.off";
}
std::string slurp(const fs::path& p) { return crdbrd::station_load::slurp_file(p); }

fs::path scratch_dir(const std::string& name) {
  std::string t = (fs::temp_directory_path() / ("crdbrd_editor_" + name + "_XXXXXX")).string();
  if (!::mkdtemp(t.data())) throw std::runtime_error("mkdtemp");
  return t;
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

/// The one editor of the suite (starting one takes a moment): elephant.off, --grid 4.
class EditorApi : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(scratch_dir("api"));
    editor_ = new EditorProcess(*dir_ / "editor",
                                {mesh_path().string(), "--grid", "4", "-o", (*dir_ / "out").string(), "--port", "0"});
  }
  static void TearDownTestSuite() {
    delete editor_;
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
  }
  void SetUp() override {
    ASSERT_GT(editor_->port(), 0) << "the editor did not come up:\n" << editor_->out() << editor_->err();
  }

  static int port() { return editor_->port(); }
  static fs::path out_dir() { return *dir_ / "out"; }

  /// A POST as the page sends it.
  static Response post(const std::string& target, const json& body) {
    Client c(port());
    c.set_client_header("editor");
    return c.request("POST", target, body.dump(), "application/json");
  }
  static json session() {
    Client c(port());
    const Response r = c.request("GET", "/api/session");
    EXPECT_EQ(r.status, 200) << r.body;
    return json::parse(r.body);
  }
  static json plan_request(long long revision, const json& planes) {
    return {{"revision", revision}, {"planes", planes}, {"first_plane", -1}, {"thickness_mm", 3},
            {"clearance_mm", 0}, {"min_connection_mm", 0}};
  }
  /// Plans `planes`, expecting a 200 for `revision`.
  static json plan(long long revision, const json& planes) {
    const Response r = post("/api/plan", plan_request(revision, planes));
    EXPECT_EQ(r.status, 200) << r.body;
    return r.status == 200 ? json::parse(r.body) : json::object();
  }

  /// `crdbrd plan` on the saved planes: the design it writes.
  static json plan_saved_planes(const std::string& name) {
    const fs::path design = *dir_ / (name + ".json");
    int code = -1;
    const std::string log = run_capture(quoted(crdbrd_bin()) + " plan " + quoted(mesh_path().string()) +
                                            " --grid 0 --planes-file " + quoted((out_dir() / "planes.txt").string()) +
                                            " --thickness 3 -q -o " + quoted(design.string()) + " 2>&1",
                                        code);
    EXPECT_EQ(code, 0) << log;
    return code == 0 ? json::parse(slurp(design)) : json::object();
  }

  static fs::path* dir_;
  static EditorProcess* editor_;
};

fs::path* EditorApi::dir_ = nullptr;
EditorProcess* EditorApi::editor_ = nullptr;

double inserted_area(const json& design) { return design.at("stats").at("inserted_area_mm2").get<double>(); }

TEST_F(EditorApi, SessionAndMeshDescribeTheLoadedMesh) {
  // The OFF file's own header: "OFF", then "V F E".
  std::ifstream off(mesh_path());
  std::string magic;
  std::size_t file_v = 0, file_t = 0, file_e = 0;
  off >> magic >> file_v >> file_t >> file_e;
  ASSERT_EQ(magic, "OFF");

  const json s = session();
  EXPECT_EQ(s["mesh"]["name"], "elephant.off");
  EXPECT_EQ(s["mesh"]["triangles"].get<std::size_t>(), file_t);
  EXPECT_EQ(s["planes"].size(), 12u) << "--grid 4: four planes on each axis";
  EXPECT_EQ(s["first_plane"], -1);
  EXPECT_EQ(s["station"], false);
  EXPECT_EQ(s["options"]["thickness_mm"].get<double>(), 3.0);
  EXPECT_EQ(fs::path(s["output"].get<std::string>()), fs::weakly_canonical(out_dir()));
  // --size 200 (the default): the largest side of the bounding box is 200 mm.
  const json& lo = s["mesh"]["bounds"]["min"];
  const json& hi = s["mesh"]["bounds"]["max"];
  double largest = 0;
  for (int i = 0; i < 3; ++i) largest = std::max(largest, hi[i].get<double>() - lo[i].get<double>());
  EXPECT_NEAR(largest, 200.0, 1e-6);

  Client c(port());
  const Response m = c.request("GET", "/api/mesh");
  ASSERT_EQ(m.status, 200);
  ASSERT_GE(m.body.size(), 8u);
  std::uint32_t v = 0, t = 0;
  std::memcpy(&v, m.body.data(), 4);
  std::memcpy(&t, m.body.data() + 4, 4);
  EXPECT_EQ(v, file_v);
  EXPECT_EQ(t, file_t);
  ASSERT_EQ(m.body.size(), 8 + 12 * std::size_t{v} + 12 * std::size_t{t});
  const char* pos = m.body.data() + 8;
  for (std::uint32_t i = 0; i < v; ++i)
    for (int k = 0; k < 3; ++k) {
      float x = 0;
      std::memcpy(&x, pos + 12 * i + 4 * k, 4);
      ASSERT_GE(x, lo[k].get<double>() - 1e-3);
      ASSERT_LE(x, hi[k].get<double>() + 1e-3);
    }
  const char* idx = pos + 12 * std::size_t{v};
  for (std::uint32_t i = 0; i < 3 * t; ++i) {
    std::uint32_t k = 0;
    std::memcpy(&k, idx + 4 * i, 4);
    ASSERT_LT(k, v);
  }

  // The page's files, and three.js as the page imports it.
  for (const char* file : {"/", "/editor.js", "/editor.css", "/three.module.js", "/three.core.js", "/OrbitControls.js"}) {
    const Response r = c.request("GET", file);
    EXPECT_EQ(r.status, 200) << file;
    EXPECT_GT(r.body.size(), 100u) << file;
  }
}

TEST_F(EditorApi, PlanEqualsCrdbrdPlanOnTheSavedPlanes) {
  const json planes = session()["planes"];
  const json p = plan(1, planes);
  ASSERT_FALSE(p.empty());
  EXPECT_EQ(p["revision"], 1);
  EXPECT_EQ(p["planes"].size(), planes.size()) << "one report per request plane";
  const std::size_t pieces = p["pieces"].size();
  EXPECT_EQ(p["totals"]["pieces"].get<std::size_t>(), pieces);
  EXPECT_GT(pieces, 3u);

  const Response saved = post("/api/save", json::object());
  ASSERT_EQ(saved.status, 200) << saved.body;
  const json s = json::parse(saved.body);
  EXPECT_EQ(s["revision"], 1);
  EXPECT_EQ(fs::path(s["planes_file"].get<std::string>()), fs::weakly_canonical(out_dir() / "planes.txt"));

  const json design = plan_saved_planes("replanned");
  ASSERT_FALSE(design.empty());
  EXPECT_EQ(design["pieces"].size(), pieces);
  EXPECT_DOUBLE_EQ(inserted_area(design), p["totals"]["inserted_area_mm2"].get<double>());
  double sum = 0;
  for (const auto& piece : p["pieces"]) sum += piece["area_mm2"].get<double>();
  EXPECT_NEAR(sum, p["totals"]["inserted_area_mm2"].get<double>(), 1e-6 * sum);

  // The command /api/save answers, with its -o sent elsewhere, writes the same design.
  std::string command = s["command"].get<std::string>();
  const std::size_t o = command.rfind(" -o ");
  ASSERT_NE(o, std::string::npos) << command;
  EXPECT_EQ(command.rfind("crdbrd plan ", 0), 0u) << command;
  const fs::path again = *dir_ / "command.json";
  command = quoted(crdbrd_bin()) + command.substr(6, o - 6) + " -q -o " + quoted(again.string()) + " 2>&1";
  int code = -1;
  const std::string log = run_capture(command, code);
  ASSERT_EQ(code, 0) << command << "\n" << log;
  const json by_command = json::parse(slurp(again));
  EXPECT_EQ(by_command["pieces"].size(), pieces);
  EXPECT_DOUBLE_EQ(inserted_area(by_command), inserted_area(design));
}

TEST_F(EditorApi, PlanWithAnAddedPlane) {
  json planes = session()["planes"];
  planes.push_back({{"normal", {1, 1, 1}}, {"offset", 5}});  // not unit length: the editor normalises it
  const json p = plan(2, planes);
  ASSERT_FALSE(p.empty());
  ASSERT_EQ(p["planes"].size(), 13u);
  int per_plane = 0;
  double kept = 0;
  for (const auto& r : p["planes"]) {
    per_plane += r["pieces"].get<int>();
    kept += r["kept_area_mm2"].get<double>();
  }
  EXPECT_EQ(per_plane, p["totals"]["pieces"].get<int>());
  EXPECT_NEAR(kept, p["totals"]["inserted_area_mm2"].get<double>(), 1e-6 * kept);
  for (const auto& piece : p["pieces"]) {
    EXPECT_GE(piece["plane"].get<int>(), 0);
    EXPECT_LT(piece["plane"].get<int>(), 13);
    EXPECT_GE(piece["outline"].size(), 3u);
  }
  ASSERT_EQ(post("/api/save", json::object()).status, 200);
  std::ifstream in(out_dir() / "planes.txt");
  int lines = 0;
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') ++lines;
  EXPECT_EQ(lines, 13);
  const json design = plan_saved_planes("added");
  EXPECT_EQ(design["pieces"].size(), p["pieces"].size());
  EXPECT_DOUBLE_EQ(inserted_area(design), p["totals"]["inserted_area_mm2"].get<double>());
}

TEST_F(EditorApi, TheFirstPlaneGivesTheFirstPieceAndTheCommandKeepsIt) {
  const json planes = session()["planes"];
  json req = plan_request(20, planes);
  req["first_plane"] = 6;
  const Response r = post("/api/plan", req);
  ASSERT_EQ(r.status, 200) << r.body;
  const json p = json::parse(r.body);
  ASSERT_FALSE(p["pieces"].empty());
  const json& first = p["pieces"][0];
  EXPECT_EQ(first["step"], 1);
  EXPECT_TRUE(first["pivot"].is_null());
  EXPECT_EQ(first["plane"], 6);
  const Response saved = post("/api/save", json::object());
  ASSERT_EQ(saved.status, 200);
  std::string command = json::parse(saved.body)["command"];
  EXPECT_NE(command.find(" --first-plane 7"), std::string::npos) << command;
  const std::size_t o = command.rfind(" -o ");
  const fs::path again = *dir_ / "first.json";
  command = quoted(crdbrd_bin()) + command.substr(6, o - 6) + " -q -o " + quoted(again.string()) + " 2>&1";
  int code = -1;
  const std::string log = run_capture(command, code);
  ASSERT_EQ(code, 0) << command << "\n" << log;
  const json d = json::parse(slurp(again));
  EXPECT_EQ(d["pieces"].size(), p["pieces"].size());
  EXPECT_EQ(d["first_plane"], 6);
  EXPECT_DOUBLE_EQ(inserted_area(d), p["totals"]["inserted_area_mm2"].get<double>());
}

TEST_F(EditorApi, ANewerPlanMakesTheOlderStaleNeverAnotherRevision) {
  // A heavier plan (8 planes a side), then at once a second: the first is cancelled (409 stale)
  // or had finished; each answer carries its own revision.
  Client c(port());
  c.set_client_header("editor");
  const Response grid = c.request("POST", "/api/start", json{{"from", "grid"}, {"n", 8}}.dump(), "application/json");
  ASSERT_EQ(grid.status, 200) << grid.body;
  const json heavy = json::parse(grid.body)["planes"];
  ASSERT_EQ(heavy.size(), 24u);
  const json light = session()["planes"];
  Response first, second;
  std::thread t([&] { first = post("/api/plan", plan_request(100, heavy)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(30));  // (not an assertion: either order is right)
  second = post("/api/plan", plan_request(101, light));
  t.join();
  ASSERT_EQ(second.status, 200) << second.body;
  EXPECT_EQ(json::parse(second.body)["revision"], 101);
  ASSERT_TRUE(first.status == 200 || first.status == 409) << first.status << " " << first.body;
  const json f = json::parse(first.body);
  EXPECT_EQ(f["revision"], 100);
  if (first.status == 409) {
    EXPECT_EQ(f["stale"], true);
  }
  // The last plan is what is saved.
  const Response saved = post("/api/save", json::object());
  ASSERT_EQ(saved.status, 200);
  EXPECT_EQ(json::parse(saved.body)["revision"], 101);
}

TEST_F(EditorApi, BadInputIs400WithAMessageAndTheEditorGoesOn) {
  const json planes = session()["planes"];
  Client c(port());
  c.set_client_header("editor");
  auto expect_400 = [&](const std::string& body, const std::string& says) {
    const Response r = c.request("POST", "/api/plan", body, "application/json");
    EXPECT_EQ(r.status, 400) << body << " -> " << r.body;
    const json j = json::parse(r.body, nullptr, false);
    ASSERT_TRUE(j.is_object() && j.contains("error")) << r.body;
    EXPECT_NE(j["error"].get<std::string>().find(says), std::string::npos) << j["error"];
  };
  expect_400(R"({"revision":3,"planes":[{"normal":[NaN,0,1],"offset":0}]})", "JSON");
  expect_400(R"({"revision":3,"planes":[{"normal":[null,0,1],"offset":0}]})", "planes[0].normal");
  expect_400(R"({"revision":3,"planes":[{"normal":[0,0,0],"offset":0}]})", "zero");
  expect_400(R"({"revision":3,"planes":[{"normal":[0,0,1],"offset":"5"}]})", "planes[0].offset");
  expect_400(R"({"revision":3,"planes":[{"normal":[0,0,1],"offset":1e999}]})", "");
  json zero_thickness = plan_request(3, planes);
  zero_thickness["thickness_mm"] = 0;
  expect_400(zero_thickness.dump(), "thickness_mm");
  expect_400(R"({"revision":3,"planes":[]})", "planes");
  expect_400(std::string(100, '[') + std::string(100, ']'), "nested");
  // A plane that cuts nothing: the planner's own refusal, still a 400.
  expect_400(json(plan_request(3, json::array({{{"normal", {0, 0, 1}}, {"offset", 5000}}}))).dump(), "");

  const Response big = c.request("POST", "/api/plan", std::string(2 << 20, ' '), "application/json");
  EXPECT_EQ(big.status, 413);
  Client c2(port());
  c2.set_client_header("editor");
  const Response text = c2.request("POST", "/api/plan", plan_request(3, planes).dump(), "text/plain");
  EXPECT_EQ(text.status, 415) << text.body;
  const Response unknown = c2.request("GET", "/api/nothing");
  EXPECT_EQ(unknown.status, 404);
  const Response explain = c2.request("POST", "/api/explain", R"({"plane":-1})", "application/json");
  EXPECT_TRUE(explain.status == 400 || explain.status == 409) << explain.body;

  const json p = plan(4, planes);
  EXPECT_EQ(p["revision"], 4) << "the editor plans on after bad requests";
}

TEST_F(EditorApi, RefusesAnotherHostAndRequestsOfOtherSites) {
  const std::string body = plan_request(5, session()["planes"]).dump();
  {
    Client c(port());
    c.set_host_header("rebound.example:" + std::to_string(port()));
    const Response r = c.request("GET", "/api/session");
    EXPECT_EQ(r.status, 421) << r.body;
  }
  {
    Client c(port());
    c.set_host_header("127.0.0.1:" + std::to_string(port() + 1));
    EXPECT_EQ(c.request("GET", "/api/session").status, 421);
  }
  {
    Client c(port());
    c.set_host_header("localhost:" + std::to_string(port()));
    EXPECT_EQ(c.request("GET", "/api/session").status, 200);
  }
  {
    Client c(port());
    c.set_client_header("");
    const Response r = c.request("POST", "/api/plan", body, "application/json");
    EXPECT_EQ(r.status, 403) << r.body;
    EXPECT_NE(r.body.find("X-Crdbrd-Client"), std::string::npos);
  }
  {
    Client c(port());
    c.set_client_header("editor");
    c.set_extra_headers("Origin: http://evil.example\r\n");
    EXPECT_EQ(c.request("POST", "/api/save", "{}", "application/json").status, 403);
  }
  {
    Client c(port());
    EXPECT_EQ(c.request("OPTIONS", "/api/plan").status, 405);
  }
  {  // the page's own origin is fine
    Client c(port());
    c.set_client_header("editor");
    c.set_extra_headers("Origin: http://127.0.0.1:" + std::to_string(port()) + "\r\n");
    EXPECT_EQ(c.request("POST", "/api/plan", body, "application/json").status, 200);
  }
}

TEST_F(EditorApi, TheSavedDesignPassesTheIndependentAssemblyCheck) {
  const json p = plan(6, session()["planes"]);
  ASSERT_FALSE(p.empty());
  const Response saved = post("/api/save", json::object());
  ASSERT_EQ(saved.status, 200) << saved.body;
  const json s = json::parse(saved.body);
  const std::string design = s["design"];
  EXPECT_EQ(fs::path(design), fs::weakly_canonical(out_dir() / "design.json"));
  const json d = json::parse(slurp(design));
  EXPECT_EQ(d["pieces"].size(), p["pieces"].size());
  EXPECT_EQ(d["planes"].size(), 12u) << "the design records its planes";
  EXPECT_EQ(d["source"]["triangles"], session()["mesh"]["triangles"]);
  const assembly_check::Result r = assembly_check::check_design_file(design, mesh_path().string());
  EXPECT_TRUE(r.ok) << assembly_check::report(r);
  EXPECT_TRUE(r.mesh_checked);
}

TEST_F(EditorApi, LayoutWritesTheJobAndServesItsPreview) {
  ASSERT_FALSE(plan(7, session()["planes"]).empty());
  const Response r = post("/api/layout", {{"sheet", "600x400"}});
  ASSERT_EQ(r.status, 200) << r.body;
  const json l = json::parse(r.body);
  EXPECT_GE(l["sheets"].get<int>(), 1);
  EXPECT_EQ(l["preview"], "/out/job/preview.pdf");
  EXPECT_TRUE(fs::exists(out_dir() / "job" / "layout.json"));
  Client c(port());
  const Response pdf = c.request("GET", l["preview"].get<std::string>());
  ASSERT_EQ(pdf.status, 200);
  EXPECT_EQ(pdf.body.substr(0, 5), "%PDF-");
  EXPECT_EQ(pdf.body, slurp(out_dir() / "job" / "preview.pdf"));
  EXPECT_EQ(post("/api/layout", {{"sheet", "no-such-sheet"}}).status, 400);
}

TEST_F(EditorApi, OutServesOnlyFilesUnderTheOutputFolder) {
  ASSERT_FALSE(plan(8, session()["planes"]).empty());
  ASSERT_EQ(post("/api/save", json::object()).status, 200);
  Client c(port());
  EXPECT_EQ(c.request("GET", "/out/planes.txt").status, 200);
  const std::string secret = (*dir_ / "secret.txt").string();
  std::ofstream(secret) << "not for the browser\n";
  for (const char* target : {"/out/../secret.txt", "/out/%2e%2e/secret.txt", "/out/job/../../secret.txt",
                             "/out/./planes.txt", "/out/", "/out//etc/passwd", "/out/%2Fetc%2Fpasswd"}) {
    const Response r = c.request("GET", target);
    EXPECT_EQ(r.status, 404) << target << " -> " << r.body;
    EXPECT_EQ(r.body.find("not for the browser"), std::string::npos) << target;
  }
  // A symbolic link in the output folder to a file outside it is not followed.
  const fs::path link = out_dir() / "link.txt";
  fs::remove(link);
  fs::create_symlink(secret, link);
  const Response r = c.request("GET", "/out/link.txt");
  EXPECT_EQ(r.status, 404) << r.body;
  EXPECT_EQ(r.body.find("not for the browser"), std::string::npos);
  fs::remove(link);
}

TEST_F(EditorApi, OpensADesignFileWithItsPlanesAndOptions) {
  const json p = plan(9, session()["planes"]);
  ASSERT_EQ(post("/api/save", json::object()).status, 200);
  const fs::path design = out_dir() / "design.json";
  EditorProcess second(*dir_ / "second", {design.string(), "-o", (*dir_ / "second-out").string(), "--port", "0"});
  ASSERT_GT(second.port(), 0) << second.out() << second.err();
  Client c(second.port());
  const json s = json::parse(c.request("GET", "/api/session").body);
  EXPECT_EQ(s["mesh"]["name"], "elephant.off");
  EXPECT_EQ(s["planes"], json::parse(slurp(design))["planes"]);
  EXPECT_EQ(s["options"]["thickness_mm"].get<double>(), 3.0);
  c.set_client_header("editor");
  const Response r = c.request("POST", "/api/plan", plan_request(1, s["planes"]).dump(), "application/json");
  ASSERT_EQ(r.status, 200) << r.body;
  const json again = json::parse(r.body);
  EXPECT_EQ(again["pieces"].size(), p["pieces"].size());
  EXPECT_DOUBLE_EQ(again["totals"]["inserted_area_mm2"].get<double>(), p["totals"]["inserted_area_mm2"].get<double>());
  EXPECT_EQ(second.stop(), 0) << "SIGTERM ends the editor cleanly";
}

TEST_F(EditorApi, StartErrorsAreClearAndNonZero) {
  {
    EditorProcess missing(*dir_ / "missing", {(*dir_ / "no-such-mesh.off").string(), "--port", "0"});
    EXPECT_EQ(missing.port(), 0);
    EXPECT_NE(missing.exit_code(), 0);
    EXPECT_NE(missing.err().find("no-such-mesh.off"), std::string::npos) << missing.err();
  }
  {
    EditorProcess busy(*dir_ / "busy", {mesh_path().string(), "--port", std::to_string(port())});
    EXPECT_EQ(busy.port(), 0);
    EXPECT_NE(busy.exit_code(), 0);
    EXPECT_NE(busy.err().find("cannot listen"), std::string::npos) << busy.err();
  }
  {
    const fs::path bad = *dir_ / "bad.json";
    std::ofstream(bad) << "{ not a design";
    EditorProcess unreadable(*dir_ / "bad", {bad.string(), "--port", "0"});
    EXPECT_EQ(unreadable.port(), 0);
    EXPECT_NE(unreadable.exit_code(), 0);
    EXPECT_NE(unreadable.err().find("bad.json"), std::string::npos) << unreadable.err();
  }
}

}  // namespace
