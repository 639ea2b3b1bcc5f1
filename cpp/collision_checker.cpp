#include "rmplan/cpp/collision_checker.h"

#include "internal.hpp"
#include "rmplan/Scene.hpp"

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

        CollisionChecker::CollisionChecker(const CheckerRequest &request) : impl_(std::make_unique<Impl>())
        {
            auto &s = *impl_;
            s.robot = Robot::load(std::string(request.urdf), std::string(request.base), std::string(request.tip));
            // The robot's shapes as Scene::load reads them (no scene file: the obstacles come from the request).
            s.scene = Scene::load(s.robot, "", std::string(request.collision_file));
            for (const auto &o : request.objects)
                s.scene->addObstacle(std::string(o.name), shapeFromCode(o.shape), o.dims, o.position, o.rpy);
            if (!request.self_collision_reference.empty())
            {
                if (request.self_collision_reference.size() != s.robot->dof())
                    throw std::runtime_error("self-collision reference needs " + std::to_string(s.robot->dof()) +
                                             " joint values");
                s.scene->enableSelfCollision(request.self_collision_reference.data());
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

        std::unique_ptr<CollisionChecker> new_collision_checker(const CheckerRequest &request)
        {
            return std::make_unique<CollisionChecker>(request);
        }
    }  // namespace ffi
}  // namespace rmplan
