// The command line's planning entry point (called from Rust through the cxx bridge). It composes the public
// rmplan C++ classes exactly as a C++ user would.
#pragma once

#include "rust/cxx.h"

#include <memory>

namespace rmplan
{
    namespace ffi
    {
        struct PlanRequest;
        struct PlanResult;
        class CollisionChecker;

        class PlanningSession
        {
        public:
            PlanningSession(const CollisionChecker &world, const PlanRequest &request);
            ~PlanningSession();
            PlanResult solve();
            bool is_valid(rust::Slice<const double> q) const;

        private:
            struct Impl;
            std::unique_ptr<Impl> impl_;
        };

        std::unique_ptr<PlanningSession> new_planning_session(const CollisionChecker &world, const PlanRequest &request);
    }  // namespace ffi
}  // namespace rmplan
