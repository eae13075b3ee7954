// The HTTP server's checks of a request's header (http_checks.hpp): Host, cross-site requests,
// the token, and the connection budget. No Beast here: plain strings in, a refusal out. The
// generic parts are crdbrd::http's (cli/http, shared with the editor's server).
#include "http_checks.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cctype>
#include <limits>

namespace crdbrd::station {

namespace {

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

std::optional<Refusal> check_request(const RequestHead& head, const HttpOptions& options) {
  // The Host: a page that a rebound DNS name sends here names its own host, never this station.
  if (auto r = http::host_field_refusal(head)) return r;
  if (head.host_fields == 1 && !host_allowed(head.host, options.allowed_hosts))
    return Refusal{421,
                   "Host " + http::shown(head.host) +
                       " is not this station's name: it answers to its IP addresses, localhost and the names "
                       "listed in `hosts` in its config (add the name there if this is the station)"};
  if (auto r = http::cross_site_refusal(head)) return r;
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
