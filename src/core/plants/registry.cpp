// The plant registry: one line per plant. To add a plant, write its file in
// src/plants/ and add a line here.
#include <algorithm>
#include <array>
#include <stdexcept>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/plants/henon.hpp"

namespace ngrc {
namespace {

struct PlantEntry {
  std::string_view name;
  std::unique_ptr<Plant> (*make)(const ParameterMap&);
};

constexpr std::array kPlants{
    PlantEntry{"henon", &HenonMap::make},
    PlantEntry{"henon-mimo", &HenonMap::make_mimo},
};

}  // namespace

std::unique_ptr<Plant> make_plant(std::string_view name, const ParameterMap& parameters) {
  for (const auto& entry : kPlants) {
    if (entry.name == name) return entry.make(parameters);
  }
  std::string known;
  for (const auto& n : plant_names()) known += (known.empty() ? "" : ", ") + n;
  throw InputError("unknown plant '" + std::string(name) + "' (known: " + known + ")");
}

std::vector<std::string> plant_names() {
  std::vector<std::string> names;
  for (const auto& entry : kPlants) names.emplace_back(entry.name);
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace ngrc
