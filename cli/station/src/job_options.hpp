#pragma once
// The plan and layout options of a submission (the CLI's long option names, as text), checked
// and turned into what the libraries take. Internal to crdbrd::station.
#include <map>
#include <string>

#include "crdbrd/layout/layout.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"

namespace crdbrd::station {

struct JobSettings {
  MeshLoadOptions mesh;
  PlanOptions plan;
  layout::LayoutOptions layout;
};

/// The options as the libraries take them; Error(usage) naming the option when one is wrong.
JobSettings settings_of(const std::map<std::string, std::string>& options);

/// The options as the store keeps them (a JSON object of strings).
std::map<std::string, std::string> options_of(const std::string& options_json);

}  // namespace crdbrd::station
