// Fuzzes `ngrc run --set key=value`: apply_override on a configuration read
// from one of the paper's figure files (apps/paper/figures/*.toml).
//
// Input: byte 0 chooses the figure file; the rest is a list of assignments
// separated by NUL bytes (one per --set; argv strings cannot hold a NUL, so
// any other byte, newlines included, can be part of an assignment).
//
// Checked (apply_override's contract, experiment_config.hpp): an override never
// changes the experiment's kind or name (kind_of, name_of), however the key is
// quoted or the value spelled; a refused override leaves the configuration
// unchanged; and the configuration after the overrides survives the TOML round
// trip (config_to_toml -> parse_experiment_config) unchanged.
#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fuzz_config.hpp"
#include "ngrc/experiments/experiment_config.hpp"

namespace {

const std::vector<ngrc::ExperimentConfig>& base_configs() {
  static const std::vector<ngrc::ExperimentConfig> configs = [] {
    std::vector<std::filesystem::path> files;
    for (const auto& entry :
         std::filesystem::directory_iterator(NGRC_SOURCE_DIR "/apps/paper/figures")) {
      if (entry.path().extension() == ".toml") files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    std::vector<ngrc::ExperimentConfig> out;
    for (const auto& f : files) out.push_back(ngrc::load_experiment_config(f));
    if (out.empty())
      ngrc_fuzz::finding("no figure files in " NGRC_SOURCE_DIR "/apps/paper/figures");
    return out;
  }();
  return configs;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const auto& bases = base_configs();
  ngrc::ExperimentConfig config = bases[data[0] % bases.size()];
  const ngrc::ExperimentKind kind = ngrc::kind_of(config);
  const std::string name = ngrc::name_of(config);
  const std::string_view rest = ngrc_fuzz::as_text(data + 1, size - 1);

  std::size_t begin = 0;
  while (begin <= rest.size()) {
    const std::size_t end = std::min(rest.find('\0', begin), rest.size());
    const std::string_view assignment = rest.substr(begin, end - begin);
    const nlohmann::json before = ngrc::config_to_json(config);
    const bool applied =
        ngrc_fuzz::accepts([&] { ngrc::apply_override(config, assignment, "--set"); });
    if (!applied && ngrc::config_to_json(config) != before) {
      ngrc_fuzz::finding("the refused --set '" + std::string(assignment) +
                         "' changed the configuration");
    }
    if (ngrc::kind_of(config) != kind || ngrc::name_of(config) != name) {
      ngrc_fuzz::finding("--set '" + std::string(assignment) + "' changed the experiment from " +
                         name + " to " + ngrc::name_of(config));
    }
    begin = end + 1;
  }

  ngrc_fuzz::accepts([&] { ngrc_fuzz::check_toml_round_trip(config); });
  return 0;
}
