#include "rmplan/cpp/session.h"

#include "rmplan/cpp/collision_checker.h"

#include "internal.hpp"
#include "rmplan/ClikStateSampler.hpp"
#include "rmplan/JointStateSpace.hpp"
#include "rmplan/RRTstarRM.hpp"
#include "rmplan/ReflectedMassObjective.hpp"
#include "rmplan/SafeTimeObjective.hpp"
#include "rmplan/Scene.hpp"
#include "rmplan/TipPoseGoal.hpp"
#include "rmplan/TipPositionGoal.hpp"

#include <ompl/base/goals/GoalState.h>

#include <ompl/base/PlannerData.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cmath>
#include <sstream>

namespace rmplan
{
    namespace ffi
    {
        namespace ob = ompl::base;

        struct PlanningSession::Impl
        {
            RobotPtr robot;
            ScenePtr scene;
            std::shared_ptr<JointStateSpace> space;
            ob::SpaceInformationPtr si;
            ClikSolverPtr solver;
            /// A TipPositionGoal, a TipPoseGoal, or OMPL's GoalState for a joint goal.
            std::shared_ptr<ob::GoalSampleableRegion> goal;
            ob::ProblemDefinitionPtr pdef;
            std::shared_ptr<RRTstarRM> planner;
            double timeLimit{1.0};
            std::uint64_t maxIterations{0};
            std::uint32_t runs{1};
            std::vector<std::vector<std::vector<double>>> seedPaths;
        };

        namespace
        {
            std::string describe(const std::array<double, 3> &p)
            {
                std::ostringstream s;
                s.precision(4);
                s << "(" << p[0] << ", " << p[1] << ", " << p[2] << ")";
                return s.str();
            }
            /// Goal samples (of TipPositionGoal's 10 CLIK restarts each) tried before a goal is given up, and the
            /// random configurations CLIK then starts from to tell "out of reach" from "only colliding solutions".
            constexpr unsigned kGoalProbes = 40;
            constexpr unsigned kReachStarts = 100;

            /// A goal is refused before the planning time is spent only after a thorough search: "unreachable"
            /// when CLIK reaches the position from none of many configurations across the joint limits; else "no
            /// collision-free IK solution found" (reachable, but every solution found collides or leaves the limits).
            void checkGoal(const std::shared_ptr<JointStateSpace> &space, const TipPositionGoal &goal,
                           const std::string &what, std::uint32_t seed)
            {
                ob::ScopedState<> probe(space);
                for (unsigned i = 0; i < kGoalProbes; ++i)
                    if (goal.trySampleGoal(probe.get()))
                        return;
                ompl::RNG rng(seed);
                const std::size_t n = space->getDimension();
                std::vector<double> from(n), q(n);
                unsigned converged = 0;
                for (unsigned i = 0; i < kReachStarts; ++i)
                {
                    uniformJoints(space->getBounds(), rng, from.data());
                    converged += goal.solver()->solve(goal.position(), from.data(), q.data(), false) ? 1 : 0;
                }
                if (converged == 0)
                    throw std::runtime_error(what + " is unreachable: out of the arm's reach (CLIK converged from none of " +
                                             std::to_string(kReachStarts) + " configurations across the joint limits)");
                throw std::runtime_error("no collision-free IK solution for " + what + " found in " +
                                         std::to_string(kGoalProbes * 10) +
                                         " attempts (the arm reaches it, but every solution found collides or "
                                         "leaves the joint limits)");
            }

            /// How much longer than its share of the budget an RRT* run may plan for a first solution.
            constexpr double kFirstSolutionFactor = 10.0;

            /// "Valid in `si`" for a solver's memory filter.
            std::function<bool(const double *)> validIn(ob::SpaceInformation *si)
            {
                return [si](const double *q) {
                    ob::State *state = si->allocState();
                    std::copy(q, q + si->getStateDimension(), state->as<ob::RealVectorStateSpace::StateType>()->values);
                    si->enforceBounds(state);
                    const bool valid = si->isValid(state);
                    si->freeState(state);
                    return valid;
                };
            }

