// Shared by the shim's sources, not installed: the Rust handles behind the public classes.
#pragma once

#include "rmplan/Robot.hpp"
#include "rmplan/src/ffi.rs.h"

#include <ompl/base/spaces/RealVectorBounds.h>
#include <ompl/util/RandomNumbers.h>

#include <stdexcept>

namespace rmplan
{
    struct Robot::Impl
    {
        rust::Box<ffi::RobotHandle> handle;
    };

    /// Call into Rust, rethrowing its error (rust::Error) as std::runtime_error for the public API.
    template <typename F>
    auto callRust(F &&f) -> decltype(f())
    {
        try
        {
            return f();
        }
        catch (const rust::Error &e)
        {
            throw std::runtime_error(e.what());
        }
    }

    /// A configuration drawn uniformly within the space bounds.
    inline void uniformJoints(const ompl::base::RealVectorBounds &bounds, ompl::RNG &rng, double *q)
    {
        for (std::size_t k = 0; k < bounds.low.size(); ++k)
            q[k] = rng.uniformReal(bounds.low[k], bounds.high[k]);
    }

    inline rust::Slice<const double> slice(const double *values, std::size_t n)
    {
        return rust::Slice<const double>(values, n);
    }
}  // namespace rmplan
