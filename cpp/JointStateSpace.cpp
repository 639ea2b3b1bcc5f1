#include "rmplan/JointStateSpace.hpp"

#include <cmath>

namespace rmplan
{
    JointStateSpace::JointStateSpace(RobotPtr robot, double continuousRange)
      : RealVectorStateSpace(robot->dof()), robot_(std::move(robot))
    {
        setName("Joints" + getName());
        ompl::base::RealVectorBounds bounds(robot_->dof());
        for (std::size_t k = 0; k < robot_->dof(); ++k)
        {
            const double lo = robot_->lowerLimits()[k], hi = robot_->upperLimits()[k];
            bounds.setLow(k, std::isfinite(lo) ? lo : -continuousRange);
            bounds.setHigh(k, std::isfinite(hi) ? hi : continuousRange);
            setDimensionName(k, robot_->jointNames()[k]);
        }
        setBounds(bounds);
    }
}  // namespace rmplan
