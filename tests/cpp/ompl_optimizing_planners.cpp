// OMPL's own optimizing planners on the paper task with rmplan's ReflectedMassObjective, TipPositionGoal, CLIK
// sampler allocator and FCL scene: `ompl_optimizing_planners PLANNER` runs one planner (ctest runs each as its
// own test); `ompl_optimizing_planners path-length` runs InformedRRTstar with OMPL's path-length objective.
// Optional: the planning budget in seconds (default 1) and OMPL's seed (default 5).
#include <rmplan/rmplan.hpp>

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/fmt/FMT.h>
#include <ompl/geometric/planners/informedtrees/ABITstar.h>
#include <ompl/geometric/planners/informedtrees/AITstar.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/prm/LazyPRMstar.h>
#include <ompl/geometric/planners/prm/PRMstar.h>
#include <ompl/geometric/planners/rrt/InformedRRTstar.h>
#include <ompl/geometric/planners/rrt/RRTXstatic.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <map>
#include <string>

#include "check.hpp"

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace
{
    using Clock = std::chrono::steady_clock;

    double since(Clock::time_point t0)
    {
        return std::chrono::duration<double>(Clock::now() - t0).count();
    }

    ob::PlannerPtr makePlanner(const std::string &name, const ob::SpaceInformationPtr &si)
    {
        const std::map<std::string, std::function<ob::PlannerPtr()>> planners = {
            {"RRTstar",
             [&] {
                 auto p = std::make_shared<og::RRTstar>(si);
                 p->setRange(0.5);
                 return p;
             }},
            {"InformedRRTstar",
             [&] {
                 auto p = std::make_shared<og::InformedRRTstar>(si);
                 p->setRange(0.5);
                 return p;
             }},
            // OMPL 1.5 defaults to k-nearest BIT*/ABIT* and warns unless they carry the k-nearest name.
            {"BITstar", [&] { return std::make_shared<og::BITstar>(si, "kBITstar"); }},
            {"ABITstar", [&] { return std::make_shared<og::ABITstar>(si, "kABITstar"); }},
            {"AITstar", [&] { return std::make_shared<og::AITstar>(si); }},
            {"PRMstar", [&] { return std::make_shared<og::PRMstar>(si); }},
            {"LazyPRMstar", [&] { return std::make_shared<og::LazyPRMstar>(si); }},
            {"FMT", [&] { return std::make_shared<og::FMT>(si); }},
            {"RRTXstatic",
             [&] {
                 auto p = std::make_shared<og::RRTXstatic>(si);
                 p->setRange(0.5);
                 return p;
             }},
        };
        const auto it = planners.find(name);
        return it == planners.end() ? nullptr : it->second();
    }
}  // namespace

