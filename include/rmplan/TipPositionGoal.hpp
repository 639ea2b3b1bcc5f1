// rmplan::TipPositionGoal — "tip within a tolerance of a position" (optionally with an orientation), sampled by
// the CLIK solver.
#pragma once

#include "rmplan/ClikSolver.hpp"

#include <ompl/base/SpaceInformation.h>
#include <ompl/base/goals/GoalSampleableRegion.h>
#include <ompl/util/RandomNumbers.h>

#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

namespace rmplan
{
    class TipPositionGoal : public ompl::base::GoalSampleableRegion
    {
    public:
        /// Metres of goal distance per radian of orientation error, when an orientation is required.
        static constexpr double kOrientationWeight = 0.1;
        /// Default of maxSampleCount(): planners that take every goal sample up front (BIT*, AIT*, FMT*, the
        /// informed samplers) get this many distinct goal states.
        static constexpr unsigned kDefaultMaxSampleCount = 10;

        /// The goal region is satisfied where distanceGoal() < tolerance. With `orientation` (row-major rotation
        /// of the tip frame) the distance adds kOrientationWeight x the rotation angle to the position error.
        /// Goal states are sampled by `solver` (give it the same orientation to reach it).
        TipPositionGoal(const ompl::base::SpaceInformationPtr &si, ClikSolverPtr solver,
                        std::array<double, 3> position, double tolerance,
                        std::optional<std::array<double, 9>> orientation = std::nullopt);
        ~TipPositionGoal() override;

        double distanceGoal(const ompl::base::State *state) const override;

        /// A new goal state: CLIK to the goal position, the first time from the known configuration whose tip is
        /// nearest, later from a random perturbation of an earlier goal sample (so each sample is another state on
        /// the same IK branch), then from random configurations. A solution counts only when, after
        /// SpaceInformation::enforceBounds, it satisfies the goal, is valid and differs from the earlier samples.
        /// Every other sample uses the solver's nullspace RM descent, the others plain CLIK (descended goal states
        /// alone can all lie where the tree cannot reach them). False after `attempts` failures; the state then
        /// lies outside the space bounds.
        bool trySampleGoal(ompl::base::State *state) const;
        /// trySampleGoal(). A failed sample lies outside the bounds, so PlannerInputStates::nextGoal (BIT*, AIT*,
        /// FMT*, PRM*) and si->isValid reject it, and RRT*'s motion check never reaches it.
        void sampleGoal(ompl::base::State *state) const override;
        /// Finite (kDefaultMaxSampleCount unless set): OMPL's planners loop over that many goal samples.
        unsigned int maxSampleCount() const override;
        void setMaxSampleCount(unsigned int count)
        {
            maxSampleCount_ = count;
        }
        /// Goal samples drawn so far and how many of them failed.
        std::array<std::uint64_t, 2> sampleStatistics() const;

        /// A local seed for the random restarts of sampleGoal (repeatable runs).
        void setLocalSeed(std::uint32_t seed)
        {
            rng_.setLocalSeed(seed);
        }

        const std::array<double, 3> &position() const
        {
            return position_;
        }
        double tolerance() const
        {
            return getThreshold();
        }
        const ClikSolverPtr &solver() const
        {
            return solver_;
        }

    private:
        ClikSolverPtr solver_;
        std::array<double, 3> position_;
        std::optional<std::array<double, 9>> orientation_;
        unsigned attempts_{10};
        unsigned maxSampleCount_{kDefaultMaxSampleCount};
        mutable std::mutex mutex_;  // planners may sample goals from several threads (PRM*)
        mutable ompl::RNG rng_;
        // The samples' memory (restarts, distinctness, kept samples, statistics) lives in the Rust core, shared with
        // Python's TipPositionGoal.
        struct Memory;
        std::unique_ptr<Memory> memory_;
    };
}  // namespace rmplan
