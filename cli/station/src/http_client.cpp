// http_request (http.hpp): `crdbrd submit` and `crdbrd queue` talking to a station. A Beast
// client, synchronous, one request per connection; apart from the server (http.cpp).
#include <utility>  // (before Asio: Boost 1.74's awaitable.hpp needs std::exchange)

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/station/http.hpp"
#include "http_checks.hpp"

namespace crdbrd::station {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

HttpReply http_request(const std::string& base_url, const std::string& method, const std::string& target,
                       const std::string& body, const std::string& token) {
  std::string rest = base_url;
  if (rest.rfind("http://", 0) != 0)
    throw Error(ExitCode::usage, "--station " + base_url + ": give the station's URL as http://HOST:PORT");
  rest = rest.substr(7);
  if (const std::size_t slash = rest.find('/'); slash != std::string::npos) rest = rest.substr(0, slash);
  std::string host = rest, port = "80";
  if (!rest.empty() && rest[0] == '[') {
    const std::size_t close = rest.find(']');
    if (close == std::string::npos) throw Error(ExitCode::usage, "--station " + base_url + ": bad address");
    host = rest.substr(1, close - 1);
    if (close + 1 < rest.size() && rest[close + 1] == ':') port = rest.substr(close + 2);
  } else if (const std::size_t colon = rest.rfind(':'); colon != std::string::npos) {
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
  }
  if (host.empty() || port.empty()) throw Error(ExitCode::usage, "--station " + base_url + ": give http://HOST:PORT");
  try {
    net::io_context ioc;
    tcp::resolver resolver(ioc);
    tcp::socket socket(ioc);
    net::connect(socket, resolver.resolve(host, port));
    const http::verb verb = http::string_to_verb(method);
    http::request<http::string_body> req{verb, target, 11};
    // The station checks that the Host names it, and that a request changing something carries
    // X-Crdbrd-Client (no web page of another site can send it).
    req.set(http::field::host, (host.find(':') != std::string::npos ? "[" + host + "]" : host) + ":" + port);
    req.set(http::field::user_agent, "crdbrd");
    req.set(kClientHeader, "crdbrd");
    if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
    req.body() = body;
    req.prepare_payload();
    http::write(socket, req);
    beast::flat_buffer buffer;
    http::response_parser<http::string_body> parser;
    parser.body_limit(1ull << 30);
    http::read(socket, buffer, parser);
    beast::error_code ec;
    socket.shutdown(tcp::socket::shutdown_both, ec);
    return {static_cast<int>(parser.get().result_int()), parser.get().body()};
  } catch (const boost::system::system_error& e) {
    throw Error(ExitCode::device_error, "the station at " + base_url + " cannot be reached: " + e.code().message());
  }
}

}  // namespace crdbrd::station
