#include "rmplan/JointStateSpace.hpp"

#include <cmath>
#include <limits>

namespace rmplan
{
    namespace
    {
        constexpr double kPi = 3.141592653589793;

        /// `v` wrapped into [-pi, pi].
        double wrapAngle(double v)
        {
            return std::remainder(v, 2.0 * kPi);
        }
    }  // namespace

    JointStateSpace::JointStateSpace(RobotPtr robot) : RealVectorStateSpace(robot->dof()), robot_(std::move(robot))
    {
        setName("Joints" + getName());
        ompl::base::RealVectorBounds bounds(robot_->dof());
        for (std::size_t k = 0; k < robot_->dof(); ++k)
        {
            const double lo = robot_->lowerLimits()[k], hi = robot_->upperLimits()[k];
            const bool continuous = !std::isfinite(lo) && !std::isfinite(hi);
            continuous_.push_back(continuous);
            bounds.setLow(k, continuous ? -kPi : lo);
            bounds.setHigh(k, continuous ? kPi : hi);
            setDimensionName(k, robot_->jointNames()[k]);
        }
        setBounds(bounds);
    }

    void JointStateSpace::wrapContinuous(ompl::base::State *state) const
    {
        double *q = state->as<StateType>()->values;
        for (std::size_t k = 0; k < dimension_; ++k)
            if (continuous_[k])
                q[k] = wrapAngle(q[k]);
    }

    double JointStateSpace::distance(const ompl::base::State *a, const ompl::base::State *b) const
    {
        const double *qa = values(a), *qb = values(b);
        double d2 = 0.0;
        for (std::size_t k = 0; k < dimension_; ++k)
        {
            const double d = continuous_[k] ? wrapAngle(qb[k] - qa[k]) : qb[k] - qa[k];
            d2 += d * d;
        }
        return std::sqrt(d2);
    }

    void JointStateSpace::interpolate(const ompl::base::State *from, const ompl::base::State *to, double t,
                                      ompl::base::State *state) const
    {
        const double *a = values(from), *b = values(to);
        double *q = state->as<StateType>()->values;
        for (std::size_t k = 0; k < dimension_; ++k)
            q[k] = continuous_[k] ? wrapAngle(a[k] + t * wrapAngle(b[k] - a[k])) : a[k] + t * (b[k] - a[k]);
    }

    void JointStateSpace::enforceBounds(ompl::base::State *state) const
    {
        wrapContinuous(state);
        RealVectorStateSpace::enforceBounds(state);
    }

    bool JointStateSpace::satisfiesBounds(const ompl::base::State *state) const
    {
        // The same slack as RealVectorStateSpace; NaN is never within bounds.
        const double eps = std::numeric_limits<double>::epsilon();
        const double *q = values(state);
        for (std::size_t k = 0; k < dimension_; ++k)
        {
            if (continuous_[k] ? !std::isfinite(q[k]) || std::abs(q[k]) > kPi + 1e-9
                               : !(q[k] + eps >= bounds_.low[k] && q[k] - eps <= bounds_.high[k]))
                return false;
        }
        return true;
    }

    double JointStateSpace::getMaximumExtent() const
    {
        // A continuous joint's farthest point is half a turn away.
        double e2 = 0.0;
        for (std::size_t k = 0; k < dimension_; ++k)
        {
            const double range = continuous_[k] ? kPi : bounds_.high[k] - bounds_.low[k];
            e2 += range * range;
        }
        return std::sqrt(e2);
    }
}  // namespace rmplan
