#include "rmplan/Scene.hpp"

#include "internal.hpp"

#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cstdint>
#include <mutex>
#include <utility>

namespace rmplan
{
    namespace
    {
        Eigen::Isometry3d pose(const std::array<double, 3> &position, const std::array<double, 3> &rpy)
        {
            // URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)
            Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
            t.linear() = (Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) *
                          Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
                          Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
                             .toRotationMatrix();
            t.translation() = Eigen::Vector3d(position[0], position[1], position[2]);
            return t;
        }

        std::shared_ptr<fcl::CollisionGeometryd> makeGeometry(const std::string &name, ShapeType type,
                                                              const std::array<double, 3> &d)
        {
            const int needed = type == ShapeType::Box ? 3 : type == ShapeType::Sphere ? 1 : 2;
            for (int i = 0; i < needed; ++i)
                if (!(d[i] > 0.0) || !std::isfinite(d[i]))
                    throw std::runtime_error("scene object '" + name + "': dimensions must be positive");
            switch (type)
            {
                case ShapeType::Box:
                    return std::make_shared<fcl::Boxd>(d[0], d[1], d[2]);
                case ShapeType::Sphere:
                    return std::make_shared<fcl::Sphered>(d[0]);
                case ShapeType::Cylinder:
                    return std::make_shared<fcl::Cylinderd>(d[0], d[1]);
                case ShapeType::Capsule:
                    break;
            }
            return std::make_shared<fcl::Capsuled>(d[0], d[1]);
        }

    }  // namespace

    struct Scene::Impl
    {
        struct Obstacle
        {
            std::string name;
            std::unique_ptr<fcl::CollisionObjectd> object;
        };
        struct BodyShape
        {
            std::size_t body;
            Eigen::Isometry3d inBody;  // shape frame in the body frame
            std::unique_ptr<fcl::CollisionObjectd> object;
        };
        std::vector<Obstacle> obstacles;
        std::vector<BodyShape> shapes;
        /// Robot shape pairs checked against each other (empty: no self-collision checking).
        std::vector<std::pair<std::size_t, std::size_t>> selfPairs;
        mutable std::mutex mutex;  // placing the robot shapes mutates them
        mutable std::vector<double> poses;
    };

    Scene::Scene(RobotPtr robot) : robot_(std::move(robot)), impl_(std::make_unique<Impl>())
    {
        impl_->poses.resize(12 * robot_->dof());
    }

    Scene::~Scene() = default;

    std::shared_ptr<Scene> Scene::load(RobotPtr robot, const std::string &sceneFile, const std::string &collisionFile)
    {
        auto spec = callRust([&] { return robot->impl().handle->load_scene(sceneFile, collisionFile); });
        auto scene = std::make_shared<Scene>(robot);
        for (const auto &o : spec.objects)
            scene->addObstacle(std::string(o.name), shapeFromCode(o.shape), o.dims, o.position, o.rpy);
        for (const auto &r : spec.robot_shapes)
            scene->addBodyShape(r.body, shapeFromCode(r.shape), r.dims, r.rotation, r.translation);
        return scene;
    }

    void Scene::addObstacle(const std::string &name, ShapeType type, const std::array<double, 3> &dims,
                            const std::array<double, 3> &position, const std::array<double, 3> &rpy)
    {
        auto geometry = makeGeometry(name, type, dims);
        impl_->obstacles.push_back({name, std::make_unique<fcl::CollisionObjectd>(geometry, pose(position, rpy))});
    }

    void Scene::addBox(const std::string &name, const std::array<double, 3> &size,
                       const std::array<double, 3> &position, const std::array<double, 3> &rpy)
    {
        addObstacle(name, ShapeType::Box, size, position, rpy);
    }

    void Scene::addSphere(const std::string &name, double radius, const std::array<double, 3> &position)
    {
        addObstacle(name, ShapeType::Sphere, {radius, 0.0, 0.0}, position);
    }

    void Scene::addCylinder(const std::string &name, double radius, double length,
                            const std::array<double, 3> &position, const std::array<double, 3> &rpy)
    {
        addObstacle(name, ShapeType::Cylinder, {radius, length, 0.0}, position, rpy);
    }

    void Scene::addCapsule(const std::string &name, double radius, double length,
                           const std::array<double, 3> &position, const std::array<double, 3> &rpy)
    {
        addObstacle(name, ShapeType::Capsule, {radius, length, 0.0}, position, rpy);
    }

