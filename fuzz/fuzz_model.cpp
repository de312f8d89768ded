// Fuzzes model files: Model::load of the input as a file (the path that
// `ngrc control --model` takes), then the round trip of whatever loads.
//
// Bad input must be an ngrc::InputError. A model that loads must survive
// to_json -> from_json unchanged (a model file the tool writes must be
// readable by it).
#include <nlohmann/json.hpp>

#include "fuzz_common.hpp"
#include "ngrc/core/model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static ngrc_fuzz::TempFile file("model.json");
  const auto& path = file.write(ngrc_fuzz::as_text(data, size));
  ngrc_fuzz::accepts([&] {
    const ngrc::Model model = ngrc::Model::load(path);
    const std::string text = model.to_json().dump();
    const ngrc::Model back = ngrc::Model::from_json(nlohmann::json::parse(text), "round trip");
    if (back.to_json().dump() != text)
      ngrc_fuzz::finding("model JSON round trip changed the model");
  });
  return 0;
}
