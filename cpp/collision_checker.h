// The one FCL world of a plan request: the public rmplan::Scene around the robot the Rust core has loaded, with
// the obstacles and robot shapes Rust has parsed. The Rust-side planners query it, and the planning session plans
// in it (no file is read here).
#pragma once

#include "rmplan/Robot.hpp"
#include "rmplan/Scene.hpp"
#include "rust/cxx.h"

#include <memory>

namespace rmplan
{
    namespace ffi
    {
        struct RobotHandle;
        struct SceneSpec;

        class CollisionChecker
        {
        public:
            CollisionChecker(rust::Box<RobotHandle> robot, const SceneSpec &scene,
                             rust::Slice<const double> selfCollisionReference);
            ~CollisionChecker();
            /// Name of the first obstacle touched at q ("itself (...)" for a self-contact), "" when free.
            rust::String first_contact(rust::Slice<const double> q) const;
            std::size_t obstacle_count() const;
            const RobotPtr &robot() const;
            const ScenePtr &scene() const;

        private:
            struct Impl;
            std::unique_ptr<Impl> impl_;
        };

        std::unique_ptr<CollisionChecker> new_collision_world(rust::Box<RobotHandle> robot, const SceneSpec &scene,
                                                              rust::Slice<const double> self_collision_reference);
    }  // namespace ffi
}  // namespace rmplan
