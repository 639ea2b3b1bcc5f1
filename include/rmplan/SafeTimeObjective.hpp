#pragma once

#include "rmplan/Robot.hpp"

#include <ompl/base/OptimizationObjective.h>

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace rmplan
{
    /// Settings of SafeTimeObjective.
    struct SafeTimeOptions
    {
        /// An ISO/TS 15066 body region (a name of `rmplan iso15066`, or a unique start of one: "chest", "hands").
        std::string region = "chest";
        /// Joint speed limits (rad/s, m/s), one per joint; empty: the URDF's.
        std::vector<double> velocityLimits;
        /// A fixed contact direction (base axes, unit); none: along the tip's direction of travel.
        std::optional<std::array<double, 3>> contactDirection;
        /// Joint travel (rad) between evaluations along a motion; infinity: the two ends only.
        double resolution = 0.2;
    };

    /// The cycle-time objective: the cost of a motion is the least time it takes within the joint speed limits and
    /// the region's ISO/TS 15066 transient-contact speed v_max = F / sqrt(mu k), mu from the reflected mass along
    /// the contact direction (seconds). The math is rmplan's (Rust); per-state positions and inverse linear
    /// inertias are cached, so RM along every neighbour's direction of travel costs a few multiplications.
    class SafeTimeObjective : public ompl::base::OptimizationObjective
    {
    public:
        SafeTimeObjective(const ompl::base::SpaceInformationPtr &si, RobotPtr robot, SafeTimeOptions options = {});
        ~SafeTimeObjective() override;

        /// Zero: a time is a property of motions, not of states.
        ompl::base::Cost stateCost(const ompl::base::State *s) const override;
        ompl::base::Cost motionCost(const ompl::base::State *s1, const ompl::base::State *s2) const override;
        /// The joints' time at their speed limits (max over joints of |dq| / v): admissible.
        ompl::base::Cost motionCostHeuristic(const ompl::base::State *s1, const ompl::base::State *s2) const override;

        const SafeTimeOptions &options() const
        {
            return options_;
        }

    private:
        struct Impl;
        RobotPtr robot_;
        SafeTimeOptions options_;
        std::unique_ptr<Impl> impl_;
    };
}  // namespace rmplan
