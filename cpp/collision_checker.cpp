#include "rmplan/cpp/collision_checker.h"

#include "internal.hpp"

#include <string>

namespace rmplan
{
    namespace ffi
    {
        struct CollisionChecker::Impl
        {
            RobotPtr robot;
            ScenePtr scene;
        };

        CollisionChecker::CollisionChecker(rust::Box<RobotHandle> robot, const SceneSpec &spec,
                                           rust::Slice<const double> selfCollisionReference)
          : impl_(std::make_unique<Impl>())
        {
            auto &s = *impl_;
            s.robot = RobotFactory::fromHandle(std::move(robot));
            s.scene = std::make_shared<Scene>(s.robot);
            for (const auto &o : spec.objects)
                s.scene->addObstacle(std::string(o.name), shapeFromCode(o.shape), o.dims, o.position, o.rpy);
            for (const auto &r : spec.robot_shapes)
                s.scene->addBodyShape(r.body, shapeFromCode(r.shape), r.dims, r.rotation, r.translation);
            if (!selfCollisionReference.empty())
            {
                if (selfCollisionReference.size() != s.robot->dof())
                    throw std::runtime_error("self-collision reference needs " + std::to_string(s.robot->dof()) +
                                             " joint values");
                s.scene->enableSelfCollision(selfCollisionReference.data());
            }
            if (s.scene->obstacleCount() > 0 && s.scene->robotShapeCount() == 0)
                throw std::runtime_error("the robot has no collision shapes, so obstacles cannot be checked");
        }

        CollisionChecker::~CollisionChecker() = default;

        rust::String CollisionChecker::first_contact(rust::Slice<const double> q) const
        {
            if (q.size() != impl_->robot->dof())
                throw std::runtime_error("a configuration needs " + std::to_string(impl_->robot->dof()) +
                                         " joint values");
            return rust::String(impl_->scene->firstContact(q.data()));
        }

        std::size_t CollisionChecker::obstacle_count() const
        {
            return impl_->scene->obstacleCount();
        }

        const RobotPtr &CollisionChecker::robot() const
        {
            return impl_->robot;
        }

        const ScenePtr &CollisionChecker::scene() const
        {
            return impl_->scene;
        }

        std::unique_ptr<CollisionChecker> new_collision_world(rust::Box<RobotHandle> robot, const SceneSpec &scene,
                                                              rust::Slice<const double> self_collision_reference)
        {
            return std::make_unique<CollisionChecker>(std::move(robot), scene, self_collision_reference);
        }
    }  // namespace ffi
}  // namespace rmplan
