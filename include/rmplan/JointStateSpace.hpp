// rmplan::JointStateSpace — OMPL's RealVectorStateSpace over a robot's joints, bounded by its limits.
#pragma once

#include "rmplan/Robot.hpp"

#include <ompl/base/spaces/RealVectorStateSpace.h>

namespace rmplan
{
    class JointStateSpace : public ompl::base::RealVectorStateSpace
    {
    public:
        /// One dimension per joint, named after it. Continuous joints (no limits) get [-continuousRange,
        /// continuousRange].
        explicit JointStateSpace(RobotPtr robot, double continuousRange = 3.141592653589793);

        const RobotPtr &robot() const
        {
            return robot_;
        }

        /// Joint values of a state of this space.
        static const double *values(const ompl::base::State *state)
        {
            return state->as<StateType>()->values;
        }

    private:
        RobotPtr robot_;
    };
}  // namespace rmplan
