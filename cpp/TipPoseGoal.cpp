#include "rmplan/TipPoseGoal.hpp"

#include "internal.hpp"

#include <ompl/base/spaces/RealVectorStateSpace.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rmplan
{
    TipPoseGoal::TipPoseGoal(const ompl::base::SpaceInformationPtr &si, ClikSolverPtr solver,
                             std::array<double, 3> position, double tolerance, std::array<double, 9> orientation,
                             double orientationTolerance)
      : TipPositionGoal(si, solver, position, tolerance)
      , orientation_(orientation)
      , orientationTolerance_(orientationTolerance)
    {
        if (!(orientationTolerance > 0.0) || !std::isfinite(orientationTolerance))
            throw std::runtime_error("TipPoseGoal: orientation tolerance must be positive");
        const auto &target = solver->options().orientation;
        bool same = target.has_value();
        for (std::size_t i = 0; same && i < 9; ++i)
            same = std::abs((*target)[i] - orientation[i]) <= 1e-9;
        if (!same)
            throw std::runtime_error(
                "TipPoseGoal: the solver must target the goal orientation (ClikOptions::orientation)");
    }

    std::array<double, 2> TipPoseGoal::errors(const ompl::base::State *state) const
    {
        const double *q = state->as<ompl::base::RealVectorStateSpace::StateType>()->values;
        const auto &robot = *solver()->robot();
        const auto pose = callRust([&] { return robot.impl().handle->tip_pose(slice(q, robot.dof())); });
        double d2 = 0.0;
        for (int a = 0; a < 3; ++a)
            d2 += (pose[9 + a] - position()[a]) * (pose[9 + a] - position()[a]);
        // The angle of R_goal R^T from its trace.
        double trace = 0.0;
        for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 3; ++k)
                trace += orientation_[3 * i + k] * pose[3 * i + k];
        return {std::sqrt(d2), std::acos(std::clamp((trace - 1.0) / 2.0, -1.0, 1.0))};
    }

    double TipPoseGoal::distanceGoal(const ompl::base::State *state) const
    {
        const auto e = errors(state);
        return std::max(e[0], tolerance() / orientationTolerance_ * e[1]);
    }
}  // namespace rmplan
