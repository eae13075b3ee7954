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

#include "crdbrd/http/request_checks.hpp"
#include "crdbrd/station/http.hpp"

namespace crdbrd::station {

// The generic checks (Host forms, cross-site requests, tokens) are shared with the editor's
// server: crdbrd/http/request_checks.hpp.
using http::bearer_matches;
using http::host_allowed;
using http::kClientHeader;
using http::Refusal;
using http::RequestHead;
using http::same_token;
using http::url_decode;

/// A query string's parameters, decoded. RequestError 400 for a parameter given twice.
std::map<std::string, std::string> parse_query(std::string_view query);

/// The checks, in this order: the Host (400 without one on HTTP/1.1, 421 for a name that is not
/// this station's), OPTIONS (405: no CORS preflight succeeds), a request other than GET and HEAD
/// without X-Crdbrd-Client, from another Origin or another site by Sec-Fetch-Site (403), the
/// token when the options have one (401). nullopt: the request may go on.
std::optional<Refusal> check_request(const RequestHead& head, const HttpOptions& options);

/// Sessions the server keeps open at once: `configured` (limits.connections), lowered so that
/// the process keeps a reserve of descriptors under `descriptor_limit` (its RLIMIT_NOFILE soft
/// limit) for the store, the machines' devices and the planning workers: 64, 16 a machine and 8
/// a worker. At least 4.
int connection_budget(int configured, std::uint64_t descriptor_limit, std::size_t machines, int workers);

/// The process' RLIMIT_NOFILE soft limit (UINT64_MAX when unlimited).
std::uint64_t descriptor_limit();

}  // namespace crdbrd::station
