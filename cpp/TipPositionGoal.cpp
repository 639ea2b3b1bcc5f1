#include "rmplan/TipPositionGoal.hpp"

#include "internal.hpp"

#include <ompl/base/spaces/RealVectorStateSpace.h>

#include <algorithm>
#include <cmath>

namespace rmplan
{
    struct TipPositionGoal::Memory
    {
        rust::Box<ffi::GoalMemoryHandle> handle;
    };

    TipPositionGoal::~TipPositionGoal() = default;

    TipPositionGoal::TipPositionGoal(const ompl::base::SpaceInformationPtr &si, ClikSolverPtr solver,
                                     std::array<double, 3> position, double tolerance,
                                     std::optional<std::array<double, 9>> orientation)
      : GoalSampleableRegion(si)
      , solver_(std::move(solver))
      , position_(position)
      , orientation_(orientation)
      , memory_(std::make_unique<Memory>(Memory{ffi::new_goal_memory()}))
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
        double *q = stateValues(state);
        auto &memory = *memory_->handle;
        ompl::base::State *seed = si_->allocState();
        double *r = stateValues(seed);
        std::vector<double> offsets(n);
        bool found = false;
        for (unsigned i = 0; i < attempts_ && !found; ++i)
        {
            const double *from = nullptr;  // 0: from the nearest known configuration
            switch (memory.restart(i, attempts_))
            {
                case 1:
                {
                    const auto index = rng_.uniformInt(0, static_cast<int>(memory.sample_count()) - 1);
                    const double spread = ffi::goal_restart_spread();
                    for (std::size_t k = 0; k < n; ++k)
                        offsets[k] = rng_.uniformReal(-spread, spread);
                    callRust([&] {
                        memory.perturbed(static_cast<std::size_t>(index), slice(offsets.data(), n),
                                         slice(bounds.low.data(), n), slice(bounds.high.data(), n),
                                         rust::Slice<double>(r, n));
                    });
                    from = r;
                    break;
                }
                case 2:
                    uniformJoints(bounds, rng_, r);
                    from = r;
                    break;
                default:
                    break;
            }
            if (!solver_->solve(position_, from, q, memory.descends()))
                continue;
            si_->enforceBounds(state);
            found = isSatisfied(state) && si_->isValid(state) && memory.is_new(slice(q, n));
        }
        si_->freeState(seed);
        memory.record(found ? slice(q, n) : rust::Slice<const double>());
        if (!found)
        {
            for (std::size_t k = 0; k < n; ++k)
                q[k] = bounds.high[k] + 1.0;
            return false;
        }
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
        const auto statistics = memory_->handle->statistics();
        return {statistics[0], statistics[1]};
    }
}  // namespace rmplan
