#include "ngrc/experiments/experiment_config.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <string>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace {

std::string error_of(const std::string& text) {
  try {
    (void)ngrc::parse_experiment_config(text, "bad.toml");
  } catch (const ngrc::InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(ExperimentConfig, UnknownKeyNamesKeyFileAndLine) {
  const auto msg = error_of("figure = \"fig7\"\ntrials = 5\nk_stp = 0.1\n");
  EXPECT_NE(msg.find("bad.toml:3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("k_stp"), std::string::npos) << msg;
}

TEST(ExperimentConfig, UnknownNestedKey) {
  const auto msg = error_of("figure = \"fig7\"\n[training]\npoints = 10\nsigma = 1\n");
  EXPECT_NE(msg.find("training.sigma"), std::string::npos) << msg;
  EXPECT_NE(msg.find("bad.toml:4"), std::string::npos) << msg;
}

TEST(ExperimentConfig, WrongTypeNamesKey) {
  const auto msg = error_of("figure = \"fig3\"\ntrials = \"many\"\n");
  EXPECT_NE(msg.find("bad.toml:2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'trials'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("integer"), std::string::npos) << msg;
}

TEST(ExperimentConfig, OutOfRangeNamesKeyAndValue) {
  const auto msg = error_of("figure = \"fig7\"\nk_step = 0\n");
  EXPECT_NE(msg.find("'k_step'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("got 0"), std::string::npos) << msg;
  const auto neg = error_of("figure = \"fig3\"\nsigmas = [1e-3, -1]\n");
  EXPECT_NE(neg.find("sigmas[1]"), std::string::npos) << neg;
}

TEST(ExperimentConfig, BadEnumAndCrossFieldErrors) {
  EXPECT_NE(error_of("figure = \"fig3\"\nnoise = \"loud\"\n").find("noise"), std::string::npos);
  EXPECT_NE(error_of("figure = \"fig3\"\nm_train_min = 9\nm_train_max = 3\n").find("m_train_min"),
            std::string::npos);
  EXPECT_NE(error_of("figure = \"fig9\"\n").find("fig9"), std::string::npos);
  EXPECT_NE(error_of("trials = 3\n").find("figure"), std::string::npos);
  EXPECT_NE(error_of("figure = \"fig7\"\n[plant.parameters]\nq = 1\n").find("q"),
            std::string::npos);
  EXPECT_NE(error_of("figure = \"fig7\"\ntrials = [\n").find("bad.toml"), std::string::npos);
}

TEST(ExperimentConfig, ShippedFilesEqualTheCompiledDefaults) {
  for (const auto& name : ngrc::experiment_names()) {
    const auto path = std::string(NGRC_SOURCE_DIR) + "/apps/paper/figures/" + name + ".toml";
    const auto loaded = ngrc::load_experiment_config(path);
    EXPECT_EQ(ngrc::config_to_json(loaded), ngrc::config_to_json(ngrc::default_config(name)))
        << path;
  }
}

TEST(ExperimentConfig, TomlRoundTripAndOverrides) {
  auto config = ngrc::default_config("fig8");
  ngrc::apply_override(config, "trials=7", "--set");
  ngrc::apply_override(config, "plant.parameters.a=1.3", "--set");
  ngrc::apply_override(config, "perturb_control_weights=false", "--set");
  const auto j = ngrc::config_to_json(config);
  EXPECT_EQ(j["trials"], 7);
  EXPECT_EQ(j["plant"]["parameters"]["a"], 1.3);
  EXPECT_EQ(j["perturb_control_weights"], false);
  const auto back = ngrc::parse_experiment_config(ngrc::config_to_toml(config), "round-trip");
  EXPECT_EQ(ngrc::config_to_json(back), j);
  auto fig3 = ngrc::default_config("fig3");
  ngrc::apply_override(fig3, "noise=measurement", "--set");
  EXPECT_EQ(ngrc::config_to_json(fig3)["noise"], "measurement");
  EXPECT_THROW(ngrc::apply_override(fig3, "nonsense=1", "--set"), ngrc::InputError);
  EXPECT_THROW(ngrc::apply_override(fig3, "trials", "--set"), ngrc::InputError);
}

}  // namespace
