// What the validation of a control experiment (ControlTaskConfig,
// NoiseSweepConfig) makes of its settings, kept for its run: the plant, the
// features, the target and the start state. validate() makes the same and
// drops it; a run takes it from validated_setup() instead of validating and
// then parsing the target and start a second time (a target such as fixed:2
// is a periodic-orbit search of 1024 Newton starts).
#pragma once

#include <Eigen/Core>
#include <memory>

#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/experiments/experiments.hpp"

namespace ngrc {

struct ControlSetup {
  std::unique_ptr<Plant> plant;
  FeatureSpec spec;
  DesiredTrajectory target;
  Eigen::VectorXd start;
};

/// config.validate(at), returning what it made; throws as validate().
[[nodiscard]] ControlSetup validated_setup(const ControlTaskConfig& config,
                                           const SettingLocator& at = key_only);
[[nodiscard]] ControlSetup validated_setup(const NoiseSweepConfig& config,
                                           const SettingLocator& at = key_only);

}  // namespace ngrc
