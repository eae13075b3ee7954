#pragma once
// The editor API's JSON (docs/editor.md): what a plan request may carry, checked field by field
// with a message naming the field, and how a plan, an explanation and planes are answered.
// Internal to crdbrd::editor.
#include <nlohmann/json.hpp>

#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "crdbrd/http/request_error.hpp"
#include "crdbrd/planner/geometry.hpp"
#include "crdbrd/planner/plan_session.hpp"

namespace crdbrd::editor {

/// A request the API does not take: the status (400, 404, 405, 409, 413, 415, 503) and why.
using RequestError = http::RequestError;

/// The most a plan request may carry.
inline constexpr std::size_t kMaxPlanes = 256;

/// The body as a JSON object ("" counts as {}). RequestError 400 for anything else, for nesting
/// deeper than 32 (checked before parsing).
nlohmann::json parse_body(std::string_view body);

/// The plane as the planes file gives it back: the normal made unit length as read_planes_file
/// does, repeated until writing and reading it (full precision) changes nothing, so the saved
/// planes file replans exactly what was planned. RequestError 400 (naming `where`) for a normal
/// that is zero or not finite, an offset that is not finite.
Plane canonical_plane(Vec3 normal, double offset, const std::string& where);

/// [{"normal":[x,y,z],"offset":d}, ...] (at most kMaxPlanes); RequestError 400 naming the field.
std::vector<Plane> parse_planes(const nlohmann::json& planes, const std::string& where);
nlohmann::json planes_json(const std::vector<Plane>& planes);

/// What POST /api/plan asks for; the options default to the session's.
struct PlanRequest {
  long long revision = 0;
  std::vector<Plane> planes;
  int first_plane = -1;
  double thickness_mm = 3, clearance_mm = 0, min_connection_mm = 0;
};
PlanRequest parse_plan_request(const nlohmann::json& body, const PlanRequest& defaults);

/// The 200 answer to a plan (its pieces with their planes, the per-plane figures, the unplaced
/// candidates, the totals).
nlohmann::json plan_json(const PlanRequest& request, const SessionPlan& plan);

/// The answer to POST /api/explain.
nlohmann::json explanation_json(int plane, const Explanation& explanation);

/// A number as the command line takes it back exactly (the shortest text that reads back the same).
std::string number_text(double x);

}  // namespace crdbrd::editor
