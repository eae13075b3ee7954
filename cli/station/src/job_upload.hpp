#pragma once
// A finished job folder sent to the station ({"layout": layout.json, "design": design.json}).
// Internal to crdbrd::station.
#include <string>

#include "crdbrd/layout/layout.hpp"
#include "crdbrd/planner/design.hpp"

namespace crdbrd::station {

/// A finished job's upload ({"layout": ..., "design": ...}), read and checked. Throws
/// crdbrd::Error (bad_format / bad_design) naming `name` and what is wrong.
struct JobUpload {
  layout::Layout layout;
  Design design;
  std::string layout_json;  ///< the layout.json as sent (placements included, which Layout does not keep)
};
JobUpload read_job_upload(const std::string& path, const std::string& name);

}  // namespace crdbrd::station
