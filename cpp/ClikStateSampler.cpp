#include "rmplan/ClikStateSampler.hpp"

#include "internal.hpp"
#include "rmplan/JointStateSpace.hpp"

#include <ompl/base/spaces/RealVectorStateSpace.h>

#include <algorithm>

namespace rmplan
{
    namespace
    {
        const ompl::base::RealVectorBounds &boundsOf(const ompl::base::StateSpace *space)
        {
            return space->as<ompl::base::RealVectorStateSpace>()->getBounds();
        }
    }  // namespace

    ClikStateSampler::ClikStateSampler(const ompl::base::StateSpace *space, ClikSolverPtr solver, WorkspaceBox box,
                                       unsigned attempts, std::optional<std::uint32_t> seed)
      : StateSampler(space), solver_(std::move(solver)), box_(box), attempts_(attempts)
    {
        if (space->getDimension() != solver_->robot()->dof())
            throw std::runtime_error("ClikStateSampler: state space dimension differs from the robot's dof");
        if (seed)
            rng_.setLocalSeed(*seed);
    }

    void ClikStateSampler::sampleUniform(ompl::base::State *state)
    {
        double *q = stateValues(state);
        for (unsigned i = 0; i < attempts_; ++i)
        {
            std::array<double, 3> target;
            for (int a = 0; a < 3; ++a)
                target[a] = rng_.uniformReal(box_.min[a], box_.max[a]);
            // The schedule of the nullspace descent lives in the Rust core (`clik::sample_descends`), shared with
            // the Python sampler.
            const bool descend = ffi::clik_sample_descends(drawn_);
            ++drawn_;
            if (solver_->solve(target, nullptr, q, descend))
            {
                // CLIK leaves continuous joints unwrapped; the space wraps them (and the limits hold already).
                space_->enforceBounds(state);
                return;
            }
        }
        ++fallbacks_;
        uniformJoints(boundsOf(space_), rng_, q);
    }

    void ClikStateSampler::sampleUniformNear(ompl::base::State *state, const ompl::base::State *near, double distance)
    {
        uniformJointsNear(space_, rng_, state, near, distance);
    }

    void ClikStateSampler::sampleGaussian(ompl::base::State *state, const ompl::base::State *mean, double stdDev)
    {
        gaussianJoints(space_, rng_, state, mean, stdDev);
    }

    ompl::base::StateSamplerAllocator clikStateSamplerAllocator(ClikSolverPtr solver, WorkspaceBox box,
                                                                std::optional<std::uint32_t> seed)
    {
        return [solver, box, seed](const ompl::base::StateSpace *space) {
            return std::make_shared<ClikStateSampler>(space, solver, box, 10, seed);
        };
    }
}  // namespace rmplan
