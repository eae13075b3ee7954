#pragma once
/// \file request_error.hpp
/// The one exception crdbrd's HTTP APIs (the station, the design editor) throw for a request they
/// do not take: the HTTP status that says why and a message for the client. The servers catch it
/// and answer that status with the message; crdbrd::station and crdbrd::editor name it too.
#include <stdexcept>
#include <string>

namespace crdbrd::http {

/// A request refused with `status` (400, 404, 405, 409, 413, 415, 429, 503) because of `message`.
class RequestError : public std::runtime_error {
 public:
  RequestError(int status, const std::string& message) : std::runtime_error(message), status_(status) {}
  int status() const noexcept { return status_; }

 private:
  int status_;
};

}  // namespace crdbrd::http