int main(int argc, char **argv)
{
    const std::string name = argc > 1 ? argv[1] : "";
    const bool pathLength = name == "path-length";
    const double budget = argc > 2 ? std::atof(argv[2]) : 1.0;  // seconds of planning
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    ompl::RNG::setSeed(argc > 3 ? static_cast<std::uint_fast32_t>(std::atol(argv[3])) : 5);
    const std::string root = RMPLAN_ROOT;

    auto robot = rmplan::Robot::load(root + "/robots/ur5.urdf");
    const std::vector<double> start = {1.383, -0.933, -1.989, -1.790, 1.571, -0.188};
    const std::array<double, 3> goalPosition{0.55, 0.0, 0.234};
    const double tolerance = 0.005;
    rmplan::ObjectiveOptions rm;  // RM along x, minimised; the CLIK nullspace term follows it
    auto space = std::make_shared<rmplan::JointStateSpace>(robot);
    auto solver = std::make_shared<rmplan::ClikSolver>(robot, rm);
    solver->addSeed(start.data());
    space->setStateSamplerAllocator(
        rmplan::clikStateSamplerAllocator(solver, rmplan::WorkspaceBox{{0.0, -0.15, 0.08}, {0.70, 0.35, 0.58}}));
    auto si = std::make_shared<ob::SpaceInformation>(space);
    auto scene = rmplan::Scene::load(robot, root + "/robots/ur5_paper_scene.json", root + "/robots/ur5.collision.json");
    si->setStateValidityChecker(std::make_shared<rmplan::SceneValidityChecker>(si, scene));
    si->setStateValidityCheckingResolution(0.02 / space->getMaximumExtent());
    si->setup();

    auto pdef = std::make_shared<ob::ProblemDefinition>(si);
    ob::ScopedState<> s(space);
    for (std::size_t k = 0; k < 6; ++k)
        s[k] = start[k];
    pdef->addStartState(s);
    auto goal = std::make_shared<rmplan::TipPositionGoal>(si, solver, goalPosition, tolerance);
    pdef->setGoal(goal);
    ob::OptimizationObjectivePtr objective;
    if (pathLength)
        objective = std::make_shared<ob::PathLengthOptimizationObjective>(si);
    else
        objective = std::make_shared<rmplan::ReflectedMassObjective>(si, robot, rm);
    pdef->setOptimizationObjective(objective);

    auto planner = makePlanner(pathLength ? "InformedRRTstar" : name, si);
    if (!planner)
    {
        std::fprintf(stderr, "usage: %s PLANNER|path-length [SECONDS [SEED]]\n", argv[0]);
        return 2;
    }
    const auto t0 = Clock::now();
    // From the planners that report intermediate solutions (RRT*, BIT*, RRTX); the others only when they return.
    double firstSolution = -1.0, firstCost = NAN;
    pdef->setIntermediateSolutionCallback([&](const ob::Planner *, const std::vector<const ob::State *> &,
                                              const ob::Cost &c) {
        if (firstSolution < 0.0)
        {
            firstSolution = since(t0);
            firstCost = c.value();
        }
    });
    planner->setProblemDefinition(pdef);
    planner->setup();
    const double setupTime = since(t0);
    // Until the first exact solution, then on to the budget (planners that only solve once return at once).
    const auto t1 = Clock::now();
    ob::PlannerStatus status =
        planner->solve(ob::plannerOrTerminationCondition(ob::timedPlannerTerminationCondition(budget),
                                                         ob::exactSolnPlannerTerminationCondition(pdef)));
    const double firstTime = firstSolution >= 0.0 ? firstSolution - setupTime : since(t1);
    if (firstSolution < 0.0 && pdef->hasExactSolution())
        firstCost = pdef->getSolutionPath()->cost(objective).value();
    if (status == ob::PlannerStatus::EXACT_SOLUTION && since(t1) < budget)
        status = planner->solve(ob::timedPlannerTerminationCondition(budget - since(t1)));
    const double total = since(t0);

    CHECK(status == ob::PlannerStatus::EXACT_SOLUTION);
    CHECK(pdef->hasExactSolution());
    CHECK(total < budget + 2.0);  // setup and the planners' own wind-down stay short
    double cost = NAN;
    std::size_t states = 0;
    if (pdef->hasExactSolution())
    {
        auto path = pdef->getSolutionPath()->as<og::PathGeometric>();
        states = path->getStateCount();
        CHECK(path->check());
        CHECK(states >= 2);
        if (states >= 2)
        {
            CHECK(goal->distanceGoal(path->getStates().back()) < tolerance);
            // No repeated copies of the goal state at the end (nor anywhere else).
            for (std::size_t i = 1; i < states; ++i)
                CHECK(si->distance(path->getState(i - 1), path->getState(i)) > 1e-9);
        }
        cost = path->cost(objective).value();
        CHECK(std::isfinite(cost) && cost > 0.0);
    }
    const auto goals = goal->sampleStatistics();
    std::printf("%s%s: setup %.3f s, first solution %.3f s (cost %.4f), after %.2f s cost %.4f, %zu states, "
                "%llu goal samples (%llu failed)\n",
                pathLength ? "InformedRRTstar + PathLengthOptimizationObjective" : name.c_str(), "", setupTime,
                firstTime, firstCost, total, cost, states, static_cast<unsigned long long>(goals[0]),
                static_cast<unsigned long long>(goals[1]));
    std::printf("%s\n", rmplan_test::failures() == 0 ? "ok" : "FAILED");
    return rmplan_test::failures() == 0 ? 0 : 1;
}
