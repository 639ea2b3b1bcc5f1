// rmplan::SafeTimeObjective (issue 20) with OMPL's own RRTstar: its motion costs are times (s) within the joint
// speed limits and a body region's ISO/TS 15066 permissible speed, its heuristic admissible, bad options refused.
#include <rmplan/ClikSolver.hpp>
#include <rmplan/ClikStateSampler.hpp>
#include <rmplan/JointStateSpace.hpp>
#include <rmplan/Robot.hpp>
#include <rmplan/SafeTimeObjective.hpp>
#include <rmplan/Scene.hpp>
#include <rmplan/TipPositionGoal.hpp>

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "check.hpp"

namespace ob = ompl::base;
namespace og = ompl::geometric;

int main()
{
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    ompl::RNG::setSeed(5);
    const std::string root = RMPLAN_ROOT;
    auto robot = rmplan::Robot::load(root + "/robots/ur5.urdf");
    auto space = std::make_shared<rmplan::JointStateSpace>(robot);
    auto si = std::make_shared<ob::SpaceInformation>(space);
    auto scene = rmplan::Scene::load(robot, root + "/robots/ur5_paper_scene.json", root + "/robots/ur5.collision.json");
    si->setStateValidityChecker(std::make_shared<rmplan::SceneValidityChecker>(si, scene));
    si->setStateValidityCheckingResolution(0.02 / space->getMaximumExtent());
    si->setup();

    rmplan::SafeTimeOptions face, thighs;
    face.region = "face";
    thighs.region = "thighs";
    auto slow = std::make_shared<rmplan::SafeTimeObjective>(si, robot, face);
    auto fast = std::make_shared<rmplan::SafeTimeObjective>(si, robot, thighs);

    const std::vector<double> a = {1.383, -0.933, -1.989, -1.790, 1.571, -0.188};
    const std::vector<double> b = {0.5, -1.3, -1.4, -1.5, 1.4, 0.1};
    ob::ScopedState<> sa(space), sb(space);
    for (std::size_t k = 0; k < 6; ++k)
    {
        sa[k] = a[k];
        sb[k] = b[k];
    }
    // The joints' time: the largest joint travel (0.883 rad, joint 1) over its speed limit (pi rad/s).
    const double jointTime = 0.883 / M_PI;
    for (const auto &o : {slow, fast})
    {
        const double cost = o->motionCost(sa.get(), sb.get()).value();
        const double bound = o->motionCostHeuristic(sa.get(), sb.get()).value();
        CHECK(std::abs(bound - jointTime) < 1e-9);
        CHECK(cost >= bound - 1e-12);
        CHECK(std::abs(cost - o->motionCost(sb.get(), sa.get()).value()) < 1e-9 * cost);
        CHECK(o->motionCost(sa.get(), sa.get()).value() == 0.0);
        CHECK(o->stateCost(sa.get()).value() == 0.0);
    }
    const double slowCost = slow->motionCost(sa.get(), sb.get()).value();
    const double fastCost = fast->motionCost(sa.get(), sb.get()).value();
    CHECK(slowCost > 1.2 * fastCost);
    std::printf("SafeTimeObjective a -> b: face %.4f s, thighs %.4f s, joints alone %.4f s\n", slowCost, fastCost,
                jointTime);

    // Bad options are exceptions with Rust's one-line message.
    for (const std::string region : {"elbow of nobody", ""})
    {
        rmplan::SafeTimeOptions bad;
        bad.region = region;
        try
        {
            rmplan::SafeTimeObjective objective(si, robot, bad);
            CHECK(false);
        }
        catch (const std::runtime_error &e)
        {
            CHECK(std::string(e.what()).find("region") != std::string::npos);
        }
    }
    {
        rmplan::SafeTimeOptions bad;
        bad.velocityLimits = {1.0, 1.0, 1.0};
        try
        {
            rmplan::SafeTimeObjective objective(si, robot, bad);
            CHECK(false);
        }
        catch (const std::runtime_error &e)
        {
            CHECK(std::string(e.what()).find("speed limits") != std::string::npos);
        }
    }

    // OMPL's RRTstar plans the paper task with it; the path's cost is its time, at least the joints' time.
    rmplan::ClikOptions clik;
    auto solver = std::make_shared<rmplan::ClikSolver>(robot, clik);
    solver->addSeed(a.data());
    space->setStateSamplerAllocator(
        rmplan::clikStateSamplerAllocator(solver, rmplan::WorkspaceBox{{0.0, -0.15, 0.08}, {0.70, 0.35, 0.58}}));
    auto pdef = std::make_shared<ob::ProblemDefinition>(si);
    pdef->addStartState(sa);
    auto goal = std::make_shared<rmplan::TipPositionGoal>(si, solver, std::array<double, 3>{0.55, 0.0, 0.234}, 0.005);
    pdef->setGoal(goal);
    pdef->setOptimizationObjective(slow);
    auto planner = std::make_shared<og::RRTstar>(si);
    planner->setProblemDefinition(pdef);
    planner->setup();
    CHECK(planner->ob::Planner::solve(1.0) == ob::PlannerStatus::EXACT_SOLUTION);
    auto path = pdef->getSolutionPath()->as<og::PathGeometric>();
    const double time = path->cost(slow).value();
    double joints = 0.0;
    for (std::size_t i = 1; i < path->getStateCount(); ++i)
        joints += slow->motionCostHeuristic(path->getState(i - 1), path->getState(i)).value();
    CHECK(std::isfinite(time) && time >= joints - 1e-12 && time > 0.0);
    std::printf("OMPL RRTstar + SafeTimeObjective (face): %zu states, %.3f s (joints alone %.3f s)\n",
                path->getStateCount(), time, joints);
    return rmplan_test::failures() == 0 ? 0 : 1;
}
