// rmplan::TipPositionGoal — "tip within a tolerance of a position" (optionally with an orientation), sampled by
// the CLIK solver.
#pragma once

#include "rmplan/ClikSolver.hpp"

#include <ompl/base/SpaceInformation.h>
#include <ompl/base/goals/GoalSampleableRegion.h>
#include <ompl/util/RandomNumbers.h>

#include <array>
#include <cstdint>
#include <optional>

namespace rmplan
{
    class TipPositionGoal : public ompl::base::GoalSampleableRegion
    {
    public:
        /// Metres of goal distance per radian of orientation error, when an orientation is required.
        static constexpr double kOrientationWeight = 0.1;

        /// The goal region is satisfied where distanceGoal() < tolerance. With `orientation` (row-major rotation
        /// of the tip frame) the distance adds kOrientationWeight x the rotation angle to the position error.
        /// Goal states are sampled by `solver` (give it the same orientation to reach it).
        TipPositionGoal(const ompl::base::SpaceInformationPtr &si, ClikSolverPtr solver,
                        std::array<double, 3> position, double tolerance,
                        std::optional<std::array<double, 9>> orientation = std::nullopt);

        double distanceGoal(const ompl::base::State *state) const override;
        /// CLIK to the goal from the nearest known configuration, then from random ones; keeps the first valid
        /// solution. After `attempts` failures it returns the last attempt (RRT* then rejects the motion to it).
        void sampleGoal(ompl::base::State *state) const override;
        unsigned int maxSampleCount() const override;

        /// A local seed for the random restarts of sampleGoal (repeatable runs).
        void setLocalSeed(std::uint32_t seed)
        {
            rng_.setLocalSeed(seed);
        }

        const std::array<double, 3> &position() const
        {
            return position_;
        }

    private:
        ClikSolverPtr solver_;
        std::array<double, 3> position_;
        std::optional<std::array<double, 9>> orientation_;
        mutable ompl::RNG rng_;
        unsigned attempts_{10};
    };
}  // namespace rmplan
