// The whole of ngrc::core, for users who want one include. (The Monte-Carlo
// engine and the TOML-configured experiments are ngrc::experiments:
// ngrc/experiments/*.hpp.)
#pragma once

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/closed_loop_io.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/csv.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/enum_names.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/expression.hpp"
#include "ngrc/core/expression_plant.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/fields.hpp"
#include "ngrc/core/forecast.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/output_folder.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/plants/flow.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/region.hpp"
#include "ngrc/core/ridge.hpp"
#include "ngrc/core/train.hpp"
#include "ngrc/core/training_data.hpp"
