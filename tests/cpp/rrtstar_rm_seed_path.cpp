// rmplan::RRTstarRM refining a seed path: the seed goes into the tree inside solve(), gives an immediate solution,
// and RRT* can only improve on it.
#include <rmplan/ClikSolver.hpp>
#include <rmplan/ClikStateSampler.hpp>
#include <rmplan/JointStateSpace.hpp>
#include <rmplan/RRTstarRM.hpp>
#include <rmplan/ReflectedMassObjective.hpp>
#include <rmplan/Robot.hpp>
#include <rmplan/Scene.hpp>
#include <rmplan/TipPositionGoal.hpp>

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <cmath>
#include <stdexcept>

#include "check.hpp"

namespace ob = ompl::base;
namespace og = ompl::geometric;

int main()
{
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    ompl::RNG::setSeed(3);
    const std::string root = RMPLAN_ROOT;
    auto robot = rmplan::Robot::load(root + "/robots/ur5.urdf");
    auto space = std::make_shared<rmplan::JointStateSpace>(robot);
    const rmplan::ObjectiveOptions rm;  // one RM setting for the objective and the CLIK nullspace term
    auto solver = std::make_shared<rmplan::ClikSolver>(robot, rm);
    const std::vector<double> start = {1.383, -0.933, -1.989, -1.790, 1.571, -0.188};
    solver->addSeed(start.data());
    space->setStateSamplerAllocator(
        rmplan::clikStateSamplerAllocator(solver, rmplan::WorkspaceBox{{0.0, -0.15, 0.08}, {0.70, 0.35, 0.58}}));
    auto si = std::make_shared<ob::SpaceInformation>(space);
    auto scene = rmplan::Scene::load(robot, root + "/robots/ur5_paper_scene.json", root + "/robots/ur5.collision.json");
    si->setStateValidityChecker(std::make_shared<rmplan::SceneValidityChecker>(si, scene));
    si->setStateValidityCheckingResolution(0.02 / space->getMaximumExtent());
    si->setup();

    // Seed: the straight joint-space line from the start to a CLIK goal configuration.
    const std::array<double, 3> goalPosition{0.55, 0.0, 0.234};
    std::vector<double> goalQ(6);
    CHECK(solver->solve(goalPosition, start.data(), goalQ.data()));
    std::vector<std::vector<double>> seed;
    for (int i = 0; i <= 20; ++i)
    {
        std::vector<double> q(6);
        for (int k = 0; k < 6; ++k)
            q[k] = start[k] + (goalQ[k] - start[k]) * i / 20.0;
        seed.push_back(q);
    }

    auto pdef = std::make_shared<ob::ProblemDefinition>(si);
    ob::ScopedState<> s(space);
    for (std::size_t k = 0; k < 6; ++k)
        s[k] = start[k];
    pdef->addStartState(s);
    auto goal = std::make_shared<rmplan::TipPositionGoal>(si, solver, goalPosition, 0.005);
    pdef->setGoal(goal);
    auto objective = std::make_shared<rmplan::ReflectedMassObjective>(si, robot, rm);
    pdef->setOptimizationObjective(objective);

    auto planner = std::make_shared<rmplan::RRTstarRM>(si);
    try
    {
        planner->addSeedPath({{1.0, 2.0}});
        CHECK(false);
    }
    catch (const std::runtime_error &)
    {
    }
    // A waypoint with NaN is refused, not kept (issue 19 class 4).
    try
    {
        planner->addSeedPath({{1.0, 2.0, std::nan(""), 0.0, 0.0, 0.0}});
        CHECK(false);
    }
    catch (const std::runtime_error &e)
    {
        CHECK(std::string(e.what()).find("not finite") != std::string::npos);
    }
    planner->addSeedPath(seed);
    planner->setRange(0.5);
    planner->setProblemDefinition(pdef);
    planner->setup();

    // Cost of the seed path itself, edge by edge.
    double seedCost = 0.0;
    ob::ScopedState<> a(space), b(space);
    for (std::size_t i = 1; i < seed.size(); ++i)
    {
        for (std::size_t k = 0; k < 6; ++k)
        {
            a[k] = seed[i - 1][k];
            b[k] = seed[i][k];
        }
        seedCost += objective->motionCost(a.get(), b.get()).value();
    }

    // Planner::solve(double) stays reachable next to the overridden solve(ptc).
    const ob::PlannerStatus status = planner->solve(0.3);
    CHECK(status == ob::PlannerStatus::EXACT_SOLUTION);
    CHECK(planner->seededStates() == 20);
    CHECK(planner->seededGoals() == 1);
    if (status == ob::PlannerStatus::EXACT_SOLUTION)
    {
        auto path = pdef->getSolutionPath()->as<og::PathGeometric>();
        CHECK(path->check());
        const double cost = path->cost(objective).value();
        CHECK(cost <= seedCost + 1e-9);
        std::printf("RRTstarRM: seed path cost %.4f -> refined %.4f (%u iterations)\n", seedCost, cost,
                    planner->numIterations());
    }

    std::printf("%s\n", rmplan_test::failures() == 0 ? "ok" : "FAILED");
    return rmplan_test::failures() == 0 ? 0 : 1;
}
