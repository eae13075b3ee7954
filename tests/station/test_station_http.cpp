// The HTTP API on loopback with a real client: machines, submitting the elephant, its files,
// start to done with live progress on the event stream, the page's files, errors as JSON,
// malformed requests, the upload limit and the token. (What the station refuses to other sites,
// the connection cap and the idle timeouts: test_station_security.cpp.)
#include <gtest/gtest.h>
#include <sys/stat.h>

#include "crdbrd/station/http.hpp"
#include "crdbrd/station/station.hpp"
#include "http_client.hpp"
#include "station_support.hpp"

namespace {

using namespace crdbrd::station;
using namespace station_test;
namespace fs = std::filesystem;

Config config_in(const fs::path& dir) {
  Config c;
  c.data_dir = (dir / "data").string();
  c.worker_executable = crdbrd_bin();
  c.machines.push_back({"laser", "sim:grbl", "grbl-co2-600", 400});
  c.limits.upload_bytes = 1 << 20;
  return c;
}

HttpOptions loopback_any_port(const Config& c) {
  HttpOptions o = http_options(c);
  o.port = 0;
  return o;
}

void expect_error(const Reply& r, int status, const std::string& part = "") {
  EXPECT_EQ(r.status, status) << r.body;
  nlohmann::json j;
  ASSERT_NO_THROW(j = r.json()) << r.body;
  ASSERT_TRUE(j.contains("error")) << r.body;
  EXPECT_NE(j["error"].get<std::string>().find(part), std::string::npos) << r.body;
}

TEST(StationHttp, SubmitFilesStartToDoneWithLiveEvents) {
  Scratch s;
  Station st(config_in(s.dir()));
  HttpServer server(st, loopback_any_port(st.config()));
  const unsigned short port = server.port();
  ASSERT_GT(port, 0);
  EXPECT_EQ(server.url(), "http://127.0.0.1:" + std::to_string(port) + "/");

  Reply r = get(port, "/api/machines");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.headers["Content-Type"], "application/json");
  EXPECT_EQ(r.json()["machines"][0]["name"], "laser");
  EXPECT_EQ(r.json()["machines"][0]["state"], "idle");
  r = get(port, "/");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.headers["Content-Type"], "text/html; charset=utf-8");
  EXPECT_NE(r.body.find("<script src=\"/station.js\""), std::string::npos) << r.body;
  EXPECT_NE(r.body.find("href=\"/station.css\""), std::string::npos) << r.body;
  r = get(port, "/station.js");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.headers["Content-Type"], "text/javascript; charset=utf-8");
  EXPECT_NE(r.body.find("/api/events"), std::string::npos) << "the page follows the event stream";
  EXPECT_NE(r.body.find("\"X-Crdbrd-Client\": \"page\""), std::string::npos) << "the page's requests may change things";
  r = get(port, "/station.css");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.headers["Content-Type"], "text/css; charset=utf-8");
  EXPECT_NE(r.body.find("canvas{"), std::string::npos);

  EventStream events(port);
  const std::string mesh = slurp(mesh_dir() / "elephant.off");
  r = post(port, "/api/jobs?name=elephant.off&grid=4&sheet=600x400&nest-time=1&machine=laser", mesh);
  ASSERT_EQ(r.status, 201) << r.body;
  const std::int64_t id = r.json()["id"];
  EXPECT_EQ(r.json()["name"], "elephant.off");
  EXPECT_EQ(r.json()["options"]["grid"], "4");
  const std::string job = "/api/jobs/" + std::to_string(id);
  ASSERT_TRUE(eventually([&] { return get(port, job).json()["state"] == "ready"; }, 120)) << get(port, job).body;
  r = get(port, job);
  const auto files = r.json()["files"];
  for (const char* f : {"preview.pdf", "layout.json", "sheet-1.png", "sheet-1.svg"})
    EXPECT_NE(std::find(files.begin(), files.end(), f), files.end()) << f << " in " << r.body;
  EXPECT_FALSE(r.json()["events"].empty());
  r = get(port, "/api/jobs");
  ASSERT_EQ(r.json()["jobs"].size(), 1u);

  r = get(port, job + "/files/preview.pdf");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.headers["Content-Type"], "application/pdf");
  EXPECT_EQ(r.body.rfind("%PDF", 0), 0u);
  r = get(port, job + "/files/layout.json");
  EXPECT_NO_THROW(r.json());
  r = get(port, job + "/files/sheet-1.png");
  EXPECT_EQ(r.headers["Content-Type"], "image/png");
  expect_error(get(port, job + "/files/..%2F..%2Fstation.db"), 404);
  expect_error(get(port, job + "/files/../../station.db"), 404);
  expect_error(get(port, job + "/files/cut-state.json"), 404, "yet");

  // Nothing moves until the operator starts it.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(get(port, job).json()["state"], "ready");
  expect_error(post(port, job + "/pause"), 409, "not cutting");
  r = post(port, job + "/start");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.json()["state"], "cutting");
  expect_error(post(port, job + "/start"), 409, "cutting");
  ASSERT_TRUE(eventually([&] { return get(port, job).json()["state"] == "done"; }, 120)) << get(port, job).body;
  EXPECT_EQ(get(port, job + "/files/sim-trace-1.png").status, 200);
  ASSERT_TRUE(eventually([&] { return events.text().find("\"state\":\"done\"") != std::string::npos; }, 10));
  const std::string text = events.text();
  EXPECT_EQ(text.rfind("HTTP/1.1 200 OK\r\n", 0), 0u) << text.substr(0, 200);
  EXPECT_NE(text.find("Content-Type: text/event-stream"), std::string::npos);
  EXPECT_NE(text.find("event: machine\ndata: {"), std::string::npos);
  EXPECT_NE(text.find("event: progress\ndata: {"), std::string::npos);
  EXPECT_NE(text.find("\"state\":\"ready\""), std::string::npos);
  EXPECT_NE(text.find("\"state\":\"cutting\""), std::string::npos);
}

