#include "rmplan/SafeTimeObjective.hpp"

#include "internal.hpp"

#include <ompl/base/spaces/RealVectorStateSpace.h>

namespace rmplan
{
    struct SafeTimeObjective::Impl
    {
        rust::Box<ffi::SafeTimeHandle> handle;
    };

    SafeTimeObjective::SafeTimeObjective(const ompl::base::SpaceInformationPtr &si, RobotPtr robot,
                                         SafeTimeOptions options)
      : OptimizationObjective(si), robot_(std::move(robot)), options_(std::move(options))
    {
        if (si->getStateDimension() != robot_->dof())
            throw std::runtime_error("SafeTimeObjective: state space dimension differs from the robot's dof");
        auto handle =
            callRust([&] { return ffi::new_safe_time_objective(*robot_->impl().handle, toBridge(options_)); });
        impl_ = std::make_unique<Impl>(Impl{std::move(handle)});
        description_ = "Cycle time within ISO/TS 15066 (" + options_.region + ")";
    }

    SafeTimeObjective::~SafeTimeObjective() = default;

    ompl::base::Cost SafeTimeObjective::stateCost(const ompl::base::State *) const
    {
        return identityCost();
    }

    ompl::base::Cost SafeTimeObjective::motionCost(const ompl::base::State *s1, const ompl::base::State *s2) const
    {
        const std::size_t n = robot_->dof();
        return ompl::base::Cost(impl_->handle->motion_cost(slice(stateValues(s1), n), slice(stateValues(s2), n)));
    }

    ompl::base::Cost SafeTimeObjective::motionCostHeuristic(const ompl::base::State *s1,
                                                            const ompl::base::State *s2) const
    {
        const std::size_t n = robot_->dof();
        return ompl::base::Cost(impl_->handle->motion_cost_heuristic(slice(stateValues(s1), n), slice(stateValues(s2), n)));
    }
}  // namespace rmplan
