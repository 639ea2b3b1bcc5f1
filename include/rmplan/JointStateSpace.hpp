// rmplan::JointStateSpace — OMPL's RealVectorStateSpace over a robot's joints, bounded by its limits, with
// continuous joints wrapped like OMPL's SO2StateSpace.
#pragma once

#include "rmplan/Robot.hpp"

#include <ompl/base/spaces/RealVectorStateSpace.h>

#include <vector>

namespace rmplan
{
    /// One dimension per joint, named after it, bounded by the joint limits. Continuous joints (no limits) take
    /// values in [-pi, pi] and wrap around: distances and interpolation go the short way round, enforceBounds
    /// wraps them (and clamps the others), and satisfiesBounds accepts any wrapped value. A configuration such as
    /// 4 rad on a continuous joint is the state -2.28 rad; rmplan's planning API unwraps its paths again.
    class JointStateSpace : public ompl::base::RealVectorStateSpace
    {
    public:
        explicit JointStateSpace(RobotPtr robot);

        const RobotPtr &robot() const
        {
            return robot_;
        }

        /// Whether joint k is continuous (wrapped).
        bool isContinuous(std::size_t k) const
        {
            return continuous_[k];
        }
        /// Wrap the continuous joints of `state` into [-pi, pi]; other joints are left as they are.
        void wrapContinuous(ompl::base::State *state) const;

        double distance(const ompl::base::State *a, const ompl::base::State *b) const override;
        void interpolate(const ompl::base::State *from, const ompl::base::State *to, double t,
                         ompl::base::State *state) const override;
        void enforceBounds(ompl::base::State *state) const override;
        bool satisfiesBounds(const ompl::base::State *state) const override;
        double getMaximumExtent() const override;

        /// Joint values of a state of this space.
        static const double *values(const ompl::base::State *state)
        {
            return state->as<StateType>()->values;
        }

    private:
        RobotPtr robot_;
        std::vector<bool> continuous_;
    };
}  // namespace rmplan
