#pragma once
/// \file esicup.hpp
/// Reader of the ESICUP strip-packing instances in tests/data/esicup/*.json (the jagua-rs/sparrow
/// layout: {name, strip_height, items: [{id, demand, allowed_orientations, shape: {type:
/// "simple_polygon", data: [[x, y], ...]}}]}). Header-only, shared by the nesting tests and the
/// nesting benchmarks. Units are the instance's own (treated as mm).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "crdbrd/planner/polygon.hpp"

namespace crdbrd::nesting {

struct EsicupItem {
  int id = 0;
  int demand = 1;
  std::vector<double> orientations_deg;  ///< allowed rotations, degrees counter-clockwise
  Ring shape;                            ///< counter-clockwise, last vertex not repeated
};

struct EsicupInstance {
  std::string name;
  double strip_height = 0;
  std::vector<EsicupItem> items;

  int part_count() const {
    int n = 0;
    for (const auto& it : items) n += it.demand;
    return n;
  }
  /// Total true area of all parts (every item `demand` times).
  double part_area() const {
    double a = 0;
    for (const auto& it : items) a += it.demand * std::abs(signed_area(it.shape));
    return a;
  }
  /// One entry per part: the index into `items` of each copy, in order.
  std::vector<int> expanded() const {
    std::vector<int> out;
    for (int i = 0; i < static_cast<int>(items.size()); ++i)
      for (int k = 0; k < items[i].demand; ++k) out.push_back(i);
    return out;
  }
};

inline EsicupInstance read_esicup(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot open " + file.string());
  nlohmann::json j = nlohmann::json::parse(in);
  EsicupInstance inst;
  inst.name = j.at("name").get<std::string>();
  inst.strip_height = j.at("strip_height").get<double>();
  for (const auto& ji : j.at("items")) {
    EsicupItem item;
    item.id = ji.at("id").get<int>();
    item.demand = ji.value("demand", 1);
    if (ji.contains("allowed_orientations"))
      item.orientations_deg = ji.at("allowed_orientations").get<std::vector<double>>();
    if (item.orientations_deg.empty()) item.orientations_deg = {0.0};
    const auto& shape = ji.at("shape");
    if (shape.value("type", std::string("simple_polygon")) != "simple_polygon")
      throw std::runtime_error(file.string() + ": only simple_polygon shapes are supported");
    for (const auto& p : shape.at("data")) item.shape.push_back({p.at(0).get<double>(), p.at(1).get<double>()});
    if (item.shape.size() > 1 && item.shape.front() == item.shape.back()) item.shape.pop_back();
    if (signed_area(item.shape) < 0) std::reverse(item.shape.begin(), item.shape.end());
    inst.items.push_back(std::move(item));
  }
  return inst;
}

/// The instance files of a folder, sorted by name.
inline std::vector<std::filesystem::path> esicup_files(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace crdbrd::nesting
