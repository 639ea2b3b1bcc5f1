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
        // The math is Rust's (spatial::rotation_angle, robust near 0 and pi), as everywhere else.
        const auto e = callRust(
            [&] { return robot.impl().handle->tip_pose_errors(slice(q, robot.dof()), position(), orientation_); });
        return {e[0], e[1]};
    }

    double TipPoseGoal::distanceGoal(const ompl::base::State *state) const
    {
        const auto e = errors(state);
        return std::max(e[0], tolerance() / orientationTolerance_ * e[1]);
    }
}  // namespace rmplan
