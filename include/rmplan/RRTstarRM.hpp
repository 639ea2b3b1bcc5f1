// rmplan::RRTstarRM — OMPL's RRT* that accepts seed paths (e.g. diffusion-model samples) and refines them.
#pragma once

#include <ompl/geometric/planners/rrt/RRTstar.h>

#include <cstdint>
#include <vector>

namespace rmplan
{
    /// RRT* for reflected-mass planning. Use it with rmplan::ReflectedMassObjective and the CLIK sampler
    /// (StateSpace::setStateSamplerAllocator) as with ompl::geometric::RRTstar; additionally, seed paths added
    /// with addSeedPath() are inserted into the tree at the start of solve(), so RRT* rewires and refines them.
    class RRTstarRM : public ompl::geometric::RRTstar
    {
    public:
        explicit RRTstarRM(const ompl::base::SpaceInformationPtr &si);

        /// A joint-space path (each waypoint dof() values). Inserted at the next solve(): it hangs off the start
        /// state nearest to its first waypoint; the prefix whose motions are valid is kept, and a waypoint in the
        /// goal region becomes a solution. Throws std::runtime_error when a waypoint has not dof() values.
        void addSeedPath(const std::vector<std::vector<double>> &waypoints);

        ompl::base::PlannerStatus solve(const ompl::base::PlannerTerminationCondition &ptc) override;
        using ompl::base::Planner::solve;

        /// Seed waypoints inserted into the tree so far, and how many of them reached the goal region.
        std::size_t seededStates() const
        {
            return seededStates_;
        }
        std::size_t seededGoals() const
        {
            return seededGoals_;
        }

        /// The cost (in the planner's objective) of each seed path inserted by the last solve(), in the order they
        /// were added; infinite for a seed that was cut short before reaching the goal region (an invalid
        /// waypoint or motion). The solution's cost is never above the cheapest of them.
        const std::vector<double> &seedCosts() const
        {
            return seedCosts_;
        }

        void clear() override;

        /// A local seed for the planner's own random numbers (goal biasing): with seeded samplers and goals,
        /// runs repeat exactly.
        void setLocalSeed(std::uint32_t seed)
        {
            rng_.setLocalSeed(seed);
        }

    private:
        void insertSeedPaths();

        std::vector<std::vector<std::vector<double>>> pendingSeeds_;
        std::size_t seededStates_{0};
        std::size_t seededGoals_{0};
        std::vector<double> seedCosts_;
    };
}  // namespace rmplan
