#include "rmplan/RRTstarRM.hpp"

#include "rmplan/JointStateSpace.hpp"

#include <ompl/base/goals/GoalRegion.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace rmplan
{
    namespace
    {
        void setValues(const ompl::base::SpaceInformation &si, ompl::base::State *state,
                       const std::vector<double> &values)
        {
            auto *out = state->as<ompl::base::RealVectorStateSpace::StateType>()->values;
            std::copy(values.begin(), values.end(), out);
            // Seed paths may carry continuous joints unwrapped.
            if (const auto *joints = dynamic_cast<const JointStateSpace *>(si.getStateSpace().get()))
                joints->wrapContinuous(state);
        }
    }  // namespace

    RRTstarRM::RRTstarRM(const ompl::base::SpaceInformationPtr &si) : RRTstar(si)
    {
        setName("RRTstarRM");
    }

    void RRTstarRM::addSeedPath(const std::vector<std::vector<double>> &waypoints)
    {
        const std::size_t n = si_->getStateDimension();
        for (const auto &w : waypoints)
        {
            if (w.size() != n)
                throw std::runtime_error("RRTstarRM::addSeedPath: every waypoint needs " + std::to_string(n) +
                                            " values");
            for (double v : w)
                if (!std::isfinite(v))
                    throw std::runtime_error("RRTstarRM::addSeedPath: a waypoint value is not finite");
        }
        if (!waypoints.empty())
            pendingSeeds_.push_back(waypoints);
    }

    void RRTstarRM::clear()
    {
        RRTstar::clear();
        seededStates_ = 0;
        seededGoals_ = 0;
    }

    ompl::base::PlannerStatus RRTstarRM::solve(const ompl::base::PlannerTerminationCondition &ptc)
    {
        // setup() resets bestCost_, so seeds go in here, after checkValidity() has run it.
        checkValidity();
        // Add the start states exactly as RRTstar::solve does; it then finds none left to add.
        while (const ompl::base::State *st = pis_.nextStart())
        {
            auto *motion = new Motion(si_);
            si_->copyState(motion->state, st);
            motion->cost = opt_->identityCost();
            nn_->add(motion);
            startMotions_.push_back(motion);
        }
        if (!startMotions_.empty())
            insertSeedPaths();
        return RRTstar::solve(ptc);
    }

    void RRTstarRM::insertSeedPaths()
    {
        const auto *goal = dynamic_cast<const ompl::base::GoalRegion *>(pdef_->getGoal().get());
        seedCosts_.clear();
        for (const auto &seed : pendingSeeds_)
        {
            double seedCost = std::numeric_limits<double>::infinity();
            ompl::base::State *first = si_->allocState();
            setValues(*si_, first, seed.front());
            // Hang the seed off the start state nearest to its first waypoint.
            Motion *parent = startMotions_.front();
            for (Motion *s : startMotions_)
                if (si_->distance(s->state, first) < si_->distance(parent->state, first))
                    parent = s;
            const std::size_t begin = si_->equalStates(parent->state, first) ? 1 : 0;
            si_->freeState(first);

            std::size_t kept = 0;
            for (std::size_t i = begin; i < seed.size(); ++i)
            {
                auto *motion = new Motion(si_);
                setValues(*si_, motion->state, seed[i]);
                if (!si_->isValid(motion->state) || !si_->checkMotion(parent->state, motion->state))
                {
                    si_->freeState(motion->state);
                    motion->state = nullptr;
                    delete motion;
                    break;
                }
                motion->parent = parent;
                motion->incCost = opt_->motionCost(parent->state, motion->state);
                motion->cost = opt_->combineCosts(parent->cost, motion->incCost);
                parent->children.push_back(motion);
                nn_->add(motion);
                ++kept;
                double distance = 0.0;
                if (goal && goal->isSatisfied(motion->state, &distance))
                {
                    motion->inGoal = true;
                    goalMotions_.push_back(motion);
                    ++seededGoals_;
                    seedCost = std::min(seedCost, motion->cost.value());
                    if (!bestGoalMotion_ || opt_->isCostBetterThan(motion->cost, bestCost_))
                    {
                        bestGoalMotion_ = motion;
                        bestCost_ = motion->cost;
                    }
                }
                parent = motion;
            }
            seededStates_ += kept;
            seedCosts_.push_back(seedCost);
            OMPL_INFORM("%s: seed path kept %zu of %zu waypoints", getName().c_str(), kept, seed.size() - begin);
        }
        pendingSeeds_.clear();
    }
}  // namespace rmplan
