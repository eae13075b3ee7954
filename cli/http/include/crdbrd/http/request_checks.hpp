#pragma once
/// \file request_checks.hpp
/// What crdbrd's HTTP servers (the station, the design editor) decide from a request's header
/// alone, before its body is read, without Beast: whether its Host names this server (DNS
/// rebinding), whether it may change anything (no page of another site can: cross-site request
/// forgery), and bearer tokens. Plain strings in, a refusal out.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace crdbrd::http {

/// The header a request that changes something must carry (any non-empty value). A page of
/// another site cannot send a custom header without a CORS preflight, which the servers refuse.
inline constexpr const char* kClientHeader = "X-Crdbrd-Client";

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
  /// A file of the page (script, style sheet) that the browser fetches by itself, without the
  /// page's header: served without the token.
  bool public_file = false;
};

/// Why a request is refused from its header: the status and a reason for the client.
struct Refusal {
  int status = 400;
  std::string reason;
  bool bearer_challenge = false;  ///< answer with `WWW-Authenticate: Bearer` (401)
};

/// How the server names itself in the reasons of its refusals.
struct ServerWords {
  std::string server = "this station";  ///< "this station", "this editor"
  std::string own_page = "the station's own page";
  std::string clients = "the station's page and crdbrd submit do";  ///< who sends X-Crdbrd-Client
};

/// More than one Host field (400), none on HTTP/1.1 (400). nullopt: one Host (or HTTP/1.0 without).
std::optional<Refusal> host_field_refusal(const RequestHead& head);

/// The checks that keep other sites' pages out, in this order: OPTIONS (405: no CORS preflight
/// succeeds), a request other than GET and HEAD without X-Crdbrd-Client, from another Origin than
/// http://HOST (the request's own Host) or another site by Sec-Fetch-Site (403).
std::optional<Refusal> cross_site_refusal(const RequestHead& head, const ServerWords& words = {});

/// A Host field's host (its `:PORT` and the brackets of `[V6]:PORT` taken off) is an IPv4 address,
/// an IPv6 address in brackets, `localhost` or one of `names` (lower case), in any case.
bool host_allowed(std::string_view host_field, const std::vector<std::string>& names);

/// A Host field that names the server listening on `bound_host` (an IP address) port `port` by
/// an address: `127.0.0.1:PORT`, `localhost:PORT` (any case), `[::1]:PORT`, the bound address
/// itself (`[V6]` in brackets), or any IP address when it listens on all of them (0.0.0.0, ::).
/// Never another name (what a rebound DNS entry gives), never without the port or another port.
bool host_is_self(std::string_view host_field, std::string_view bound_host, unsigned short port);

/// `%XX` and `+` decoded.
std::string url_decode(std::string_view s);

/// For a query parameter's value: every byte but the unreserved ones (letters, digits, `-_.~`)
/// as `%XX` (upper-case hex); url_decode gives `s` back.
std::string url_encode(std::string_view s);

/// `Authorization: Bearer TOKEN` with the scheme in any case and any number of spaces after it;
/// compared in constant time.
bool bearer_matches(std::string_view authorization, const std::string& token);

/// Equal, compared in time that depends only on the lengths.
bool same_token(const std::string& a, const std::string& b);

/// A client's value, safe to put in a reason: printable ASCII, at most 100 characters.
std::string shown(std::string_view s);

}  // namespace crdbrd::http