TEST(StationHttp, ErrorsAreJsonAndMalformedRequestsDoNotHurtIt) {
  Scratch s;
  Station st(config_in(s.dir()));
  HttpServer server(st, loopback_any_port(st.config()));
  const unsigned short port = server.port();
  expect_error(get(port, "/api/nope"), 404);
  expect_error(get(port, "/favicon.ico"), 404);
  expect_error(post(port, "/api/machines"), 405);
  expect_error(request(port, http::verb::delete_, "/api/jobs"), 405);
  expect_error(post(port, "/api/jobs?name=a.off"), 400, "no mesh");
  expect_error(post(port, "/api/jobs?name=a.exe", "OFF\n"), 400, ".off");
  expect_error(post(port, "/api/jobs?name=a.off", "OFF\n3 1 0\nnan"), 400);
  expect_error(post(port, "/api/jobs?name=a.off&grid=4&grid=5", "OFF\n"), 400, "twice");
  expect_error(post(port, "/api/jobs?name=a.off&beam=0", "OFF\n"), 400, "beam");
  expect_error(post(port, "/api/jobs?name=a.off&machine=other", slurp(mesh_dir() / "elephant.off")), 404, "machine");
  expect_error(get(port, "/api/jobs/12"), 404, "no job 12");
  expect_error(get(port, "/api/jobs/abc"), 404);
  expect_error(get(port, "/api/jobs/99999999999999999999"), 404);
  expect_error(post(port, "/api/jobs/1/start"), 404);
  expect_error(post(port, "/api/jobs/1/explode"), 404);
  expect_error(get(port, "/api/jobs/1/files/preview.pdf"), 404);
  // Too large: refused from the Content-Length, before the body is read.
  const std::string big =
      raw(port, "POST /api/jobs?name=a.off HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Crdbrd-Client: test\r\n"
                "Content-Length: 999999999\r\n\r\nOFF");
  EXPECT_EQ(big.rfind("HTTP/1.1 413", 0), 0u) << big;
  EXPECT_NE(big.find("limits.upload_bytes"), std::string::npos) << big;
  // Garbage of every kind: a 400 or a closed connection, and the server goes on.
  for (const std::string& junk :
       {std::string("GARBAGE\r\n\r\n"), std::string("GET / HTTP/9.9\r\n\r\n"), std::string("\x00\x01\x02\r\n\r\n", 7),
        std::string("GET /api/machines HTTP/1.1\r\nContent-Length: -5\r\n\r\n"),
        std::string("GET /api/machines HTTP/1.1\r\n") + std::string(40000, 'X') + "\r\n\r\n",
        std::string("POST /api/jobs HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\nzz\r\n"),
        std::string("GET /%%%% HTTP/1.1\r\n\r\n")}) {
    const std::string out = raw(port, junk);
    EXPECT_TRUE(out.empty() || out.rfind("HTTP/1.1 4", 0) == 0) << out.substr(0, 100);
  }
  EXPECT_EQ(get(port, "/api/machines").status, 200) << "the server survived";
  // Keep-alive: two requests on one connection.
  const std::string two = raw(port,
                              "GET /api/machines HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
                              "GET /api/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  EXPECT_NE(two.find("\"machines\""), std::string::npos);
  EXPECT_NE(two.find("\"jobs\""), std::string::npos);
}

