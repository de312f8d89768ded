// Fuzzes experiment files: parse_experiment_config on the input as TOML
// (what `ngrc run FILE` reads).
//
// A config that parses (parse_experiment_config validates it) must survive
// config_to_toml -> parse_experiment_config with the same resolved
// configuration (config_to_json), as `ngrc run` records the TOML it ran.
#include <nlohmann/json.hpp>

#include "fuzz_config.hpp"
#include "ngrc/experiments/experiment_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = ngrc_fuzz::as_text(data, size);
  ngrc_fuzz::accepts([&] {
    const ngrc::ExperimentConfig config = ngrc::parse_experiment_config(text, "fuzz.toml");
    ngrc_fuzz::check_toml_round_trip(config);
  });
  return 0;
}