            /// The start Rust chose (`planning::start`), checked once more in OMPL's terms (wrapped continuous joints).
            void setStart(const JointStateSpace &space, const ob::SpaceInformation &si, const PlanRequest &request,
                          ob::ScopedState<> &start)
            {
                const std::size_t n = space.getDimension();
                if (request.start.size() != n)
                    throw std::runtime_error("start needs " + std::to_string(n) + " joint values");
                for (std::size_t k = 0; k < n; ++k)
                    start[k] = request.start[k];
                space.wrapContinuous(start.get());
                if (!space.satisfiesBounds(start.get()) || !si.isValid(start.get()))
                    throw std::runtime_error("start configuration is outside the joint limits or in collision");
            }
        }  // namespace

        PlanningSession::PlanningSession(const CollisionChecker &world, const PlanRequest &request)
          : impl_(std::make_unique<Impl>())
        {
            ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
            // Local seeds for every random stream of the session (OMPL's global seed can be set only once per
            // process): the planner's goal bias, the sampler, the goal's restarts.
            const auto seed = static_cast<std::uint32_t>(request.seed ^ (request.seed >> 32));
            auto &s = *impl_;
            s.timeLimit = request.time_limit;
            s.maxIterations = request.max_iterations;
            if (request.runs < 1)
                throw std::runtime_error("the number of RRT* runs must be at least 1");
            s.runs = request.runs;
            s.robot = world.robot();
            s.scene = world.scene();
            const std::size_t n = s.robot->dof();
            s.space = std::make_shared<JointStateSpace>(s.robot);

            s.solver = std::make_shared<ClikSolver>(s.robot, fromBridge(request.clik));

            s.si = std::make_shared<ob::SpaceInformation>(s.space);
            s.si->setStateValidityChecker(std::make_shared<SceneValidityChecker>(s.si, s.scene));
            // Check motions every `motion_resolution` rad of joint travel (the same resolution as every Rust-side check).
            s.si->setStateValidityCheckingResolution(request.motion_resolution / s.space->getMaximumExtent());
            s.si->setup();

            // Solve later samples only from collision-free configurations.
            s.solver->setMemoryFilter(validIn(s.si.get()));
            ob::ScopedState<> start(s.space);
            setStart(*s.space, *s.si, request, start);
            s.solver->addSeed(JointStateSpace::values(start.get()));
            // Only now: SpaceInformation::setup() draws states, which must not seed CLIK before the start does.
            if (!request.uniform_sampler)
                s.space->setStateSamplerAllocator(clikStateSamplerAllocator(
                    s.solver, WorkspaceBox{request.workspace_min, request.workspace_max}, seed + 1));

            if (!request.goal_joints.empty())
            {
                // A joint goal: OMPL's own goal state; the Rust side checked it (limits, collisions).
                if (request.goal_joints.size() != n)
                    throw std::runtime_error("the goal configuration needs " + std::to_string(n) + " joint values");
                ob::ScopedState<> goalState(s.space);
                for (std::size_t k = 0; k < n; ++k)
                    goalState[k] = request.goal_joints[k];
                s.space->wrapContinuous(goalState.get());
                auto goal = std::make_shared<ob::GoalState>(s.si);
                goal->setState(goalState);
                goal->setThreshold(request.goal_tolerance);
                s.goal = goal;
            }
            else if (request.has_goal_orientation)
            {
                // A pose goal: its own 6-D solver (the sampler's keeps the orientation free), remembering only
                // collision-free solutions as the sampler's does.
                ClikOptions options = fromBridge(request.clik);
                options.orientation = request.goal_orientation;
                auto goalSolver = std::make_shared<ClikSolver>(s.robot, options);
                goalSolver->setMemoryFilter(validIn(s.si.get()));
                goalSolver->addSeed(JointStateSpace::values(start.get()));
                auto goal = std::make_shared<TipPoseGoal>(s.si, goalSolver, request.goal_position,
                                                          request.goal_tolerance, request.goal_orientation,
                                                          request.orientation_tolerance);
                goal->setLocalSeed(seed + 2);
                checkGoal(s.space, *goal, "goal pose at " + describe(request.goal_position), seed + 3);
                s.goal = goal;
            }
            else
            {
                auto goal =
                    std::make_shared<TipPositionGoal>(s.si, s.solver, request.goal_position, request.goal_tolerance);
                goal->setLocalSeed(seed + 2);
                checkGoal(s.space, *goal, "goal position " + describe(request.goal_position), seed + 3);
                s.goal = goal;
            }

            s.pdef = std::make_shared<ob::ProblemDefinition>(s.si);
            s.pdef->addStartState(start);
            s.pdef->setGoal(s.goal);
            if (request.path_length_objective)
                s.pdef->setOptimizationObjective(std::make_shared<ob::PathLengthOptimizationObjective>(s.si));
            else if (request.cycle_time)
                s.pdef->setOptimizationObjective(
                    std::make_shared<SafeTimeObjective>(s.si, s.robot, fromBridge(request.safe_time)));
            else
                s.pdef->setOptimizationObjective(
                    std::make_shared<ReflectedMassObjective>(s.si, s.robot, fromBridge(request.objective)));

            s.planner = std::make_shared<RRTstarRM>(s.si);
            s.planner->setLocalSeed(seed);
            s.planner->setRange(request.range);
            s.planner->setGoalBias(request.goal_bias);
            std::size_t offset = 0;
            for (std::uint64_t states : request.seed_path_lengths)
            {
                if (offset + states * n > request.seed_paths.size())
                    throw std::runtime_error("seed paths are shorter than their declared lengths");
                std::vector<std::vector<double>> waypoints;
                for (std::uint64_t i = 0; i < states; ++i, offset += n)
                    waypoints.emplace_back(request.seed_paths.begin() + offset,
                                           request.seed_paths.begin() + offset + n);
                s.planner->addSeedPath(waypoints);
                s.seedPaths.push_back(std::move(waypoints));
            }
            if (offset != request.seed_paths.size())
                throw std::runtime_error("seed paths are longer than their declared lengths");
            s.planner->setProblemDefinition(s.pdef);
            s.planner->setup();
        }

