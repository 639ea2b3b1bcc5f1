// rmplan::ClikStateSampler — an OMPL state sampler that draws tip positions in a workspace box and turns them
// into configurations with rmplan::ClikSolver.
#pragma once

#include "rmplan/ClikSolver.hpp"

#include <ompl/base/StateSampler.h>
#include <ompl/base/StateSpace.h>

#include <array>
#include <cstdint>
#include <optional>

namespace rmplan
{
    /// Axis-aligned box of tip positions (base frame, metres).
    struct WorkspaceBox
    {
        std::array<double, 3> min{{-1.0, -1.0, 0.0}};
        std::array<double, 3> max{{1.0, 1.0, 1.0}};
    };

    /// OMPL state sampler: sampleUniform draws a tip position uniformly in the workspace box and solves for it
    /// with the CLIK solver. Of its first 600 solves only one in 3 uses the solver's
    /// nullspace RM descent (the others are plain CLIK, which grow the tree before the descent pulls it to low RM);
    /// every later solve uses it. After `attempts` failed solves it falls back to a uniform joint sample.
    /// sampleUniformNear and sampleGaussian perturb the joints (uniformly / normally) within the bounds, wrapping
    /// the continuous joints of a rmplan::JointStateSpace.
    /// The space must be a RealVectorStateSpace over the robot's joints (e.g. rmplan::JointStateSpace).
    class ClikStateSampler : public ompl::base::StateSampler
    {
    public:
        /// `seed`: a local seed for this sampler's random numbers (repeatable runs); default: OMPL's global one.
        ClikStateSampler(const ompl::base::StateSpace *space, ClikSolverPtr solver, WorkspaceBox box,
                         unsigned attempts = 10, std::optional<std::uint32_t> seed = std::nullopt);

        void sampleUniform(ompl::base::State *state) override;
        void sampleUniformNear(ompl::base::State *state, const ompl::base::State *near, double distance) override;
        void sampleGaussian(ompl::base::State *state, const ompl::base::State *mean, double stdDev) override;

        /// Samples that fell back to joint-space uniform sampling.
        std::uint64_t fallbacks() const
        {
            return fallbacks_;
        }


    private:
        ClikSolverPtr solver_;
        WorkspaceBox box_;
        unsigned attempts_;
        std::uint64_t fallbacks_{0};
        std::uint64_t drawn_{0};
    };

    /// For StateSpace::setStateSamplerAllocator. With `seed`, every sampler it makes draws the same numbers.
    ompl::base::StateSamplerAllocator clikStateSamplerAllocator(ClikSolverPtr solver, WorkspaceBox box,
                                                                std::optional<std::uint32_t> seed = std::nullopt);
}  // namespace rmplan
