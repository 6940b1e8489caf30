// Detection's thresholds use the project's one way of declaring a parameter (geo/parameters.hpp).
#pragma once

#include <sar/geo/parameters.hpp>

namespace sar::detection {
using geo::apply_parameters;
using geo::inherited;
using geo::Parameter;
using geo::validate_parameters;
}  // namespace sar::detection