        PlanningSession::~PlanningSession() = default;

        PlanResult PlanningSession::solve()
        {
            auto &s = *impl_;
            const auto t0 = std::chrono::steady_clock::now();
            double firstSolution = -1.0;
            bool solvedThisRun = false;
            s.pdef->setIntermediateSolutionCallback(
                [&](const ob::Planner *, const std::vector<const ob::State *> &, const ob::Cost &) {
                    solvedThisRun = true;
                    if (firstSolution < 0.0)
                        firstSolution =
                            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                });
            // Independent RRT* runs share the budget and the cheapest path wins: a run that commits early to a
            // poor route does not recover with more iterations, another run usually does not make the same choice.
            PlanResult result{};
            result.best_cost = std::numeric_limits<double>::infinity();
            result.goal_distance = std::numeric_limits<double>::infinity();
            const std::size_t n = s.robot->dof();
            const auto objective = s.pdef->getOptimizationObjective();
            // An iteration budget is split exactly (N in total), never into runs of no iteration.
            const std::uint64_t runs = s.maxIterations > 0 ? std::min<std::uint64_t>(s.runs, s.maxIterations) : s.runs;
            for (std::uint64_t run = 0; run < runs; ++run)
            {
                if (run > 0)
                {
                    s.planner->clear();
                    s.pdef->clearSolutionPaths();
                    for (const auto &seedPath : s.seedPaths)
                        s.planner->addSeedPath(seedPath);
                }
                // An infinite time limit (Rust sends one for very long budgets, whose deadline would overflow
                // OMPL's clock) leaves only the iteration budget. A time budget is OMPL's usual one: plan until
                // a first solution, then improve until the budget is spent (a cluttered cell may need more than
                // the budget for the first one), up to kFirstSolutionFactor times the budget without any.
                solvedThisRun = false;
                ob::PlannerTerminationCondition ptc = ob::plannerNonTerminatingCondition();
                if (std::isfinite(s.timeLimit))
                {
                    const double share = s.timeLimit / runs;
                    const auto runStart = std::chrono::steady_clock::now();
                    auto *planner = s.planner.get();
                    ptc = ob::PlannerTerminationCondition([&solvedThisRun, planner, share, runStart] {
                        const double elapsed =
                            std::chrono::duration<double>(std::chrono::steady_clock::now() - runStart).count();
                        const bool solved = solvedThisRun || planner->seededGoals() > 0;
                        return elapsed >= share * (solved ? 1.0 : kFirstSolutionFactor);
                    });
                }
                if (s.maxIterations > 0)
                {
                    auto *planner = s.planner.get();
                    const std::uint64_t limit = s.maxIterations / runs + (run < s.maxIterations % runs ? 1 : 0);
                    ptc = ob::plannerOrTerminationCondition(
                        ptc,
                        ob::PlannerTerminationCondition([planner, limit] { return planner->numIterations() >= limit; }));
                }
                const ob::PlannerStatus status = s.planner->solve(ptc);
                result.iterations += s.planner->numIterations();
                if (run == 0)
                    for (double cost : s.planner->seedCosts())
                        result.seed_costs.push_back(cost);
                const bool solved =
                    status == ob::PlannerStatus::EXACT_SOLUTION || status == ob::PlannerStatus::APPROXIMATE_SOLUTION;
                if (!solved)
                    continue;
                const bool exact = status == ob::PlannerStatus::EXACT_SOLUTION;
                auto path = s.pdef->getSolutionPath()->as<ompl::geometric::PathGeometric>();
                const double cost = path->cost(objective).value();
                const double goalDistance = s.goal->distanceGoal(path->getStates().back());
                // Exact beats approximate; among exact paths the cheaper, among approximate ones the closer.
                const bool better = !result.solved || (exact && !result.exact) ||
                                    (exact == result.exact && (exact ? cost < result.best_cost
                                                                     : goalDistance < result.goal_distance));
                if (!better)
                    continue;
                result.solved = true;
                result.exact = exact;
                result.best_cost = cost;
                result.goal_distance = goalDistance;
                result.path = rust::Vec<double>();
                for (const ob::State *state : path->getStates())
                {
                    const double *q = JointStateSpace::values(state);
                    for (std::size_t k = 0; k < n; ++k)
                        result.path.push_back(q[k]);
                }
                ob::PlannerData data(s.si);
                s.planner->getPlannerData(data);
                result.tree_size = data.numVertices();
            }
            result.planning_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            result.first_solution_time = firstSolution;
            s.pdef->setIntermediateSolutionCallback(nullptr);  // it refers to this call's locals
            return result;
        }

        bool PlanningSession::is_valid(rust::Slice<const double> q) const
        {
            auto &s = *impl_;
            if (q.size() != s.robot->dof())
                return false;
            ob::ScopedState<> state(s.space);
            for (std::size_t k = 0; k < q.size(); ++k)
                state[k] = q[k];
            s.space->wrapContinuous(state.get());
            return s.si->isValid(state.get());
        }

        std::unique_ptr<PlanningSession> new_planning_session(const CollisionChecker &world, const PlanRequest &request)
        {
            return std::make_unique<PlanningSession>(world, request);
        }
    }  // namespace ffi
}  // namespace rmplan
