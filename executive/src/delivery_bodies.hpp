// Confirmed bodies of a map as the delivery planner needs them (`sar plan delivery`, missions).
#pragma once

#include <sar/planning/delivery.hpp>

#include <string>
#include <vector>

namespace sar::executive {

/// Every confirmed location of a map file: position, p_body and its 95 % error ellipse.
[[nodiscard]] std::vector<planning::DeliveryBody> bodies_from_map(const std::string& file, const geo::LocalFrame& frame);

}  // namespace sar::executive
