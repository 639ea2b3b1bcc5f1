#include "rmplan/ReflectedMassObjective.hpp"

#include "internal.hpp"
#include "rmplan/TipPositionGoal.hpp"

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/samplers/InformedStateSampler.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>

namespace rmplan
{
    struct ReflectedMassObjective::Impl
    {
        rust::Box<ffi::ObjectiveHandle> handle;
    };

    namespace
    {
        /// OMPL's RejectionInfSampler, but drawing from the space's own sampler (the CLIK sampler, when its
        /// allocator is set) where OMPL's draws uniform joint values.
        class SpaceRejectionSampler : public ompl::base::InformedSampler
        {
        public:
            SpaceRejectionSampler(const ompl::base::ProblemDefinitionPtr &pdef, unsigned int maxCalls)
              : InformedSampler(pdef, maxCalls), base_(space_->allocStateSampler())
            {
            }

            bool sampleUniform(ompl::base::State *state, const ompl::base::Cost &maxCost) override
            {
                for (unsigned int i = 0; i < numIters_; ++i)
                {
                    base_->sampleUniform(state);
                    if (opt_->isCostBetterThan(heuristicSolnCost(state), maxCost))
                        return true;
                }
                return false;
            }

            bool sampleUniform(ompl::base::State *state, const ompl::base::Cost &minCost,
                               const ompl::base::Cost &maxCost) override
            {
                for (unsigned int i = 0; i < numIters_; ++i)
                {
                    base_->sampleUniform(state);
                    const ompl::base::Cost c = heuristicSolnCost(state);
                    if (opt_->isCostBetterThan(c, maxCost) && !opt_->isCostBetterThan(c, minCost))
                        return true;
                }
                return false;
            }

            bool hasInformedMeasure() const override
            {
                return false;
            }

            double getInformedMeasure(const ompl::base::Cost &) const override
            {
                return space_->getMeasure();
            }

        private:
            ompl::base::StateSamplerPtr base_;
        };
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
        setCostToGoHeuristic([this](const ompl::base::State *s, const ompl::base::Goal *goal) {
            const auto *tip = dynamic_cast<const TipPositionGoal *>(goal);
            if (tip == nullptr || tip->solver()->robot() != robot_)
                return identityCost();  // the trivial bound
            return ompl::base::Cost(
                impl_->handle->tip_cost_to_go(slice(stateValues(s), robot_->dof()), tip->position(), tip->tolerance()));
        });
    }

    ReflectedMassObjective::~ReflectedMassObjective() = default;

    ompl::base::Cost ReflectedMassObjective::stateCost(const ompl::base::State *s) const
    {
        return ompl::base::Cost(impl_->handle->state_cost(slice(stateValues(s), robot_->dof())));
    }

    ompl::base::Cost ReflectedMassObjective::motionCost(const ompl::base::State *s1, const ompl::base::State *s2) const
    {
        const std::size_t n = robot_->dof();
        return ompl::base::Cost(impl_->handle->motion_cost(slice(stateValues(s1), n), slice(stateValues(s2), n)));
    }

    ompl::base::InformedSamplerPtr ReflectedMassObjective::allocInformedStateSampler(
        const ompl::base::ProblemDefinitionPtr &probDefn, unsigned int maxNumberCalls) const
    {
        return std::make_shared<SpaceRejectionSampler>(probDefn, maxNumberCalls);
    }

    ompl::base::Cost ReflectedMassObjective::motionCostHeuristic(const ompl::base::State *s1,
                                                                 const ompl::base::State *s2) const
    {
        const std::size_t n = robot_->dof();
        return ompl::base::Cost(impl_->handle->motion_cost_heuristic(slice(stateValues(s1), n), slice(stateValues(s2), n)));
    }
}  // namespace rmplan
