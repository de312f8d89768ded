// The run-time plant registry. The built-ins (one file each in
// src/core/plants/, see plant.hpp) are registered at the registry's first use
// through ngrc::builtin_plants::register_all(), which CMake generates from the
// file names (builtin_plants.cpp in the build folder); every other plant
// registers itself with register_plant().
#include <algorithm>
#include <mutex>
#include <stdexcept>

#include "ngrc/core/error.hpp"
#include "ngrc/core/expression_plant.hpp"
#include "ngrc/core/plant.hpp"

namespace ngrc {
namespace builtin_plants {
void register_all();  // generated: calls register_<id>() for every src/core/plants/<id>.cpp
}  // namespace builtin_plants

namespace {

struct Entry {
  PlantInfo info;
  PlantFactory make;
};

struct Registry {
  std::mutex mutex;
  // std::map never moves its nodes, so plant_info() may hand out references.
  std::map<std::string, Entry, std::less<>> entries;
  std::once_flag builtins;
};

Registry& registry() {
  static Registry r;
  return r;
}

// Set while this thread registers the built-ins, whose register_plant() calls
// must not wait for the registration they are part of.
thread_local bool t_registering_builtins = false;

Registry& loaded() {
  Registry& r = registry();
  if (!t_registering_builtins) {
    std::call_once(r.builtins, [] {
      t_registering_builtins = true;
      try {
        builtin_plants::register_all();
      } catch (...) {
        t_registering_builtins = false;
        throw;
      }
      t_registering_builtins = false;
    });
  }
  return r;
}

std::string known_names() {
  std::string known;
  for (const auto& n : plant_names()) known += (known.empty() ? "" : ", ") + n;
  return known;
}

const Entry& find(std::string_view name) {
  Registry& r = loaded();
  {
    const std::lock_guard lock(r.mutex);
    const auto it = r.entries.find(name);
    if (it != r.entries.end()) return it->second;
  }
  throw InputError("unknown plant '" + std::string(name) + "' (known: " + known_names() + ")");
}

}  // namespace

void register_plant(PlantInfo info, PlantFactory make) {
  if (info.name.empty()) throw std::logic_error("register_plant: empty plant name");
  if (!make) throw std::logic_error("register_plant: plant '" + info.name + "' has no factory");
  Registry& r = loaded();
  const std::lock_guard lock(r.mutex);
  std::string name = info.name;
  const auto [it, inserted] =
      r.entries.try_emplace(std::move(name), Entry{std::move(info), std::move(make)});
  if (!inserted) {
    throw std::logic_error("register_plant: a plant named '" + it->first +
                           "' is already registered");
  }
}

std::unique_ptr<Plant> make_plant(std::string_view name, const ParameterMap& parameters) {
  // Entries are never removed, so the factory may run outside the lock (and
  // may itself call make_plant).
  return find(name).make(parameters);
}

std::unique_ptr<Plant> make_plant(const PlantSpec& spec) {
  if (!spec.equations.empty()) {
    if (!spec.name.empty()) {
      throw InputError("plant '" + spec.name + "': give a plant name or equations, not both");
    }
    return make_expression_plant(spec);
  }
  return make_plant(spec.name, spec.parameters);
}

const PlantInfo& plant_info(std::string_view name) {
  return find(name).info;
}

std::vector<std::string> plant_names() {
  Registry& r = loaded();
  const std::lock_guard lock(r.mutex);
  std::vector<std::string> names;
  names.reserve(r.entries.size());
  for (const auto& [name, entry] : r.entries) names.push_back(name);
  return names;  // std::map keeps them sorted
}

}  // namespace ngrc
