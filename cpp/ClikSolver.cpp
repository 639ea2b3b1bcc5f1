#include "rmplan/ClikSolver.hpp"

#include "internal.hpp"

namespace rmplan
{
    struct ClikSolver::Impl
    {
        rust::Box<ffi::ClikHandle> handle;
    };

    ClikSolver::ClikSolver(RobotPtr robot, ClikOptions options) : robot_(std::move(robot)), options_(std::move(options))
    {
        auto handle = callRust([&] { return ffi::new_clik(*robot_->impl().handle, toBridge(options_)); });
        impl_ = std::make_unique<Impl>(Impl{std::move(handle)});
    }

    namespace
    {
        ClikOptions following(const Robot &robot, const ObjectiveOptions &objective, ClikOptions options)
        {
            if (!callRust([&] { return robot.impl().handle->is_tip_point(objective.link, objective.point); }))
                throw std::runtime_error("ClikSolver: the objective evaluates RM away from the tip, but the CLIK "
                                         "nullspace term descends the tip's RM; give ClikOptions instead");
            options.direction = objective.direction;
            options.maximize = objective.maximize;
            return options;
        }
    }  // namespace

    ClikSolver::ClikSolver(RobotPtr robot, const ObjectiveOptions &objective, ClikOptions options)
      : ClikSolver(robot, following(*robot, objective, std::move(options)))
    {
    }

    ClikSolver::~ClikSolver() = default;

    bool ClikSolver::solve(const std::array<double, 3> &target, const double *near, double *q, bool descend) const
    {
        const std::size_t n = robot_->dof();
        const bool solved = impl_->handle->solve_towards(target, near ? slice(near, n) : rust::Slice<const double>(),
                                                         rust::Slice<double>(q, n), !filter_, descend);
        if (solved && filter_ && filter_(q))
            impl_->handle->add_seed(slice(q, n));
        return solved;
    }

    void ClikSolver::setMemoryFilter(std::function<bool(const double *)> filter)
    {
        filter_ = std::move(filter);
    }

    void ClikSolver::addSeed(const double *q)
    {
        callRust([&] { impl_->handle->add_seed(slice(q, robot_->dof())); });
    }

    std::array<std::uint64_t, 2> ClikSolver::statistics() const
    {
        return impl_->handle->statistics();
    }
}  // namespace rmplan
