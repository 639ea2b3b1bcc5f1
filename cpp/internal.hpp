// Shared by the shim's sources, not installed: the Rust handles behind the public classes.
#pragma once

#include "rmplan/ClikSolver.hpp"
#include "rmplan/ReflectedMassObjective.hpp"
#include "rmplan/Robot.hpp"
#include "rmplan/SafeTimeObjective.hpp"
#include "rmplan/Scene.hpp"
#include "rmplan/src/ffi.rs.h"

#include "rmplan/JointStateSpace.hpp"

#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>

#include <stdexcept>

namespace rmplan
{
    struct Robot::Impl
    {
        rust::Box<ffi::RobotHandle> handle;
    };

    /// Call into Rust, rethrowing its error (rust::Error) as std::runtime_error for the public API.
    struct RobotFactory
    {
        static std::shared_ptr<Robot> fromHandle(rust::Box<ffi::RobotHandle> handle)
        {
            return std::shared_ptr<Robot>(new Robot(std::make_unique<Robot::Impl>(Robot::Impl{std::move(handle)})));
        }
    };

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

    /// The joint values of a state of a real-vector space (rmplan::JointStateSpace or OMPL's RealVectorStateSpace).
    inline const double *stateValues(const ompl::base::State *state)
    {
        return state->as<ompl::base::RealVectorStateSpace::StateType>()->values;
    }
    inline double *stateValues(ompl::base::State *state)
    {
        return state->as<ompl::base::RealVectorStateSpace::StateType>()->values;
    }

    /// Samplers' perturbations: each joint uniform within `distance` of `near` (gaussian with `stdDev` about
    /// `mean`), within the limits; continuous joints of a rmplan::JointStateSpace wrap around.
    inline void uniformJointsNear(const ompl::base::StateSpace *space, ompl::RNG &rng, ompl::base::State *state,
                                  const ompl::base::State *near, double distance)
    {
        const auto &bounds = space->as<ompl::base::RealVectorStateSpace>()->getBounds();
        const auto *joints = dynamic_cast<const JointStateSpace *>(space);
        double *q = stateValues(state);
        const double *c = stateValues(near);
        for (std::size_t k = 0; k < bounds.low.size(); ++k)
            q[k] = joints != nullptr && joints->isContinuous(k)
                       ? rng.uniformReal(c[k] - distance, c[k] + distance)
                       : rng.uniformReal(std::max(bounds.low[k], c[k] - distance),
                                         std::min(bounds.high[k], c[k] + distance));
        space->enforceBounds(state);
    }
    inline void gaussianJoints(const ompl::base::StateSpace *space, ompl::RNG &rng, ompl::base::State *state,
                               const ompl::base::State *mean, double stdDev)
    {
        double *q = stateValues(state);
        const double *c = stateValues(mean);
        for (std::size_t k = 0; k < space->getDimension(); ++k)
            q[k] = rng.gaussian(c[k], stdDev);
        space->enforceBounds(state);
    }

    /// A configuration drawn uniformly within the space bounds.
    inline void uniformJoints(const ompl::base::RealVectorBounds &bounds, ompl::RNG &rng, double *q)
    {
        for (std::size_t k = 0; k < bounds.low.size(); ++k)
            q[k] = rng.uniformReal(bounds.low[k], bounds.high[k]);
    }

    /// The public option structs and their bridge forms, field for field.
    inline ffi::ObjectiveConfig toBridge(const ObjectiveOptions &o)
    {
        return ffi::ObjectiveConfig{o.direction, o.beta,    o.maximize, o.jointWeight, o.autoNormalization,
                                    o.rmOffset,  o.rmScale, o.link,     o.point,       o.rmResolution};
    }

    inline ObjectiveOptions fromBridge(const ffi::ObjectiveConfig &c)
    {
        return ObjectiveOptions{c.direction,          c.beta,      c.maximize, c.joint_weight,
                                c.auto_normalization, c.rm_offset, c.rm_scale, std::string(c.link),
                                c.point,              c.rm_resolution};
    }

    inline ffi::SafeTimeConfig toBridge(const SafeTimeOptions &o)
    {
        ffi::SafeTimeConfig c;
        for (double v : o.velocityLimits)
            c.velocity_limits.push_back(v);
        c.region = o.region;
        c.fixed_contact = o.contactDirection.has_value();
        c.contact_direction = o.contactDirection.value_or(std::array<double, 3>{{1.0, 0.0, 0.0}});
        c.resolution = o.resolution;
        return c;
    }

    inline SafeTimeOptions fromBridge(const ffi::SafeTimeConfig &c)
    {
        SafeTimeOptions o;
        o.velocityLimits.assign(c.velocity_limits.begin(), c.velocity_limits.end());
        o.region = std::string(c.region);
        if (c.fixed_contact)
            o.contactDirection = c.contact_direction;
        o.resolution = c.resolution;
        return o;
    }

    inline ffi::ClikConfig toBridge(const ClikOptions &o)
    {
        return ffi::ClikConfig{o.nullspace,     o.direction,
                               o.maximize,      o.step,
                               o.nullspaceTravel, o.tolerance,
                               o.maxIterations, o.orientation.has_value(),
                               o.orientation.value_or(std::array<double, 9>{})};
    }

    inline ClikOptions fromBridge(const ffi::ClikConfig &c)
    {
        ClikOptions o{c.nullspace, c.direction,      c.maximize,       c.step,
                      c.max_travel, c.tolerance, c.max_iterations, std::nullopt};
        if (c.has_orientation)
            o.orientation = c.orientation;
        return o;
    }

    /// The bridge's shape codes (`SceneObjectSpec::shape`, `RobotShapeSpec::shape`).
    inline ShapeType shapeFromCode(std::uint8_t code)
    {
        switch (code)
        {
            case 0:
                return ShapeType::Box;
            case 1:
                return ShapeType::Sphere;
            case 2:
                return ShapeType::Cylinder;
            case 3:
                return ShapeType::Capsule;
            default:
                throw std::runtime_error("unknown shape code " + std::to_string(code));
        }
    }

    inline rust::Slice<const double> slice(const double *values, std::size_t n)
    {
        return rust::Slice<const double>(values, n);
    }
}  // namespace rmplan
