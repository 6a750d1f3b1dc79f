#include "planners/registry.h"

#include <stdexcept>

#include "planners/interpolation/interpolation_planner.h"

namespace backhoe {

const std::vector<PlannerEntry>& planner_registry() {
  // To add a planner: implement backhoe::Planner in planners/<name>/, add one entry here and the
  // sources to planners/CMakeLists.txt. The conformance suite (tests/planners) then covers it.
  // New entries go at the end of this list, one per planner name (variants are separate names).
  static const std::vector<PlannerEntry> registry = {
      {"interpolation",
       "way-point interpolation: minimum-jerk segments through the operator via points, IK per "
       "sample (no obstacle avoidance)",
       [] { return std::make_unique<InterpolationPlanner>(); }},
  };
  return registry;
}

std::unique_ptr<Planner> make_planner(const std::string& name) {
  std::string known;
  for (const PlannerEntry& entry : planner_registry()) {
    if (entry.name == name) return entry.make();
    known += (known.empty() ? "" : ", ") + entry.name;
  }
  throw std::invalid_argument("unknown planner '" + name + "' (registered: " + known + ")");
}

}  // namespace backhoe
