// A collision query for Rust-side planners (the diffusion sampler, the data set): the public rmplan::Scene with
// the obstacles Rust passes in, and the robot's shapes as the planners load them.
#pragma once

#include "rust/cxx.h"

#include <memory>

namespace rmplan
{
    namespace ffi
    {
        struct CheckerRequest;

        class CollisionChecker
        {
        public:
            explicit CollisionChecker(const CheckerRequest &request);
            ~CollisionChecker();
            /// Name of the first obstacle touched at q ("itself (...)" for a self-contact), "" when free.
            rust::String first_contact(rust::Slice<const double> q) const;
            std::size_t obstacle_count() const;

        private:
            struct Impl;
            std::unique_ptr<Impl> impl_;
        };

        std::unique_ptr<CollisionChecker> new_collision_checker(const CheckerRequest &request);
    }  // namespace ffi
}  // namespace rmplan
