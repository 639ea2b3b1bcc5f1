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
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>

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
#include <optional>
#include <sstream>

namespace rmplan
{
    namespace ffi
    {
        namespace ob = ompl::base;

        namespace
        {
            class DistinctIkGoal;
        }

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
            bool seedsInFirstRunOnly{false};
            std::vector<std::vector<std::vector<double>>> seedPaths;
            /// The space's sampler allocator (the CLIK sampler; empty: OMPL's uniform one), put back after the
            /// first-solution search, which samples uniformly.
            ob::StateSamplerAllocator samplerAllocator;
            /// RRT-Connect's goal: a DistinctIkGoal for a tip goal, the goal itself for a joint goal.
            std::shared_ptr<ob::GoalSampleableRegion> connectGoal;
            double range{0.5};
            std::uint32_t seed{0};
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

            /// Uniform joint samples from a local seed (runs repeat exactly), counted: the count is the bidirectional
            /// search's iteration budget.
            class CountingUniformSampler : public ob::StateSampler
            {
            public:
                CountingUniformSampler(const ob::StateSpace *space, std::uint32_t seed, std::uint64_t *drawn)
                  : StateSampler(space), drawn_(drawn)
                {
                    rng_.setLocalSeed(seed);
                }
                void sampleUniform(ob::State *state) override
                {
                    ++*drawn_;
                    uniformJoints(space_->as<ob::RealVectorStateSpace>()->getBounds(), rng_,
                                  stateValues(state));
                    space_->enforceBounds(state);
                }
                void sampleUniformNear(ob::State *state, const ob::State *near, double distance) override
                {
                    uniformJointsNear(space_, rng_, state, near, distance);
                }
                void sampleGaussian(ob::State *state, const ob::State *mean, double stdDev) override
                {
                    gaussianJoints(space_, rng_, state, mean, stdDev);
                }

            private:
                std::uint64_t *drawn_;
            };

            /// RRT-Connect's goal for a tip goal: IK solutions by the goal's own solver from uniform random
            /// configurations, each at least kDistinctSolution from the others. The goal's sampler restarts near
            /// its earlier samples, which suits RRT*'s goal bias, but a non-redundant arm has only a few isolated
            /// solutions per pose, and under a table the UR5's goal tree then grew from copies of one solution from
            /// which no path led to the start, while another solution had one (BENCHMARKS.md, issue 18). The
            /// solutions found are kept across RRT-Connect's restarts and given first to each new search
            /// (rewind()); where no new one is found, an earlier one again.
            class DistinctIkGoal : public ob::GoalSampleableRegion
            {
            public:
                static constexpr double kDistinctSolution = 0.05;  // rad (or m) in joint space
                static constexpr unsigned kAttempts = 10;

                DistinctIkGoal(const ob::SpaceInformationPtr &si, std::shared_ptr<TipPositionGoal> goal,
                               std::uint32_t seed)
                  : GoalSampleableRegion(si), goal_(std::move(goal))
                {
                    setThreshold(goal_->getThreshold());
                    rng_.setLocalSeed(seed);
                }
                ~DistinctIkGoal() override
                {
                    for (ob::State *state : found_)
                        si_->freeState(state);
                }
                /// Replay from the first known solution again (a new search), counting every goal sample into
                /// `drawn` (the search's budget: its first goal sample is awaited until the budget ends).
                void rewind(std::uint64_t *drawn)
                {
                    next_ = 0;
                    drawn_ = drawn;
                }
                void sampleGoal(ob::State *state) const override
                {
                    if (drawn_ != nullptr)
                        ++*drawn_;
                    if (next_ < found_.size())
                    {
                        si_->copyState(state, found_[next_++]);
                        return;
                    }
                    const auto &bounds = si_->getStateSpace()->as<ob::RealVectorStateSpace>()->getBounds();
                    double *q = stateValues(state);
                    std::vector<double> from(si_->getStateDimension());
                    for (unsigned attempt = 0; attempt < kAttempts; ++attempt)
                    {
                        uniformJoints(bounds, rng_, from.data());
                        if (!goal_->solver()->solve(goal_->position(), from.data(), q, false))
                            continue;
                        si_->enforceBounds(state);
                        if (!goal_->isSatisfied(state) || !si_->isValid(state) || !distinct(state))
                            continue;
                        found_.push_back(si_->cloneState(state));
                        next_ = found_.size();
                        return;
                    }
                    if (!found_.empty())
                        si_->copyState(state, found_[rng_.uniformInt(0, static_cast<int>(found_.size()) - 1)]);
                    else
                        goal_->sampleGoal(state);  // its own sample, or a state outside the bounds
                }
                unsigned int maxSampleCount() const override
                {
                    return goal_->maxSampleCount();
                }
                double distanceGoal(const ob::State *state) const override
                {
                    return goal_->distanceGoal(state);
                }
                bool isSatisfied(const ob::State *state, double *distance) const override
                {
                    return goal_->isSatisfied(state, distance);
                }

            private:
                bool distinct(const ob::State *state) const
                {
                    return std::all_of(found_.begin(), found_.end(), [&](const ob::State *other) {
                        return si_->distance(state, other) > kDistinctSolution;
                    });
                }

