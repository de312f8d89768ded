// Everything in ngrc-control, for users who want one include.
#pragma once

#include "ngrc/closed_loop.hpp"
#include "ngrc/controller.hpp"
#include "ngrc/error.hpp"
#include "ngrc/features.hpp"
#include "ngrc/io.hpp"
#include "ngrc/model.hpp"
#include "ngrc/orbits.hpp"
#include "ngrc/plant.hpp"
#include "ngrc/plants/henon.hpp"
#include "ngrc/random.hpp"
#include "ngrc/region.hpp"
#include "ngrc/ridge.hpp"
#include "ngrc/target.hpp"
#include "ngrc/train.hpp"
#include "ngrc/training_data.hpp"
