#pragma once
// What the HTTP server decides from a request's header alone, before its body is read, without
// Beast: whether its Host names this station (DNS rebinding), whether it may change anything (no
// page of another site can: cross-site request forgery), the token; and how many connections the
// process' descriptors leave room for. Internal to crdbrd::station (http.cpp).
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "crdbrd/station/http.hpp"

namespace crdbrd::station {

/// The header a request that changes something must carry (any non-empty value). A page of
/// another site cannot send a custom header without a CORS preflight, which the station refuses.
inline constexpr const char* kClientHeader = "X-Crdbrd-Client";

/// `%XX` and `+` decoded.
std::string url_decode(std::string_view s);
/// A query string's parameters, decoded. RequestError 400 for a parameter given twice.
std::map<std::string, std::string> parse_query(std::string_view query);

/// The fields of a request's header that the checks look at, as the request carried them.
struct RequestHead {
  std::string method;  ///< "GET", "POST", "OPTIONS", ...
  unsigned version = 11;
  std::string target;       ///< path and query
  int host_fields = 0;      ///< how many Host fields
  std::string host;         ///< the Host field's value (HOST[:PORT])
  std::optional<std::string> origin, fetch_site;  ///< Origin, Sec-Fetch-Site when present
  std::string client;                             ///< X-Crdbrd-Client
  std::string authorization;
  /// The page's script or style sheet: the same in every station, served without the token (the
  /// browser fetches them by itself, without the page's header).
  bool public_file = false;
};

/// Why a request is refused from its header: the status and a reason for the client.
struct Refusal {
  int status = 400;
  std::string reason;
  bool bearer_challenge = false;  ///< answer with `WWW-Authenticate: Bearer` (401)
};

/// The checks, in this order: the Host (400 without one on HTTP/1.1, 421 for a name that is not
/// this station's), OPTIONS (405: no CORS preflight succeeds), a request other than GET and HEAD
/// without X-Crdbrd-Client, from another Origin or another site by Sec-Fetch-Site (403), the
/// token when the options have one (401). nullopt: the request may go on.
std::optional<Refusal> check_request(const RequestHead& head, const HttpOptions& options);

/// A Host field's host (its `:PORT` and the brackets of `[V6]:PORT` taken off) is an IPv4 address,
/// an IPv6 address in brackets, `localhost` or one of `names` (lower case), in any case.
bool host_allowed(std::string_view host_field, const std::vector<std::string>& names);

/// `Authorization: Bearer TOKEN` with the scheme in any case and any number of spaces after it;
/// compared in constant time.
bool bearer_matches(std::string_view authorization, const std::string& token);

/// Equal, compared in time that depends only on the lengths.
bool same_token(const std::string& a, const std::string& b);

/// Sessions the server keeps open at once: `configured` (limits.connections), lowered so that
/// the process keeps a reserve of descriptors under `descriptor_limit` (its RLIMIT_NOFILE soft
/// limit) for the store, the machines' devices and the planning workers: 64, 16 a machine and 8
/// a worker. At least 4.
int connection_budget(int configured, std::uint64_t descriptor_limit, std::size_t machines, int workers);

/// The process' RLIMIT_NOFILE soft limit (UINT64_MAX when unlimited).
std::uint64_t descriptor_limit();

}  // namespace crdbrd::station
