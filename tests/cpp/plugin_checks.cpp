// The plugin's contracts without a planner: errors (types and messages), a scene that cannot check its
// obstacles, one RM setting for objective and CLIK, the objective's heuristics, and goal sampling.
#include <rmplan/rmplan.hpp>

#include <ompl/base/Planner.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "check.hpp"

namespace ob = ompl::base;

namespace
{
    bool contains(const std::string &text, const std::string &part)
    {
        return text.find(part) != std::string::npos;
    }

    /// The message of the std::runtime_error that `f` throws ("" when it throws none).
    template <typename F>
    std::string runtimeError(F &&f)
    {
        try
        {
            f();
        }
        catch (const std::runtime_error &e)
        {
            return e.what();
        }
        return "";
    }
}  // namespace

int main()
{
    ompl::msg::setLogLevel(ompl::msg::LOG_ERROR);
    ompl::RNG::setSeed(9);
    const std::string root = RMPLAN_ROOT;
    const std::string ur5 = root + "/robots/ur5.urdf", panda = root + "/robots/panda.urdf";
    const std::string sceneFile = root + "/robots/ur5_paper_scene.json";

    // Library messages name no command-line flags.
    const std::string ambiguous = runtimeError([&] { rmplan::Robot::load(panda); });
    CHECK(contains(ambiguous, "name the tip link"));
    CHECK(!contains(ambiguous, "--"));

    // A payload on the tip link raises RM; an unphysical one throws a one-line std::runtime_error.
    {
        const auto bare = rmplan::Robot::load(ur5);
        const auto loaded = rmplan::Robot::load(ur5, "", "", rmplan::Payload{1.0, {0.0, 0.0, 0.05}, {}});
        const double q[6] = {1.383, -0.933, -1.989, -1.790, 1.571, -0.188};
        const double withPayload = loaded->reflectedMass(q, {1.0, 0.0, 0.0});
        const double without = bare->reflectedMass(q, {1.0, 0.0, 0.0});
        CHECK(withPayload > without + 0.5);
        const std::string negative = runtimeError([&] { rmplan::Robot::load(ur5, "", "", rmplan::Payload{-1.0, {}, {}}); });
        CHECK(contains(negative, "payload mass"));
        CHECK(negative.find('\n') == std::string::npos);
        const std::string inertia =
            runtimeError([&] { rmplan::Robot::load(ur5, "", "", rmplan::Payload{1.0, {}, {1.0, 1.0, 5.0, 0.0, 0.0, 0.0}}); });
        CHECK(contains(inertia, "not physical"));
    }

    // Obstacles but no robot shapes: nothing could ever collide, so every check throws instead of passing.
    {
        // The UR5's URDF has only meshes: away from its collision file, it has no collision shapes.
        const auto copy = std::filesystem::temp_directory_path() / "rmplan_plugin_checks_ur5.urdf";
        std::filesystem::copy_file(ur5, copy, std::filesystem::copy_options::overwrite_existing);
        auto arm = rmplan::Robot::load(copy.string());
        const std::string load = runtimeError([&] { rmplan::Scene::load(arm, sceneFile); });
        CHECK(contains(load, "no collision shapes"));
        CHECK(load.find('\n') == std::string::npos);
        CHECK(rmplan::Scene::load(arm, "")->obstacleCount() == 0);  // no scene: nothing to check, no error

        auto scene = std::make_shared<rmplan::Scene>(arm);
        std::vector<double> q(arm->dof());
        for (std::size_t k = 0; k < q.size(); ++k)
            q[k] = 0.5 * (arm->lowerLimits()[k] + arm->upperLimits()[k]);
        CHECK(!scene->inCollision(q.data()));
        auto space = std::make_shared<rmplan::JointStateSpace>(arm);
        auto si = std::make_shared<ob::SpaceInformation>(space);
        auto checker = std::make_shared<rmplan::SceneValidityChecker>(si, scene);
        si->setStateValidityChecker(checker);
        si->setup();
        ob::ScopedState<> s(space);
        for (std::size_t k = 0; k < arm->dof(); ++k)
            s[k] = q[k];
        CHECK(checker->isValid(s.get()));

        scene->addBox("table", {1.0, 1.0, 0.1}, {0.5, 0.0, 0.0});
        CHECK(contains(runtimeError([&] { scene->inCollision(q.data()); }), "no collision shapes"));
        CHECK(contains(runtimeError([&] { scene->firstContact(q.data()); }), "no collision shapes"));
        CHECK(contains(runtimeError([&] { checker->isValid(s.get()); }), "no collision shapes"));
        CHECK(contains(runtimeError([&] { rmplan::SceneValidityChecker(si, scene); }), "no collision shapes"));
        // Bad arguments are std::runtime_error too.
        CHECK(contains(runtimeError([&] { scene->addSphere("ball", -1.0, {0.0, 0.0, 0.0}); }), "positive"));
        CHECK(!runtimeError([&] { scene->addBodyShape(99, rmplan::ShapeType::Sphere, {0.1, 0, 0}, {}, {}); })
                   .empty());
        std::filesystem::remove(copy);
    }

    auto robot = rmplan::Robot::load(ur5);
    const std::vector<double> start = {1.383, -0.933, -1.989, -1.790, 1.571, -0.188};
    const std::array<double, 3> goalPosition{0.55, 0.0, 0.234};

    // One RM setting: the CLIK nullspace term takes direction and sense from the objective's options.
    rmplan::ObjectiveOptions rm;
    rm.direction = {0.0, 1.0, 0.0};
    rm.maximize = true;
    rmplan::ClikOptions plain;
    plain.step = 0.25;
    {
        rmplan::ClikSolver following(robot, rm, plain);
        CHECK(following.options().direction == rm.direction);
        CHECK(following.options().maximize);
        CHECK(following.options().step == 0.25 && following.options().nullspace);
        rmplan::ObjectiveOptions atTool = rm;
        atTool.link = "tool0";  // the tip link, named
        CHECK(rmplan::ClikSolver(robot, atTool).options().maximize);
        rmplan::ObjectiveOptions atElbow = rm;
        atElbow.link = "forearm_link";
        CHECK(contains(runtimeError([&] { rmplan::ClikSolver(robot, atElbow); }), "away from the tip"));
        rmplan::ObjectiveOptions offTip = rm;
        offTip.point = {0.0, 0.0, 0.1};
        CHECK(!runtimeError([&] { rmplan::ClikSolver(robot, offTip); }).empty());
    }

    rmplan::ObjectiveOptions options;  // RM along x, minimised
    auto solver = std::make_shared<rmplan::ClikSolver>(robot, options);
    solver->addSeed(start.data());
    auto space = std::make_shared<rmplan::JointStateSpace>(robot);
    space->setStateSamplerAllocator(
        rmplan::clikStateSamplerAllocator(solver, rmplan::WorkspaceBox{{0.0, -0.15, 0.08}, {0.70, 0.35, 0.58}}));
    auto si = std::make_shared<ob::SpaceInformation>(space);
    auto scene = rmplan::Scene::load(robot, sceneFile, root + "/robots/ur5.collision.json");
    si->setStateValidityChecker(std::make_shared<rmplan::SceneValidityChecker>(si, scene));
    si->setup();
    auto goal = std::make_shared<rmplan::TipPositionGoal>(si, solver, goalPosition, 0.005);
    auto objective = std::make_shared<rmplan::ReflectedMassObjective>(si, robot, options);
    ob::ScopedState<> s(space);
    for (std::size_t k = 0; k < 6; ++k)
        s[k] = start[k];

    // Goal samples: a finite count, each a distinct valid goal state.
    CHECK(goal->maxSampleCount() == rmplan::TipPositionGoal::kDefaultMaxSampleCount);
    std::vector<ob::ScopedState<>> samples;
    for (unsigned i = 0; i < goal->maxSampleCount(); ++i)
    {
        samples.emplace_back(space);
        CHECK(goal->trySampleGoal(samples.back().get()));
        CHECK(goal->isSatisfied(samples.back().get()) && si->isValid(samples.back().get()));
        for (std::size_t j = 0; j + 1 < samples.size(); ++j)
            CHECK(si->distance(samples[j].get(), samples.back().get()) > 1e-6);
    }
    CHECK(goal->sampleStatistics()[0] == samples.size() && goal->sampleStatistics()[1] == 0);
    // PlannerInputStates (BIT*, AIT*, FMT*, PRM*) stops after maxSampleCount() goals.
    {
        auto pdef = std::make_shared<ob::ProblemDefinition>(si);
        pdef->addStartState(s);
        auto counted = std::make_shared<rmplan::TipPositionGoal>(si, solver, goalPosition, 0.005);
        counted->setMaxSampleCount(3);
        pdef->setGoal(counted);
        ob::PlannerInputStates pis;
        pis.use(pdef);
        int goals = 0;
        while (pis.haveMoreGoalStates() && goals < 100)
            goals += pis.nextGoal() != nullptr ? 1 : 0;
        CHECK(goals == 3);
        CHECK(pis.nextGoal() == nullptr);
    }
    // An unreachable goal: the failed sample says so and lies outside the bounds, where OMPL rejects it.
    {
        auto unreachable = std::make_shared<rmplan::TipPositionGoal>(si, solver, std::array<double, 3>{3.0, 0.0, 0.5},
                                                                     0.005);
        ob::ScopedState<> g(space);
        CHECK(!unreachable->trySampleGoal(g.get()));
        CHECK(!si->satisfiesBounds(g.get()) && !si->isValid(g.get()));
        auto pdef = std::make_shared<ob::ProblemDefinition>(si);
        pdef->addStartState(s);
        pdef->setGoal(unreachable);
        ob::PlannerInputStates pis;
        pis.use(pdef);
        CHECK(pis.nextGoal() == nullptr);
        CHECK(unreachable->sampleStatistics()[1] == 2);  // nextGoal() tries once
    }

    // Heuristics: motionCostHeuristic = beta d <= the cost of the motion and of any detour; the cost-to-go is
    // beta x the tip's distance beyond the tolerance, 0 in the goal, and below the cost of reaching the goal.
    CHECK(objective->hasCostToGoHeuristic());
    const auto tip = robot->tipPosition(start.data());
    const double gap = std::hypot(tip[0] - goalPosition[0], tip[1] - goalPosition[1], tip[2] - goalPosition[2]);
    CHECK(std::abs(objective->costToGo(s.get(), goal.get()).value() - options.beta * (gap - 0.005)) < 1e-12);
    for (const auto &g : samples)
    {
        CHECK(objective->costToGo(g.get(), goal.get()).value() == 0.0);
        const double h = objective->motionCostHeuristic(s.get(), g.get()).value();
        CHECK(h > 0.0 && h <= objective->motionCost(s.get(), g.get()).value());
        CHECK(objective->costToGo(s.get(), goal.get()).value() <= objective->motionCost(s.get(), g.get()).value());
        CHECK(h <= objective->motionCost(s.get(), samples[0].get()).value() +
                       objective->motionCost(samples[0].get(), g.get()).value() + 1e-12);
    }
    {
        rmplan::ObjectiveOptions atElbow = options;
        atElbow.link = "forearm_link";
        rmplan::ReflectedMassObjective elbow(si, robot, atElbow);
        CHECK(elbow.costToGo(s.get(), goal.get()).value() == 0.0);  // the tip's travel bounds nothing there
        CHECK(elbow.motionCostHeuristic(s.get(), samples[0].get()).value() <=
              elbow.motionCost(s.get(), samples[0].get()).value());
    }

    std::printf("%s\n", rmplan_test::failures() == 0 ? "ok" : "FAILED");
    return rmplan_test::failures() == 0 ? 0 : 1;
}