                std::shared_ptr<TipPositionGoal> goal_;
                mutable ompl::RNG rng_;
                mutable std::vector<ob::State *> found_;
                mutable std::size_t next_{0};
                std::uint64_t *drawn_{nullptr};
            };

            /// "Valid in `si`" for a solver's memory filter.
            std::function<bool(const double *)> validIn(ob::SpaceInformation *si)
            {
                return [si](const double *q) {
                    ob::State *state = si->allocState();
                    std::copy(q, q + si->getStateDimension(), stateValues(state));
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
            s.seedsInFirstRunOnly = request.seeds_in_first_run_only;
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
            {
                s.samplerAllocator = clikStateSamplerAllocator(
                    s.solver, WorkspaceBox{request.workspace_min, request.workspace_max}, seed + 1);
                s.space->setStateSamplerAllocator(s.samplerAllocator);
            }
            s.range = request.range;
            s.seed = seed;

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
            if (auto tipGoal = std::dynamic_pointer_cast<TipPositionGoal>(s.goal))
                s.connectGoal = std::make_shared<DistinctIkGoal>(s.si, tipGoal, seed + 5);
            else
                s.connectGoal = s.goal;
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

        namespace
        {
            /// OMPL's RRT-Connect from the start to states sampled from the goal region (IK solutions with the
            /// goal's orientation): a first solution where RRT*'s single tree found none in its share of the
            /// budget. A tree grown from the goal's solutions reaches a pose goal deep in a shelf, a bin or a cage
            /// that RRT*'s tree, steering towards goal samples from the start, reaches only with the wrong
            /// orientation (BENCHMARKS.md, issue 18). Uniform samples, not the CLIK sampler's box: the way round
            /// may lie outside it. The path is shortened by OMPL's vertex reduction (validity only; RRT* then
            /// improves it in its objective) and cut into pieces no longer than the steering range, so that RRT*
            /// has states along it to rewire.
            std::optional<std::vector<std::vector<double>>> connectFirstSolution(
                const ob::ProblemDefinition &problem, const ob::GoalPtr &goal,
                const ob::StateSamplerAllocator &samplerAllocator, double range,
                const ob::PlannerTerminationCondition &ptc, std::uint32_t seed, std::uint64_t *drawn)
            {
                const ob::SpaceInformationPtr &si = problem.getSpaceInformation();
                const ob::StateSpacePtr &space = si->getStateSpace();
                auto pdef = std::make_shared<ob::ProblemDefinition>(si);
                pdef->addStartState(problem.getStartState(0));
                const auto distinct = std::dynamic_pointer_cast<DistinctIkGoal>(goal);
                if (distinct)
                    distinct->rewind(drawn);
                pdef->setGoal(goal);
                space->setStateSamplerAllocator([seed, drawn](const ob::StateSpace *sampled) {
                    return std::make_shared<CountingUniformSampler>(sampled, seed, drawn);
                });
                // The space's own sampler again on every way out (RRT* allocates its sampler after a clear()).
                struct Restore
                {
                    const ob::StateSpacePtr &space;
                    const ob::StateSamplerAllocator &allocator;
                    ~Restore()
                    {
                        if (allocator)
                            space->setStateSamplerAllocator(allocator);
                        else
                            space->clearStateSamplerAllocator();
                    }
                } restore{space, samplerAllocator};
                ompl::geometric::RRTConnect connect(si);
                connect.setRange(range);
                connect.setProblemDefinition(pdef);
                connect.setup();
                // OMPL warns of every failed goal sample (TipPositionGoal leaves those outside the bounds).
                const auto level = ompl::msg::getLogLevel();
                ompl::msg::setLogLevel(ompl::msg::LOG_ERROR);
                const ob::PlannerStatus st = connect.solve(ptc);
                ompl::msg::setLogLevel(level);
                if (distinct)
                    distinct->rewind(nullptr);  // `drawn` is this search's
                if (st != ob::PlannerStatus::EXACT_SOLUTION)
                    return std::nullopt;
                auto &path = *pdef->getSolutionPath()->as<ompl::geometric::PathGeometric>();
                ompl::geometric::PathSimplifier(si, goal).reduceVertices(path);
                std::size_t pieces = 0;
                for (std::size_t i = 1; i < path.getStateCount(); ++i)
                    pieces += static_cast<std::size_t>(
                        std::ceil(si->distance(path.getState(i - 1), path.getState(i)) / range));
                path.interpolate(pieces + 1);
                std::vector<std::vector<double>> waypoints;
                const std::size_t n = si->getStateDimension();
                for (const ob::State *state : path.getStates())
                {
                    const double *q = stateValues(state);
                    waypoints.emplace_back(q, q + n);
                }
                return waypoints;
            }
        }  // namespace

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
                    if (!s.seedsInFirstRunOnly)
                        for (const auto &seedPath : s.seedPaths)
                            s.planner->addSeedPath(seedPath);
                }
                // OMPL's usual budget: plan until a first solution, then improve for the budget (a cluttered cell
                // may need more than the budget for the first one). RRT* plans its share of the budget; without
                // a solution by then, RRT-Connect searches for one for up to kFirstSolutionFactor times the
                // share, and RRT*, its tree seeded with that path, improves it for one more share. An infinite
                // time limit (Rust sends one for very long budgets, whose deadline would overflow OMPL's clock)
                // leaves only the iteration budget, which counts the same way.
                const double share = s.timeLimit / runs;
                const std::uint64_t limit =
                    s.maxIterations > 0 ? s.maxIterations / runs + (run < s.maxIterations % runs ? 1 : 0) : 0;
                auto *planner = s.planner.get();
                auto budget = [&](double seconds, std::uint64_t iterations) {
                    ob::PlannerTerminationCondition ptc = ob::plannerNonTerminatingCondition();
                    if (std::isfinite(s.timeLimit))
                    {
                        const auto phaseStart = std::chrono::steady_clock::now();
                        ptc = ob::PlannerTerminationCondition([phaseStart, seconds] {
                            return std::chrono::duration<double>(std::chrono::steady_clock::now() - phaseStart)
                                       .count() >= seconds;
                        });
                    }
                    if (iterations > 0)
                    {
                        const std::uint64_t until = planner->numIterations() + iterations;
                        ptc = ob::plannerOrTerminationCondition(
                            ptc, ob::PlannerTerminationCondition(
                                     [planner, until] { return planner->numIterations() >= until; }));
                    }
                    return ptc;
                };
                // Restarted searches of one share each: RRT-Connect's time to a solution is heavy-tailed in a
                // narrow passage (3.7k samples in one run, none in 60k in another), so several short searches
                // solve more than one long one.
                auto connectSearch = [&]() {
                    std::optional<std::vector<std::vector<double>>> found;
                    const auto connectStart = std::chrono::steady_clock::now();
                    const auto attempts = static_cast<std::uint32_t>(kFirstSolutionFactor) - 1;
                    for (std::uint32_t attempt = 0; attempt < attempts && !found; ++attempt)
                    {
                        const double left = (kFirstSolutionFactor - 1.0) * share -
                                            std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                                          connectStart).count();
                        if (std::isfinite(s.timeLimit) && left <= 0.0)
                            break;
                        std::uint64_t drawn = 0;
                        ob::PlannerTerminationCondition ptc = ob::plannerNonTerminatingCondition();
                        if (std::isfinite(s.timeLimit))
                            ptc = ob::timedPlannerTerminationCondition(std::min(share, left));
                        if (limit > 0)
                            ptc = ob::plannerOrTerminationCondition(
                                ptc, ob::PlannerTerminationCondition([&drawn, limit] { return drawn >= limit; }));
                        found = connectFirstSolution(*s.pdef, s.connectGoal, s.samplerAllocator, s.range, ptc,
                                                     s.seed + 4 + 16 * static_cast<std::uint32_t>(run) + attempt,
                                                     &drawn);
                    }
                    return found;
                };
                // The runs that explore without the seeds start from an RRT-Connect path: a tree of its own
                // otherwise often stays near the seeds' route (UR5 cage 18: 106 kg; seeded with rrtstar's path,
                // whose first solution came from RRT-Connect, rrtstar-rm found 41 kg).
                // A search that found nothing here is not run again below: a run plans at most ten shares
                // without a solution.
                bool connectFailed = false;
                if (run > 0 && s.seedsInFirstRunOnly)
                {
                    if (const auto found = connectSearch())
                    {
                        ++result.connect_runs;
                        s.planner->addSeedPath(*found);
                    }
                    else
                        connectFailed = true;
                }
                solvedThisRun = false;
                ob::PlannerStatus status = s.planner->solve(budget(share, limit));
                if (run == 0)
                    for (double cost : s.planner->seedCosts())
                        result.seed_costs.push_back(cost);
                if (status != ob::PlannerStatus::EXACT_SOLUTION && !solvedThisRun && planner->seededGoals() == 0 &&
                    !connectFailed)
                {
                    const auto found = connectSearch();
                    if (found)
                    {
                        ++result.connect_runs;
                        if (firstSolution < 0.0)
                            firstSolution =
                                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                        s.pdef->clearSolutionPaths();
                        s.planner->addSeedPath(*found);
                        status = s.planner->solve(budget(share, limit));
                    }
                }
                result.iterations += s.planner->numIterations();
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
                rust::Vec<double> states;
                for (const ob::State *state : path->getStates())
                {
                    const double *q = stateValues(state);
                    for (std::size_t k = 0; k < n; ++k)
                        states.push_back(q[k]);
                }
                // Every exact path but the best is kept as another route.
                auto keepAsOther = [&](const rust::Vec<double> &other) {
                    for (double v : other)
                        result.other_paths.push_back(v);
                    result.other_path_states.push_back(other.size() / n);
                };
                if (!better)
                {
                    if (exact)
                        keepAsOther(states);
                    continue;
                }
                if (result.exact)
                    keepAsOther(result.path);
                result.solved = true;
                result.exact = exact;
                result.best_cost = cost;
                result.goal_distance = goalDistance;
                result.path = std::move(states);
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
