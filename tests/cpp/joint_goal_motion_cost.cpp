// A joint-space goal with OMPL's own RRT* at every default (range, uniform sampler, goal bias), as a C++ OMPL user
// would set it up: rmplan's ReflectedMassObjective integrates RM along each motion, so the one edge from start to
// goal that OMPL's default range allows, low in RM at both ends and high in between, is not taken as cheap. The
// same problem as python/examples/joint_goal_rrtstar.py. Each run has an iteration budget, so with OMPL's seed set
// the test is repeatable. Optional arguments: the iterations per objective (default 1500), OMPL's seed (default
// 3) and the RM objective's resolution (rad, default 0.2).
#include <rmplan/rmplan.hpp>

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "check.hpp"

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace
{
    const std::vector<double> kStart = {2.32, 2.06, 1.76, -1.0, 0.38, 2.58};
    const std::vector<double> kGoal = {0.27, -2.81, 2.9, -0.3, 0.38, 2.58};
    const std::array<double, 3> kX = {1.0, 0.0, 0.0};

    /// RM summed over the path interpolated to 48 states (the paper's cumulative RM).
    double cumulativeRm(const rmplan::RobotPtr &robot, og::PathGeometric path)
    {
        path.interpolate(48);
        double sum = 0.0;
        for (const ob::State *s : path.getStates())
            sum += robot->reflectedMass(s->as<ob::RealVectorStateSpace::StateType>()->values, kX);
        return sum;
    }

    /// Plan with RRT* at OMPL's defaults; `resolution` < 0: path length, else the RM objective at that resolution.
    double plan(const rmplan::RobotPtr &robot, double resolution, unsigned iterations, std::size_t *nodes)
    {
        auto space = std::make_shared<rmplan::JointStateSpace>(robot);
        auto si = std::make_shared<ob::SpaceInformation>(space);
        si->setStateValidityChecker([](const ob::State *) { return true; });  // an empty cell
        si->setup();
        ob::OptimizationObjectivePtr objective;
        if (resolution < 0.0)
            objective = std::make_shared<ob::PathLengthOptimizationObjective>(si);
        else
        {
            rmplan::ObjectiveOptions options;
            options.direction = kX;
            options.rmResolution = resolution;
            objective = std::make_shared<rmplan::ReflectedMassObjective>(si, robot, options);
        }
        ob::ScopedState<> start(space), goal(space);
        for (std::size_t k = 0; k < robot->dof(); ++k)
        {
            start[k] = kStart[k];
            goal[k] = kGoal[k];
        }
        auto pdef = std::make_shared<ob::ProblemDefinition>(si);
        pdef->setStartAndGoalStates(start, goal);
        pdef->setOptimizationObjective(objective);
        auto planner = std::make_shared<og::RRTstar>(si);
        planner->setProblemDefinition(pdef);
        planner->setup();
        const auto *rrt = planner.get();
        planner->solve(ob::PlannerTerminationCondition([rrt, iterations] { return rrt->numIterations() >= iterations; }));
        CHECK(pdef->hasExactSolution());
        if (!pdef->hasExactSolution())
            return std::numeric_limits<double>::infinity();
        const auto &path = *pdef->getSolutionPath()->as<og::PathGeometric>();
        *nodes = path.getStateCount();
        return cumulativeRm(robot, path);
    }
}  // namespace

int main(int argc, char **argv)
{
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    ompl::RNG::setSeed(argc > 2 ? std::atoi(argv[2]) : 3);
    const unsigned iterations = argc > 1 ? static_cast<unsigned>(std::atoi(argv[1])) : 1500;
    auto robot = rmplan::Robot::load(std::string(RMPLAN_ROOT) + "/robots/ur5.urdf");

    // The objective itself: the direct edge costs more integrated than at its two ends, whose RM is low.
    {
        auto space = std::make_shared<rmplan::JointStateSpace>(robot);
        auto si = std::make_shared<ob::SpaceInformation>(space);
        si->setStateValidityChecker([](const ob::State *) { return true; });
        si->setup();
        rmplan::ObjectiveOptions ends, integrated, fine;
        ends.rmResolution = std::numeric_limits<double>::infinity();
        fine.rmResolution = 1e-3;
        ob::ScopedState<> a(space), b(space);
        for (std::size_t k = 0; k < robot->dof(); ++k)
        {
            a[k] = kStart[k];
            b[k] = kGoal[k];
        }
        auto cost = [&](const rmplan::ObjectiveOptions &o) {
            return rmplan::ReflectedMassObjective(si, robot, o).motionCost(a.get(), b.get()).value();
        };
        const double endsOnly = cost(ends), withCuts = cost(integrated), exact = cost(fine);
        std::printf("direct edge: ends only %.4f, integrated at 0.2 rad %.4f, at 1 mrad %.4f\n", endsOnly, withCuts,
                    exact);
        CHECK(endsOnly < 0.7 * exact);
        CHECK(std::abs(withCuts - exact) < 0.03 * exact);
        CHECK(rmplan::ReflectedMassObjective(si, robot, integrated).motionCostHeuristic(a.get(), b.get()).value() <=
              withCuts);
    }

    std::size_t lengthNodes = 0, rmNodes = 0, endsNodes = 0;
    const double length = plan(robot, -1.0, iterations, &lengthNodes);
    const double rm = plan(robot, argc > 3 ? std::atof(argv[3]) : 0.2, iterations, &rmNodes);
    const double endsOnly = plan(robot, std::numeric_limits<double>::infinity(), iterations, &endsNodes);
    std::printf("cumulative RM: path length %.2f kg (%zu states), RM objective %.2f kg (%zu), ends only %.2f kg (%zu)\n",
                length, lengthNodes, rm, rmNodes, endsOnly, endsNodes);
    // Target of issue 18: at least 10% lower than path length.
    CHECK(rm <= 0.9 * length);
    return rmplan_test::failures() == 0 ? 0 : 1;
}
