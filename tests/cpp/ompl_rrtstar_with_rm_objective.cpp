// OMPL's own ompl::geometric::RRTstar planning the paper task with rmplan's ReflectedMassObjective, CLIK sampler
// allocator, tip goal and FCL scene. Includes only the public headers and OMPL.
#include <rmplan/ClikSolver.hpp>
#include <rmplan/ClikStateSampler.hpp>
#include <rmplan/JointStateSpace.hpp>
#include <rmplan/ReflectedMassObjective.hpp>
#include <rmplan/Robot.hpp>
#include <rmplan/Scene.hpp>
#include <rmplan/TipPoseGoal.hpp>
#include <rmplan/TipPositionGoal.hpp>

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "check.hpp"

namespace ob = ompl::base;
namespace og = ompl::geometric;

int main()
{
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    ompl::RNG::setSeed(7);
    const std::string root = RMPLAN_ROOT;

    // Bad input reaches C++ as an exception with Rust's one-line message.
    try
    {
        rmplan::Robot::load(root + "/robots/ur5.urdf", "", "no_such_link");
        CHECK(false);
    }
    catch (const std::runtime_error &e)
    {
        CHECK(std::string(e.what()).find("unknown link 'no_such_link'") != std::string::npos);
    }

    auto robot = rmplan::Robot::load(root + "/robots/ur5.urdf");
    CHECK(robot->dof() == 6);
    CHECK(robot->jointNames().front() == "shoulder_pan_joint");
    const std::vector<double> start = {1.383, -0.933, -1.989, -1.790, 1.571, -0.188};
    const auto tip = robot->tipPosition(start.data());
    CHECK(std::abs(tip[0] - 0.149) < 1e-3 && std::abs(tip[1] - 0.200) < 1e-3 && std::abs(tip[2] - 0.434) < 1e-3);
    CHECK(std::abs(robot->reflectedMass(start.data(), {1.0, 0.0, 0.0}) - 0.4610134577590623) < 1e-9);

    // The nullspace term really acts: the same targets, solved from the same seed, with and without it.
    {
        rmplan::ClikOptions plainOptions, farOptions;
        plainOptions.nullspace = false;
        farOptions.nullspaceTravel = 100.0;  // descend to the nullspace's RM minimum
        rmplan::ClikSolver withDescent(robot, farOptions), local(robot), plain(robot, plainOptions);
        ompl::RNG rng(11);
        double rmDescent = 0.0, rmPlain = 0.0, rmLocal = 0.0;
        int both = 0;
        std::vector<double> qa(6), qb(6), qc(6);
        for (int i = 0; i < 40; ++i)
        {
            const std::array<double, 3> target{rng.uniformReal(0.2, 0.6), rng.uniformReal(-0.1, 0.3),
                                               rng.uniformReal(0.15, 0.5)};
            if (withDescent.solve(target, start.data(), qa.data()) && plain.solve(target, start.data(), qb.data()))
            {
                CHECK(std::abs(robot->tipPosition(qa.data())[0] - target[0]) < 1e-3);
                rmDescent += robot->reflectedMass(qa.data(), {1.0, 0.0, 0.0});
                rmPlain += robot->reflectedMass(qb.data(), {1.0, 0.0, 0.0});
                CHECK(local.solve(target, start.data(), qc.data()));
                rmLocal += robot->reflectedMass(qc.data(), {1.0, 0.0, 0.0});
                // Without descent this solve is plain CLIK.
                CHECK(local.solve(target, start.data(), qc.data(), false));
                CHECK(std::abs(robot->reflectedMass(qc.data(), {1.0, 0.0, 0.0}) -
                               robot->reflectedMass(qb.data(), {1.0, 0.0, 0.0})) < 1e-9);
                ++both;
            }
        }
        CHECK(both >= 30);
        CHECK(rmDescent < 0.8 * rmPlain);
        // The default descent stops after 0.5 rad of nullspace motion: lower than plain, not as low.
        CHECK(rmLocal < rmPlain && rmLocal > rmDescent);
        std::printf("CLIK over %d targets: mean RM_x %.4f kg with full nullspace descent, %.4f kg with the default "
                    "0.5 rad of it, %.4f kg without\n",
                    both, rmDescent / both, rmLocal / both, rmPlain / both);
    }

    auto space = std::make_shared<rmplan::JointStateSpace>(robot);
    rmplan::ObjectiveOptions rm;  // RM along x, minimised: the objective and the CLIK nullspace term
    auto solver = std::make_shared<rmplan::ClikSolver>(robot, rm);
    solver->addSeed(start.data());
    space->setStateSamplerAllocator(
        rmplan::clikStateSamplerAllocator(solver, rmplan::WorkspaceBox{{0.0, -0.15, 0.08}, {0.70, 0.35, 0.58}}));

    auto si = std::make_shared<ob::SpaceInformation>(space);
    auto scene = rmplan::Scene::load(robot, root + "/robots/ur5_paper_scene.json", root + "/robots/ur5.collision.json");
    CHECK(scene->obstacleNames().size() == 3);
    CHECK(scene->robotShapeCount() == 6);
    si->setStateValidityChecker(std::make_shared<rmplan::SceneValidityChecker>(si, scene));
    si->setStateValidityCheckingResolution(0.02 / space->getMaximumExtent());
    si->setup();

    // A configuration that puts the forearm through the table is invalid; the start is valid.
    const std::vector<double> through_table = {0.0, 0.6, 0.0, 0.0, 0.0, 0.0};
    CHECK(scene->firstContact(through_table.data()) == "table");
    ob::ScopedState<> s(space);
    for (std::size_t k = 0; k < 6; ++k)
        s[k] = start[k];
    CHECK(si->isValid(s.get()));

    // Self-collision: off by default; on, the elbow folded back puts the forearm into the shoulder.
    const std::vector<double> zero(6, 0.0), folded = {0.0, -1.5, 2.9, 0.0, 0.0, 0.0};
    CHECK(scene->firstContact(folded.data()).empty());
    CHECK(scene->enableSelfCollision(zero.data()) > 0);
    CHECK(scene->firstContact(folded.data()).rfind("itself", 0) == 0);
    CHECK(si->isValid(s.get()));

    auto pdef = std::make_shared<ob::ProblemDefinition>(si);
    pdef->addStartState(s);
    auto goal = std::make_shared<rmplan::TipPositionGoal>(si, solver, std::array<double, 3>{0.55, 0.0, 0.234}, 0.005);
    pdef->setGoal(goal);
    auto objective = std::make_shared<rmplan::ReflectedMassObjective>(si, robot, rm);
    pdef->setOptimizationObjective(objective);
    CHECK(objective->motionCost(s.get(), s.get()).value() == 0.0);
    CHECK(std::isfinite(objective->stateCost(s.get()).value()));

    auto planner = std::make_shared<og::RRTstar>(si);
    planner->setRange(0.5);
    planner->setProblemDefinition(pdef);
    planner->setup();
    const ob::PlannerStatus status = planner->ob::Planner::solve(1.0);
    CHECK(status == ob::PlannerStatus::EXACT_SOLUTION);
    if (status == ob::PlannerStatus::EXACT_SOLUTION)
    {
        auto path = pdef->getSolutionPath()->as<og::PathGeometric>();
        CHECK(path->check());
        CHECK(goal->distanceGoal(path->getStates().back()) < 0.005);
        const double cost = path->cost(objective).value();
        CHECK(std::isfinite(cost) && cost > 0.0);
        std::printf("OMPL RRTstar + ReflectedMassObjective: %zu states, cost %.4f, %u iterations\n",
                    path->getStateCount(), cost, planner->numIterations());
    }
    const auto stats = solver->statistics();
    CHECK(stats[1] > 0 && stats[1] <= stats[0]);

    // A pose goal: the start's orientation at the goal position, sampled by 6-D CLIK; its samples are within both
    // tolerances, and OMPL's RRT* reaches it.
    {
        const auto orientation = robot->tipOrientation(start.data());
        rmplan::ClikOptions poseOptions;
        poseOptions.orientation = orientation;
        auto poseSolver = std::make_shared<rmplan::ClikSolver>(robot, poseOptions);
        poseSolver->addSeed(start.data());
        try
        {
            rmplan::TipPoseGoal wrong(si, solver, {0.55, 0.0, 0.234}, 0.005, orientation, 0.01);
            CHECK(false);
        }
        catch (const std::runtime_error &e)
        {
            CHECK(std::string(e.what()).find("must target the goal orientation") != std::string::npos);
        }
        auto pose = std::make_shared<rmplan::TipPoseGoal>(si, poseSolver, std::array<double, 3>{0.55, 0.0, 0.234},
                                                          0.005, orientation, 0.01);
        pose->setLocalSeed(4);
        ob::ScopedState<> sample(space);
        for (int i = 0; i < 5; ++i)
        {
            CHECK(pose->trySampleGoal(sample.get()));
            const auto e = pose->errors(sample.get());
            CHECK(e[0] < 0.005 && e[1] < 0.01 && pose->isSatisfied(sample.get()));
        }
        auto posePdef = std::make_shared<ob::ProblemDefinition>(si);
        posePdef->addStartState(s);
        posePdef->setGoal(pose);
        posePdef->setOptimizationObjective(objective);
        auto posePlanner = std::make_shared<og::RRTstar>(si);
        posePlanner->setRange(0.5);
        posePlanner->setProblemDefinition(posePdef);
        posePlanner->setup();
        CHECK(posePlanner->ob::Planner::solve(1.0) == ob::PlannerStatus::EXACT_SOLUTION);
        if (posePdef->hasExactSolution())
        {
            const auto e = pose->errors(posePdef->getSolutionPath()->as<og::PathGeometric>()->getStates().back());
            CHECK(e[0] < 0.005 && e[1] < 0.01);
        }
    }

    std::printf("%s\n", rmplan_test::failures() == 0 ? "ok" : "FAILED");
    return rmplan_test::failures() == 0 ? 0 : 1;
}
