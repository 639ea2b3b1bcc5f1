// rmplan::ClikSolver — configurations from tip positions by closed-loop IK on the linear Jacobian, with
// reflected-mass descent in its nullspace (paper Eqs. 11-12). Shared by the CLIK state sampler and the tip goal.
#pragma once

#include "rmplan/Robot.hpp"

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>

namespace rmplan
{
    struct ObjectiveOptions;  // rmplan/ReflectedMassObjective.hpp

    struct ClikOptions
    {
        /// RM descent in the nullspace of J_v (false: plain CLIK, the paper's RRT* baseline).
        bool nullspace = true;
        std::array<double, 3> direction{{1.0, 0.0, 0.0}};
        /// Ascend RM instead of descending.
        bool maximize = false;
        /// Gradient step alpha of the nullspace term.
        double step = 0.5;
        /// Largest total nullspace motion of one solve (rad): the descent improves the seed's neighbourhood instead
        /// of carrying the arm to a far-off RM minimum that a planner's tree cannot follow.
        double nullspaceTravel = 0.5;
        /// Position tolerance (m).
        double tolerance = 1e-4;
        unsigned maxIterations = 200;
        /// Optional target orientation of the tip frame (row-major rotation, world axes): 6-D task.
        std::optional<std::array<double, 9>> orientation;
    };

    /// The CLIK solver, shared by samplers and goals. It remembers every configuration it produced (and the
    /// seeds you add) and solves each new target from the one whose tip is nearest, so solutions stay on one
    /// smooth IK branch. Thread-safe.
    class ClikSolver
    {
    public:
        ClikSolver(RobotPtr robot, ClikOptions options = {});
        /// A solver whose nullspace term follows the objective: `objective`'s direction and maximize replace
        /// those of `options`, so the RM setting is written once. The nullspace term descends the tip's RM, so the
        /// objective must evaluate RM at the tip (link "" and point 0, or the tip link); otherwise
        /// std::runtime_error.
        ClikSolver(RobotPtr robot, const ObjectiveOptions &objective, ClikOptions options = {});
        ~ClikSolver();

        /// Steer the tip to `target` from `near` (nullptr: the nearest known configuration); writes dof() values
        /// into `q`. False when CLIK does not converge.
        /// With `descend` false the nullspace term is left out of this solve (plain CLIK).
        bool solve(const std::array<double, 3> &target, const double *near, double *q, bool descend = true) const;
        /// Remember a configuration to solve from (e.g. the start state).
        void addSeed(const double *q);
        /// Remember only the solutions that pass `filter` (e.g. validity in the planning scene), so that later
        /// solves start from collision-free configurations; by default every solution is remembered. Set it before
        /// planning starts.
        void setMemoryFilter(std::function<bool(const double *)> filter);

        /// {attempts, successes}.
        std::array<std::uint64_t, 2> statistics() const;
        const RobotPtr &robot() const
        {
            return robot_;
        }
        const ClikOptions &options() const
        {
            return options_;
        }

    private:
        struct Impl;
        RobotPtr robot_;
        ClikOptions options_;
        std::unique_ptr<Impl> impl_;
        std::function<bool(const double *)> filter_;
    };

    using ClikSolverPtr = std::shared_ptr<ClikSolver>;

}  // namespace rmplan