    void Scene::addBodyShape(std::size_t body, ShapeType type, const std::array<double, 3> &dims,
                             const std::array<double, 9> &rotation, const std::array<double, 3> &translation)
    {
        if (body >= robot_->dof())
            throw std::runtime_error("Scene::addBodyShape: body index out of range");
        Eigen::Isometry3d inBody = Eigen::Isometry3d::Identity();
        inBody.linear() << rotation[0], rotation[1], rotation[2], rotation[3], rotation[4], rotation[5], rotation[6],
            rotation[7], rotation[8];
        inBody.translation() = Eigen::Vector3d(translation[0], translation[1], translation[2]);
        impl_->shapes.push_back(
            {body, inBody, std::make_unique<fcl::CollisionObjectd>(makeGeometry("robot shape", type, dims))});
    }

    void Scene::placeRobot(const double *q) const
    {
        auto &poses = impl_->poses;
        callRust([&] {
            robot_->impl().handle->body_poses(slice(q, robot_->dof()), rust::Slice<double>(poses.data(), poses.size()));
        });
        for (auto &shape : impl_->shapes)
        {
            const double *p = &poses[12 * shape.body];
            Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
            body.linear() << p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8];
            body.translation() = Eigen::Vector3d(p[9], p[10], p[11]);
            shape.object->setTransform(body * shape.inBody);
            shape.object->computeAABB();
        }
    }

    namespace
    {
        bool touching(const fcl::CollisionObjectd &a, const fcl::CollisionObjectd &b)
        {
            if (!a.getAABB().overlap(b.getAABB()))
                return false;
            fcl::CollisionRequestd request;
            fcl::CollisionResultd result;
            return fcl::collide(&a, &b, request, result) > 0;
        }
    }  // namespace

    void Scene::requireRobotShapes() const
    {
        if (impl_->shapes.empty() && !impl_->obstacles.empty())
            throw std::runtime_error("Scene: the robot has no collision shapes, so its obstacles cannot be checked "
                                     "(give a collision file or add them with addBodyShape)");
    }

    std::string Scene::firstContact(const double *q) const
    {
        requireRobotShapes();
        const bool self = !impl_->selfPairs.empty();
        if (impl_->shapes.empty() || (impl_->obstacles.empty() && !self))
            return "";
        std::lock_guard<std::mutex> lock(impl_->mutex);
        placeRobot(q);
        for (const auto &shape : impl_->shapes)
            for (const auto &obstacle : impl_->obstacles)
                if (touching(*shape.object, *obstacle.object))
                    return obstacle.name;
        for (const auto &[a, b] : impl_->selfPairs)
            if (touching(*impl_->shapes[a].object, *impl_->shapes[b].object))
                return "itself (the bodies of '" + robot_->jointNames()[impl_->shapes[a].body] + "' and '" +
                       robot_->jointNames()[impl_->shapes[b].body] + "')";
        return "";
    }

    std::size_t Scene::enableSelfCollision(const double *reference)
    {
        std::lock_guard<std::mutex> lock(impl_->mutex);
        impl_->selfPairs.clear();
        placeRobot(reference);
        const auto &shapes = impl_->shapes;
        for (std::size_t a = 0; a < shapes.size(); ++a)
            for (std::size_t b = a + 1; b < shapes.size(); ++b)
            {
                const std::size_t lo = std::min(shapes[a].body, shapes[b].body);
                const std::size_t hi = std::max(shapes[a].body, shapes[b].body);
                // Neighbouring bodies meet at their joint; pairs touching at the reference always touch.
                if (hi - lo >= 2 && !touching(*shapes[a].object, *shapes[b].object))
                    impl_->selfPairs.emplace_back(a, b);
            }
        return impl_->selfPairs.size();
    }

    bool Scene::inCollision(const double *q) const
    {
        return !firstContact(q).empty();
    }

    std::vector<std::string> Scene::obstacleNames() const
    {
        std::vector<std::string> names;
        for (const auto &o : impl_->obstacles)
            names.push_back(o.name);
        return names;
    }

    std::size_t Scene::obstacleCount() const
    {
        return impl_->obstacles.size();
    }

    std::size_t Scene::robotShapeCount() const
    {
        return impl_->shapes.size();
    }

    SceneValidityChecker::SceneValidityChecker(const ompl::base::SpaceInformationPtr &si, ScenePtr scene)
      : StateValidityChecker(si), scene_(std::move(scene))
    {
        scene_->requireRobotShapes();
    }

    bool SceneValidityChecker::isValid(const ompl::base::State *state) const
    {
        if (!si_->satisfiesBounds(state))
            return false;
        scene_->requireRobotShapes();  // a set-up error, not an invalid state: let it reach the caller
        try
        {
            return !scene_->inCollision(state->as<ompl::base::RealVectorStateSpace::StateType>()->values);
        }
        catch (const std::exception &)
        {
            return false;  // a state the model cannot evaluate is not valid
        }
    }
}  // namespace rmplan
