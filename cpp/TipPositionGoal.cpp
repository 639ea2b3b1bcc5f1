#include "rmplan/TipPositionGoal.hpp"

#include "internal.hpp"

#include <ompl/base/spaces/RealVectorStateSpace.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace rmplan
{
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

    void TipPositionGoal::sampleGoal(ompl::base::State *state) const
    {
        double *q = state->as<ompl::base::RealVectorStateSpace::StateType>()->values;
        ompl::base::State *near = si_->allocState();
        for (unsigned i = 0; i < attempts_; ++i)
        {
            const double *from = nullptr;
            if (i > 0)
            {
                // Restart from a random configuration.
                double *r = near->as<ompl::base::RealVectorStateSpace::StateType>()->values;
                uniformJoints(si_->getStateSpace()->as<ompl::base::RealVectorStateSpace>()->getBounds(), rng_, r);
                from = r;
            }
            if (!solver_->solve(position_, from, q))
                continue;
            si_->enforceBounds(state);  // wraps continuous joints; CLIK keeps the limits already
            if (si_->isValid(state))
            {
                if (std::getenv("RMPLAN_DEBUG"))
                    std::fprintf(stderr, "goal sample ok at attempt %u\n", i);
                break;
            }
            if (std::getenv("RMPLAN_DEBUG"))
                std::fprintf(stderr, "goal sample invalid at attempt %u\n", i);
        }
        si_->freeState(near);
    }

    unsigned int TipPositionGoal::maxSampleCount() const
    {
        return std::numeric_limits<unsigned int>::max();
    }
}  // namespace rmplan
