#include "rmplan/ReflectedMassObjective.hpp"

#include "internal.hpp"

#include <ompl/base/spaces/RealVectorStateSpace.h>

namespace rmplan
{
    struct ReflectedMassObjective::Impl
    {
        rust::Box<ffi::ObjectiveHandle> handle;
    };

    namespace
    {
        const double *values(const ompl::base::State *s)
        {
            return s->as<ompl::base::RealVectorStateSpace::StateType>()->values;
        }
    }  // namespace

    ReflectedMassObjective::ReflectedMassObjective(const ompl::base::SpaceInformationPtr &si, RobotPtr robot,
                                                   ObjectiveOptions options)
      : OptimizationObjective(si), robot_(std::move(robot)), options_(std::move(options))
    {
        if (si->getStateDimension() != robot_->dof())
            throw std::runtime_error("ReflectedMassObjective: state space dimension differs from the robot's dof");
        auto handle = callRust([&] { return ffi::new_objective(*robot_->impl().handle, toBridge(options_)); });
        impl_ = std::make_unique<Impl>(Impl{std::move(handle)});
        description_ = options_.maximize ? "Reflected mass (maximise)" : "Reflected mass (minimise)";
    }

    ReflectedMassObjective::~ReflectedMassObjective() = default;

    ompl::base::Cost ReflectedMassObjective::stateCost(const ompl::base::State *s) const
    {
        return ompl::base::Cost(impl_->handle->state_cost(slice(values(s), robot_->dof())));
    }

    ompl::base::Cost ReflectedMassObjective::motionCost(const ompl::base::State *s1, const ompl::base::State *s2) const
    {
        const std::size_t n = robot_->dof();
        return ompl::base::Cost(impl_->handle->motion_cost(slice(values(s1), n), slice(values(s2), n)));
    }
}  // namespace rmplan
