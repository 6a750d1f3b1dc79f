#pragma once
/// @file
/// The one place that maps planner names to factories (as MoveIt's registerPlannerAllocator).
/// `backhoe-bench planners` lists these with their parameters.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "planners/planner.h"

namespace backhoe {

struct PlannerEntry {
  std::string name;
  std::string description;
  std::function<std::unique_ptr<Planner>()> make;
};

/// Every registered planner, in registration order.
const std::vector<PlannerEntry>& planner_registry();
/// A new planner by name; throws std::invalid_argument listing the registered names otherwise.
std::unique_ptr<Planner> make_planner(const std::string& name);

}  // namespace backhoe
