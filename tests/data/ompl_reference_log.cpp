// The generator of tests/data/ompl_reference.log: a genuine OMPL 1.5 benchmark log (Debian's
// libompl-dev), the reference the runner's .log grammar test compares against. Not built;
// regenerate with: g++ -std=c++17 ompl_reference_log.cpp -I/usr/include/ompl-1.5 \
//   -I/usr/include/eigen3 -lompl -o gen && ./gen
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/tools/benchmark/Benchmark.h>
#include <ompl/util/RandomNumbers.h>
namespace ob = ompl::base;
namespace og = ompl::geometric;
int main() {
  ompl::RNG::setSeed(1);
  auto space = std::make_shared<ob::RealVectorStateSpace>(2);
  space->setBounds(0.0, 1.0);
  og::SimpleSetup ss(space);
  ss.setStateValidityChecker([](const ob::State* s) {
    const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
    return !(v->values[0] > 0.4 && v->values[0] < 0.6 && v->values[1] < 0.8);
  });
  ob::ScopedState<> start(space), goal(space);
  start[0] = 0.1;
  start[1] = 0.1;
  goal[0] = 0.9;
  goal[1] = 0.1;
  ss.setStartAndGoalStates(start, goal);
  ompl::tools::Benchmark b(ss, "reference");
  b.addExperimentParameter("obstacle width", "REAL", "0.2");
  b.addExperimentParameter("scene", "VARCHAR", "wall");
  b.addPlanner(std::make_shared<og::RRTConnect>(ss.getSpaceInformation()));
  b.addPlanner(std::make_shared<og::PRM>(ss.getSpaceInformation()));
  ompl::tools::Benchmark::Request req(0.2, 256.0, 3);
  req.displayProgress = false;
  b.benchmark(req);
  b.saveResultsToFile("ompl_reference.log");
}
