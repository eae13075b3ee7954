// The checks of a request's header that the station and the editor share (request_checks.hpp).
#include "crdbrd/http/request_checks.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <cctype>
#include <cstring>

namespace crdbrd::http {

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

/// A port: 1 to 5 digits.
bool is_port(std::string_view s) {
  return !s.empty() && s.size() <= 5 && s.find_first_not_of("0123456789") == std::string_view::npos;
}

/// A Host field split into its host (brackets of `[V6]` taken off) and its port ("" when none).
/// false: not of the form NAME, NAME:PORT, [V6] or [V6]:PORT.
bool split_host(std::string_view field, std::string_view& host, std::string_view& port, bool& bracketed) {
  bracketed = false;
  port = {};
  if (!field.empty() && field.front() == '[') {
    const std::size_t close = field.find(']');
    if (close == std::string_view::npos) return false;
    const std::string_view rest = field.substr(close + 1);
    if (!rest.empty() && (rest.front() != ':' || !is_port(rest.substr(1)))) return false;
    host = field.substr(1, close - 1);
    if (!rest.empty()) port = rest.substr(1);
    bracketed = true;
    return true;
  }
  host = field;
  if (const std::size_t colon = field.find(':'); colon != std::string_view::npos) {
    if (!is_port(field.substr(colon + 1))) return false;  // also a bare IPv6 address (more colons)
    host = field.substr(0, colon);
    port = field.substr(colon + 1);
  }
  return !host.empty();
}

bool is_v4(std::string_view s) {
  in_addr a{};
  return ::inet_pton(AF_INET, std::string(s).c_str(), &a) == 1;
}

bool is_v6(std::string_view s) {
  in6_addr a{};
  return ::inet_pton(AF_INET6, std::string(s).c_str(), &a) == 1;
}

/// The same IP address, however written (::1 and 0:0::1).
bool same_address(std::string_view a, std::string_view b) {
  in_addr a4{}, b4{};
  if (::inet_pton(AF_INET, std::string(a).c_str(), &a4) == 1 && ::inet_pton(AF_INET, std::string(b).c_str(), &b4) == 1)
    return a4.s_addr == b4.s_addr;
  in6_addr a6{}, b6{};
  if (::inet_pton(AF_INET6, std::string(a).c_str(), &a6) == 1 && ::inet_pton(AF_INET6, std::string(b).c_str(), &b6) == 1)
    return std::memcmp(&a6, &b6, sizeof a6) == 0;
  return false;
}

}  // namespace

std::string shown(std::string_view s) {
  std::string out;
  for (const char c : s.substr(0, 100)) out += (c >= 0x20 && c < 0x7f) ? c : '?';
  if (s.size() > 100) out += "...";
  return out;
}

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

std::string url_encode(std::string_view s) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') out += ch;
    else out += {'%', hex[c >> 4], hex[c & 15]};
  }
  return out;
}

bool host_allowed(std::string_view field, const std::vector<std::string>& names) {
  std::string_view host, port;
  bool bracketed = false;
  if (!split_host(field, host, port, bracketed)) return false;
  if (bracketed) return is_v6(host);
  if (is_v4(host)) return true;
  const std::string n = lower(host);
  return n == "localhost" || std::find(names.begin(), names.end(), n) != names.end();
}

bool host_is_self(std::string_view field, std::string_view bound_host, unsigned short port) {
  std::string_view host, field_port;
  bool bracketed = false;
  if (!split_host(field, host, field_port, bracketed)) return false;
  if (field_port != std::to_string(port)) return false;
  if (!bracketed && iequals(host, "localhost")) return true;
  const bool v6 = bracketed && is_v6(host), v4 = !bracketed && is_v4(host);
  if (!v4 && !v6) return false;  // a name: what a rebound DNS entry would give
  if (same_address(host, "127.0.0.1") || same_address(host, "::1") || same_address(host, bound_host)) return true;
  return same_address(bound_host, "0.0.0.0") || same_address(bound_host, "::");
}

std::optional<Refusal> host_field_refusal(const RequestHead& head) {
  if (head.host_fields > 1) return Refusal{400, "more than one Host field"};
  if (head.host_fields == 0 && head.version >= 11) return Refusal{400, "an HTTP/1.1 request needs a Host field"};
  return std::nullopt;
}

std::optional<Refusal> cross_site_refusal(const RequestHead& head, const ServerWords& words) {
  // A preflight is a cross-origin request asking for more: it gets nothing, and no CORS header.
  if (head.method == "OPTIONS")
    return Refusal{405, "method OPTIONS is not allowed: " + words.server + " takes no cross-origin requests"};
  if (head.method == "GET" || head.method == "HEAD") return std::nullopt;
  // A request that changes something: never from a page of another site.
  if (head.client.empty())
    return Refusal{403, std::string("a request that changes something must carry the header ") + kClientHeader +
                            " (a page of another site cannot send it): send " + kClientHeader + ": NAME; " +
                            words.clients};
  if (head.origin && !iequals(*head.origin, "http://" + head.host))
    return Refusal{403, "Origin " + shown(*head.origin) + " is not " + words.server + "'s (http://" + shown(head.host) + "): a page of another site cannot change anything here"};
  if (head.fetch_site && *head.fetch_site != "same-origin" && *head.fetch_site != "none")
    return Refusal{403, "Sec-Fetch-Site " + shown(*head.fetch_site) + ": only " + words.own_page +
                            " (same-origin) may change anything here"};
  return std::nullopt;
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

}  // namespace crdbrd::http
