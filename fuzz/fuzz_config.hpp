// The invariant the experiment-file harnesses share: a configuration survives
// config_to_toml -> parse_experiment_config with the same resolved settings
// (config_to_json), as `ngrc run` records the TOML it ran.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "fuzz_common.hpp"
#include "ngrc/experiments/experiment_config.hpp"

namespace ngrc_fuzz {

inline void check_toml_round_trip(const ngrc::ExperimentConfig& config) {
  const std::string again = ngrc::config_to_toml(config);
  ngrc::ExperimentConfig back;
  try {
    back = ngrc::parse_experiment_config(again, "round trip");
  } catch (const ngrc::InputError& e) {
    finding(std::string("config_to_toml wrote a file that does not parse: ") + e.what() + "\n" +
            again);
  }
  if (ngrc::config_to_json(back) != ngrc::config_to_json(config)) {
    finding("the TOML round trip changed the configuration:\n" + again);
  }
}

}  // namespace ngrc_fuzz