TEST(StationHttp, TokenRequiredOffLoopbackAndOnRequest) {
  Scratch s;
  Config c = config_in(s.dir());
  // Any address but loopback needs the token; it is made once, private to the owner.
  c.listen = "0.0.0.0:0";
  EXPECT_TRUE(c.token_required());
  const HttpOptions off = http_options(c);
  ASSERT_GE(off.token.size(), 32u);
  struct stat sb {};
  ASSERT_EQ(::stat((fs::path(c.data_dir) / "token").c_str(), &sb), 0);
  EXPECT_EQ(sb.st_mode & 0777, 0600u);
  EXPECT_EQ(http_options(c).token, off.token) << "the same token on the next start";
  ::chmod((fs::path(c.data_dir) / "token").c_str(), 0644);
  EXPECT_EQ(load_or_create_token(c.data_dir), off.token);
  ASSERT_EQ(::stat((fs::path(c.data_dir) / "token").c_str(), &sb), 0);
  EXPECT_EQ(sb.st_mode & 0777, 0600u) << "permissions put back";

  // On loopback with require_token.
  c.listen = "127.0.0.1:0";
  c.require_token = true;
  Station st(c);
  HttpServer server(st, http_options(c));
  const unsigned short port = server.port();
  const std::string auth = "Bearer " + off.token;
  expect_error(get(port, "/api/machines"), 401, "token");
  expect_error(get(port, "/api/machines", {{"Authorization", "Bearer wrong"}}), 401);
  expect_error(get(port, "/api/machines", {{"Authorization", off.token}}), 401);
  expect_error(post(port, "/api/jobs?name=a.off", "OFF\n"), 401);
  EXPECT_EQ(get(port, "/", {}).status, 401);
  EXPECT_EQ(get(port, "/api/machines", {{"Authorization", auth}}).status, 200);
  // A browser's own GETs (the page, its links and thumbnails) may carry it in the query instead;
  // never a POST, never a wrong one.
  EXPECT_EQ(get(port, "/?token=" + off.token).status, 200);
  EXPECT_EQ(get(port, "/api/machines?token=" + off.token).status, 200);
  expect_error(get(port, "/?token=wrong"), 401);
  expect_error(get(port, "/?token=" + off.token + "&token=" + off.token), 401);
  expect_error(post(port, "/api/jobs?name=a.off&token=" + off.token, "OFF\n"), 401);
  // The page's script and style sheet are the same in every station: the browser fetches them by
  // itself, without the token (the page opened as /?token=T has taken it out of the address).
  EXPECT_EQ(get(port, "/station.js").status, 200);
  EXPECT_EQ(get(port, "/station.css").status, 200);
  expect_error(get(port, "/station.js/../api/jobs"), 401);
  const std::string ev = raw(port, "GET /api/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  EXPECT_EQ(ev.rfind("HTTP/1.1 401", 0), 0u) << ev.substr(0, 100);
  EventStream stream(port, auth);
  ASSERT_TRUE(eventually([&] { return stream.text().find("event: machine") != std::string::npos; }, 5));
}

TEST(StationHttp, StopClosesEventStreams) {
  Scratch s;
  Station st(config_in(s.dir()));
  auto server = std::make_unique<HttpServer>(st, loopback_any_port(st.config()));
  const unsigned short port = server->port();
  {
    EventStream a(port), b(port);
    ASSERT_TRUE(eventually([&] { return a.text().find("event: machine") != std::string::npos; }, 5));
    ASSERT_TRUE(eventually([&] { return b.text().find("event: machine") != std::string::npos; }, 5));
    const auto t0 = std::chrono::steady_clock::now();
    server->stop();
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));
    server.reset();
  }
  // Events published after the server is gone reach nobody and harm nothing.
  Submission sub;
  sub.name = "t.off";
  sub.body = "OFF\n4 4 0\n0 0 0\n10 0 0\n0 10 0\n0 0 10\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  EXPECT_GT(st.submit(sub), 0);
}

TEST(StationHttp, ExpectContinueIsAnsweredBeforeTheBody) {
  Scratch s;
  Station st(config_in(s.dir()));
  HttpServer server(st, loopback_any_port(st.config()));
  const std::string mesh = "OFF\n4 4 0\n0 0 0\n10 0 0\n0 10 0\n0 0 10\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  net::io_context ioc;
  tcp::socket socket(ioc);
  socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), server.port()));
  const std::string head = "POST /api/jobs?name=t.off HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Crdbrd-Client: test\r\n"
                           "Content-Length: " + std::to_string(mesh.size()) + "\r\nExpect: 100-continue\r\n\r\n";
  net::write(socket, net::buffer(head));
  std::string got;
  net::read_until(socket, net::dynamic_buffer(got), "\r\n\r\n");
  EXPECT_EQ(got.rfind("HTTP/1.1 100 Continue\r\n\r\n", 0), 0u) << got;
  net::write(socket, net::buffer(mesh));
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(socket, buffer, res);
  EXPECT_EQ(res.result_int(), 201u) << res.body();
}

}  // namespace
