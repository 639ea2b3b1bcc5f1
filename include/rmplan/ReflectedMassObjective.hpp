// rmplan::ReflectedMassObjective — an OMPL optimization objective that trades path length against reflected mass
// (paper Eq. 10) in an additive form RRT* can rewire with.
#pragma once

#include "rmplan/Robot.hpp"

#include <ompl/base/OptimizationObjective.h>

#include <array>
#include <memory>
#include <string>

namespace rmplan
{
    struct ObjectiveOptions
    {
        /// Collision direction in base axes (normalised).
        std::array<double, 3> direction{{1.0, 0.0, 0.0}};
        /// Weight of the travelled distance; 1 - beta weights the RM term. 1 is pure path length; the paper uses 0.5
        /// (with autoNormalization = false, rmOffset = 0, rmScale = 1).
        double beta = 0.2;
        /// Maximise RM instead (cost uses the directional mobility 1/RM: non-negative and additive).
        bool maximize = false;
        /// Joint-space weight of the travelled distance (m per rad), so nullspace moves are not free.
        double jointWeight = 0.05;
        /// How RM becomes the dimensionless term r = max(0, x - rmOffset) / rmScale, with x = RM in kg (or, when
        /// maximising, the mobility 1/RM in 1/kg). autoNormalization (the default) estimates rmOffset and rmScale
        /// from the robot: the 1st percentile of x over its joint space and the median minus that, so r is about
        /// 0 at the robot's best and 1 at a typical configuration. The paper's r = RM / 1 kg is
        /// {autoNormalization = false, rmOffset = 0, rmScale = 1}.
        bool autoNormalization = true;
        double rmOffset = 0.0;
        double rmScale = 1.0;
        /// Point where RM is evaluated: `point` in the frame of `link` (empty: the tip link).
        std::string link;
        std::array<double, 3> point{{0.0, 0.0, 0.0}};
        /// Joint travel (rad) between RM evaluations along a motion: a longer motion is cut into equal pieces and
        /// its cost summed over them, so a long edge that sweeps through high RM is not cheap because its ends are
        /// low. 0.2 rad keeps 95% of random UR5 motions within 3% of the exact integral; infinity: the ends only.
        double rmResolution = 0.2;
    };

    /// Cost of the straight joint motion a -> b, for a motion no longer than rmResolution:
    ///   d(a, b) * (beta + (1 - beta) * (r(a) + r(b)) / 2),  d = |x_b - x_a| + jointWeight * |q_b - q_a|,
    /// with r the normalised RM of ObjectiveOptions (a mobility term when maximising), so stateCost is a cost per
    /// metre of travel: beta + (1 - beta) r. A longer motion is the sum of this over equal pieces of it (RM
    /// integrated along the motion). Per-state terms of the ends are cached in Rust, so a short motionCost of
    /// RRT* costs two hash look-ups; each cut of a longer one costs one RM evaluation. States the model cannot evaluate cost
    /// infinity. The state space must be a rmplan::JointStateSpace (or any RealVectorStateSpace over the joints).
    ///
    /// Heuristics for the informed planners (BIT*, ABIT*, AIT*, Informed RRT*): r >= 0, so beta x d is a lower
    /// bound on the cost of any path between two states (motionCostHeuristic), and with RM evaluated at the tip,
    /// beta x the tip's distance beyond the tolerance bounds the cost to a rmplan::TipPositionGoal of the same
    /// Robot (the cost-to-go heuristic, installed by the constructor; 0 for other goals).
    class ReflectedMassObjective : public ompl::base::OptimizationObjective
    {
    public:
        ReflectedMassObjective(const ompl::base::SpaceInformationPtr &si, RobotPtr robot,
                               ObjectiveOptions options = {});
        ~ReflectedMassObjective() override;

        /// Cost density beta + (1 - beta) r(q) (per metre travelled).
        ompl::base::Cost stateCost(const ompl::base::State *s) const override;
        ompl::base::Cost motionCost(const ompl::base::State *s1, const ompl::base::State *s2) const override;
        /// beta x (|x_b - x_a| + jointWeight x |q_b - q_a|): admissible.
        ompl::base::Cost motionCostHeuristic(const ompl::base::State *s1, const ompl::base::State *s2) const override;
        /// Rejection sampling on these heuristics over the space's own sampler (the CLIK sampler when its allocator
        /// is set; OMPL's default rejection sampler would draw uniform joint values instead).
        ompl::base::InformedSamplerPtr allocInformedStateSampler(const ompl::base::ProblemDefinitionPtr &probDefn,
                                                                 unsigned int maxNumberCalls) const override;

        const ObjectiveOptions &options() const
        {
            return options_;
        }

    private:
        struct Impl;
        RobotPtr robot_;
        ObjectiveOptions options_;
        std::unique_ptr<Impl> impl_;
    };
}  // namespace rmplan
