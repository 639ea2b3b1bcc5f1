// rmplan::TipPoseGoal — "tip within a tolerance of a position and within an angle of an orientation", the pose
// goal of the source paper's task (its Eq. 15 has the orientation term), sampled by 6-D CLIK.
#pragma once

#include "rmplan/TipPositionGoal.hpp"

#include <array>

namespace rmplan
{
    class TipPoseGoal : public TipPositionGoal
    {
    public:
        /// The goal: the tip within `tolerance` (m) of `position` and its frame within `orientationTolerance` (rad,
        /// the angle of the rotation between them) of `orientation` (row-major rotation, world axes). `solver` samples
        /// the goal states and must target that orientation (ClikOptions::orientation): the task is then 6-D, and
        /// its nullspace RM descent acts where the robot is redundant (the Panda; none is left on a 6-joint arm).
        /// std::runtime_error for a solver without that orientation or a tolerance that is not positive.
        TipPoseGoal(const ompl::base::SpaceInformationPtr &si, ClikSolverPtr solver, std::array<double, 3> position,
                    double tolerance, std::array<double, 9> orientation, double orientationTolerance);

        /// max(position error, tolerance / orientationTolerance x rotation angle): below tolerance() exactly when
        /// both errors are within their tolerances, and a position-like distance for OMPL's approximate solutions.
        double distanceGoal(const ompl::base::State *state) const override;
        /// The position error (m) and the rotation angle to the goal orientation (rad) of `state`.
        std::array<double, 2> errors(const ompl::base::State *state) const;

        const std::array<double, 9> &orientation() const
        {
            return orientation_;
        }
        double orientationTolerance() const
        {
            return orientationTolerance_;
        }

    private:
        std::array<double, 9> orientation_;
        double orientationTolerance_;
    };
}  // namespace rmplan
