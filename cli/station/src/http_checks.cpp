// The HTTP server's checks of a request's header (http_checks.hpp): Host, cross-site requests,
// the token, and the connection budget. No Beast here: plain strings in, a refusal out.
#include "http_checks.hpp"

#include <arpa/inet.h>
#include <sys/resource.h>

#include <algorithm>
#include <cctype>
#include <limits>

namespace crdbrd::station {

namespace {

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

/// A client's value, safe to put in a reason: printable ASCII, at most 100 characters.
std::string shown(std::string_view s) {
  std::string out;
  for (const char c : s.substr(0, 100)) out += (c >= 0x20 && c < 0x7f) ? c : '?';
  if (s.size() > 100) out += "...";
  return out;
}

/// A port: 1 to 5 digits.
bool is_port(std::string_view s) {
  return !s.empty() && s.size() <= 5 && s.find_first_not_of("0123456789") == std::string_view::npos;
}

/// The token in `Authorization: Bearer TOKEN`, or, for a GET (what a browser fetches by itself:
/// the page, a preview link, a thumbnail), in the query as `token=TOKEN`.
bool authorized(const RequestHead& head, const std::string& token) {
  if (bearer_matches(head.authorization, token)) return true;
  if (head.method != "GET") return false;
  const std::string_view target = head.target;
  const std::size_t qm = target.find('?');
  if (qm == std::string_view::npos) return false;
  try {
    const auto query = parse_query(target.substr(qm + 1));
    const auto it = query.find("token");
    return it != query.end() && same_token(it->second, token);
  } catch (const std::exception&) {  // a malformed query carries no token
    return false;
  }
}

}  // namespace

std::string url_decode(std::string_view s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '+') {
      out += ' ';
    } else if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
               std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out += static_cast<char>(std::stoi(std::string(s.substr(i + 1, 2)), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

std::map<std::string, std::string> parse_query(std::string_view q) {
  std::map<std::string, std::string> out;
  while (!q.empty()) {
    const std::size_t amp = q.find('&');
    const std::string_view part = q.substr(0, amp);
    if (!part.empty()) {
      const std::size_t eq = part.find('=');
      const std::string key = url_decode(part.substr(0, eq));
      const std::string value = eq == std::string_view::npos ? "" : url_decode(part.substr(eq + 1));
      if (out.count(key)) throw RequestError(400, "query parameter " + sanitize_name(key) + " given twice");
      out[key] = value;
    }
    if (amp == std::string_view::npos) break;
    q.remove_prefix(amp + 1);
  }
  return out;
}

bool host_allowed(std::string_view field, const std::vector<std::string>& names) {
  if (!field.empty() && field.front() == '[') {  // [V6] or [V6]:PORT
    const std::size_t close = field.find(']');
    if (close == std::string_view::npos) return false;
    const std::string_view rest = field.substr(close + 1);
    if (!rest.empty() && (rest.front() != ':' || !is_port(rest.substr(1)))) return false;
    in6_addr v6{};
    return ::inet_pton(AF_INET6, std::string(field.substr(1, close - 1)).c_str(), &v6) == 1;
  }
  std::string_view name = field;
  if (const std::size_t colon = field.find(':'); colon != std::string_view::npos) {
    if (!is_port(field.substr(colon + 1))) return false;  // also a bare IPv6 address (more colons)
    name = field.substr(0, colon);
  }
  if (name.empty()) return false;
  in_addr v4{};
  if (::inet_pton(AF_INET, std::string(name).c_str(), &v4) == 1) return true;
  const std::string n = lower(name);
  return n == "localhost" || std::find(names.begin(), names.end(), n) != names.end();
}

bool bearer_matches(std::string_view authorization, const std::string& token) {
  constexpr std::string_view scheme = "bearer";
  if (authorization.size() <= scheme.size() || !iequals(authorization.substr(0, scheme.size()), scheme)) return false;
  std::string_view rest = authorization.substr(scheme.size());
  if (rest.front() != ' ' && rest.front() != '\t') return false;  // "Bearertoken" is no bearer token
  while (!rest.empty() && (rest.front() == ' ' || rest.front() == '\t')) rest.remove_prefix(1);
  while (!rest.empty() && (rest.back() == ' ' || rest.back() == '\t')) rest.remove_suffix(1);
  return !token.empty() && same_token(std::string(rest), token);
}

bool same_token(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

std::optional<Refusal> check_request(const RequestHead& head, const HttpOptions& options) {
  // The Host: a page that a rebound DNS name sends here names its own host, never this station.
  if (head.host_fields > 1) return Refusal{400, "more than one Host field"};
  if (head.host_fields == 0) {
    if (head.version >= 11) return Refusal{400, "an HTTP/1.1 request needs a Host field"};
  } else if (!host_allowed(head.host, options.allowed_hosts)) {
    return Refusal{421,
                   "Host " + shown(head.host) +
                       " is not this station's name: it answers to its IP addresses, localhost and the names "
                       "listed in `hosts` in its config (add the name there if this is the station)"};
  }
  // A preflight is a cross-origin request asking for more: it gets nothing, and no CORS header.
  if (head.method == "OPTIONS")
    return Refusal{405, "method OPTIONS is not allowed: this station takes no cross-origin requests"};
  // A request that changes something: never from a page of another site.
  if (head.method != "GET" && head.method != "HEAD") {
    if (head.client.empty())
      return Refusal{403, std::string("a request that changes something must carry the header ") + kClientHeader +
                              " (a page of another site cannot send it): send " + kClientHeader +
                              ": NAME; the station's page and crdbrd submit do"};
    if (head.origin && !iequals(*head.origin, "http://" + head.host))
      return Refusal{403, "Origin " + shown(*head.origin) +
                              " is not this station's (http://" + shown(head.host) +
                              "): a page of another site cannot change anything here"};
    if (head.fetch_site && *head.fetch_site != "same-origin" && *head.fetch_site != "none")
      return Refusal{403, "Sec-Fetch-Site " + shown(*head.fetch_site) +
                              ": only the station's own page (same-origin) may change anything here"};
  }
  if (!options.token.empty() && !head.public_file && !authorized(head, options.token))
    return Refusal{401,
                   "this station requires its token: Authorization: Bearer TOKEN "
                   "(the token is in the station's data_dir/token)",
                   true};
  return std::nullopt;
}

int connection_budget(int configured, std::uint64_t descriptor_limit, std::size_t machines, int workers) {
  const std::uint64_t reserve = 64 + 16 * static_cast<std::uint64_t>(machines) +
                                8 * static_cast<std::uint64_t>(std::max(0, workers));
  const std::uint64_t room = descriptor_limit > reserve ? descriptor_limit - reserve : 0;
  const std::uint64_t budget = std::min<std::uint64_t>(static_cast<std::uint64_t>(std::max(0, configured)), room);
  return static_cast<int>(std::max<std::uint64_t>(4, budget));
}

std::uint64_t descriptor_limit() {
  rlimit rl{};
  if (::getrlimit(RLIMIT_NOFILE, &rl) != 0 || rl.rlim_cur == RLIM_INFINITY)
    return std::numeric_limits<std::uint64_t>::max();
  return static_cast<std::uint64_t>(rl.rlim_cur);
}

}  // namespace crdbrd::station
