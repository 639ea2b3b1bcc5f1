#include "rmplan/TipPositionGoal.hpp"

#include "internal.hpp"

#include <ompl/base/spaces/RealVectorStateSpace.h>

#include <algorithm>
#include <cmath>

namespace rmplan
{
    namespace
    {
        double *values(ompl::base::State *state)
        {
            return state->as<ompl::base::RealVectorStateSpace::StateType>()->values;
        }

        /// Half-width (rad or m per joint) of the perturbation that restarts CLIK near an earlier goal sample.
        constexpr double kRestartSpread = 0.3;
        /// Earlier samples kept for restarts and the distinctness check.
        constexpr std::size_t kKeptSamples = 256;
        /// Joint-space distance below which a solution is the same state as an earlier sample.
        constexpr double kSameState = 1e-9;
    }  // namespace

    TipPositionGoal::TipPositionGoal(const ompl::base::SpaceInformationPtr &si, ClikSolverPtr solver,
                                     std::array<double, 3> position, double tolerance,
                                     std::optional<std::array<double, 9>> orientation)
      : GoalSampleableRegion(si)
      , solver_(std::move(solver))
      , position_(position)
      , orientation_(orientation)
    {
        if (!(tolerance > 0.0) || !std::isfinite(tolerance))
            throw std::runtime_error("TipPositionGoal: tolerance must be positive");
        if (si->getStateDimension() != solver_->robot()->dof())
            throw std::runtime_error("TipPositionGoal: state space dimension differs from the robot's dof");
        setThreshold(tolerance);
    }

    double TipPositionGoal::distanceGoal(const ompl::base::State *state) const
    {
        const double *q = state->as<ompl::base::RealVectorStateSpace::StateType>()->values;
        const auto &robot = *solver_->robot();
        const auto pose = callRust([&] { return robot.impl().handle->tip_pose(slice(q, robot.dof())); });
        double d2 = 0.0;
        for (int a = 0; a < 3; ++a)
            d2 += (pose[9 + a] - position_[a]) * (pose[9 + a] - position_[a]);
        double distance = std::sqrt(d2);
        if (orientation_)
        {
            // angle of R_goal R^T from its trace
            const auto &g = *orientation_;
            double trace = 0.0;
            for (int i = 0; i < 3; ++i)
                for (int k = 0; k < 3; ++k)
                    trace += g[3 * i + k] * pose[3 * i + k];
            distance += kOrientationWeight * std::acos(std::clamp((trace - 1.0) / 2.0, -1.0, 1.0));
        }
        return distance;
    }

    bool TipPositionGoal::trySampleGoal(ompl::base::State *state) const
    {
        std::lock_guard<std::mutex> lock(mutex_);
        const auto &bounds = si_->getStateSpace()->as<ompl::base::RealVectorStateSpace>()->getBounds();
        const std::size_t n = bounds.low.size();
        double *q = values(state);
        const auto isNew = [&] {
            for (const auto &s : samples_)
            {
                double d2 = 0.0;
                for (std::size_t k = 0; k < n; ++k)
                    d2 += (q[k] - s[k]) * (q[k] - s[k]);
                if (d2 <= kSameState * kSameState)
                    return false;
            }
            return true;
        };
        ompl::base::State *seed = si_->allocState();
        double *r = values(seed);
        bool found = false;
        for (unsigned i = 0; i < attempts_ && !found; ++i)
        {
            const double *from = nullptr;  // the first sample: from the nearest known configuration
            if (!samples_.empty() && i < attempts_ / 2)
            {
                // The nearest known configuration is now an earlier goal sample, which CLIK would return again.
                const auto &base = samples_[rng_.uniformInt(0, static_cast<int>(samples_.size()) - 1)];
                for (std::size_t k = 0; k < n; ++k)
                    r[k] = std::clamp(base[k] + rng_.uniformReal(-kRestartSpread, kRestartSpread), bounds.low[k],
                                      bounds.high[k]);
                from = r;
            }
            else if (i > 0 || !samples_.empty())
            {
                uniformJoints(bounds, rng_, r);
                from = r;
            }
            // Goal samples alternate between the solver's nullspace RM descent and plain CLIK: descended goal
            // states alone can all lie where the tree cannot reach them (cube tasks ending at C2 or C13 in the
            // paper scene went unsolved), plain ones alone leave RM at the goal to chance.
            const bool descend = drawn_ % 2 == 1;
            if (!solver_->solve(position_, from, q, descend))
                continue;
            si_->enforceBounds(state);
            found = isSatisfied(state) && si_->isValid(state) && isNew();
        }
        si_->freeState(seed);
        ++drawn_;
        if (!found)
        {
            ++failed_;
            for (std::size_t k = 0; k < n; ++k)
                q[k] = bounds.high[k] + 1.0;
            return false;
        }
        if (samples_.size() < kKeptSamples)
            samples_.emplace_back(q, q + n);
        else
            std::copy(q, q + n, samples_[nextReplaced_++ % kKeptSamples].begin());
        return true;
    }

    void TipPositionGoal::sampleGoal(ompl::base::State *state) const
    {
        trySampleGoal(state);
    }

    unsigned int TipPositionGoal::maxSampleCount() const
    {
        return maxSampleCount_;
    }

    std::array<std::uint64_t, 2> TipPositionGoal::sampleStatistics() const
    {
        std::lock_guard<std::mutex> lock(mutex_);
        return {drawn_, failed_};
    }
}  // namespace rmplan
