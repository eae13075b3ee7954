// A finished job folder sent to the station: read and checked.
#include "job_upload.hpp"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "crdbrd/layout/job.hpp"
#include "crdbrd/planner/error.hpp"

namespace crdbrd::station {

using nlohmann::json;

JobUpload read_job_upload(const std::string& path, const std::string& name) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  json j;
  try {
    j = json::parse(text.str());
  } catch (const std::exception&) {
    throw Error(ExitCode::bad_format, name + ": a finished job is JSON: {\"layout\": layout.json, \"design\": design.json}");
  }
  if (!j.is_object() || !j.contains("layout") || !j.contains("design"))
    throw Error(ExitCode::bad_format, name + ": a finished job needs both \"layout\" (layout.json) and \"design\" (design.json)");
  JobUpload up;
  up.layout_json = j["layout"].dump(1);
  up.layout = layout::layout_from_json(up.layout_json, name + " (layout)");
  up.design = design_from_json(j["design"].dump(), name + " (design)");
  return up;
}

}  // namespace crdbrd::station
