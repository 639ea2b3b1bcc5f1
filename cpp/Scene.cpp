#include "rmplan/Scene.hpp"

#include "internal.hpp"

#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>

#include <Eigen/Geometry>

#include <mutex>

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

        void requirePositive(const std::string &name, std::initializer_list<double> values)
        {
            for (double v : values)
                if (!(v > 0.0) || !std::isfinite(v))
                    throw std::invalid_argument("scene object '" + name + "': dimensions must be positive");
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
        {
            const std::string name(o.name);
            switch (o.shape)
            {
                case 0:
                    scene->addBox(name, o.dims, o.position, o.rpy);
                    break;
                case 1:
                    scene->addSphere(name, o.dims[0], o.position);
                    break;
                case 2:
                    scene->addCylinder(name, o.dims[0], o.dims[1], o.position, o.rpy);
                    break;
                default:
                    scene->addCapsule(name, o.dims[0], o.dims[1], o.position, o.rpy);
            }
        }
        for (const auto &c : spec.capsules)
            scene->addBodyCapsule(c.body, c.radius, c.from, c.to);
        return scene;
    }

    void Scene::addBox(const std::string &name, const std::array<double, 3> &size,
                       const std::array<double, 3> &position, const std::array<double, 3> &rpy)
    {
        requirePositive(name, {size[0], size[1], size[2]});
        auto geometry = std::make_shared<fcl::Boxd>(size[0], size[1], size[2]);
        impl_->obstacles.push_back({name, std::make_unique<fcl::CollisionObjectd>(geometry, pose(position, rpy))});
    }

    void Scene::addSphere(const std::string &name, double radius, const std::array<double, 3> &position)
    {
        requirePositive(name, {radius});
        auto geometry = std::make_shared<fcl::Sphered>(radius);
        impl_->obstacles.push_back({name, std::make_unique<fcl::CollisionObjectd>(geometry, pose(position, {}))});
    }

    void Scene::addCylinder(const std::string &name, double radius, double length,
                            const std::array<double, 3> &position, const std::array<double, 3> &rpy)
    {
        requirePositive(name, {radius, length});
        auto geometry = std::make_shared<fcl::Cylinderd>(radius, length);
        impl_->obstacles.push_back({name, std::make_unique<fcl::CollisionObjectd>(geometry, pose(position, rpy))});
    }

    void Scene::addCapsule(const std::string &name, double radius, double length,
                           const std::array<double, 3> &position, const std::array<double, 3> &rpy)
    {
        requirePositive(name, {radius, length});
        auto geometry = std::make_shared<fcl::Capsuled>(radius, length);
        impl_->obstacles.push_back({name, std::make_unique<fcl::CollisionObjectd>(geometry, pose(position, rpy))});
    }

    void Scene::addBodyCapsule(std::size_t body, double radius, const std::array<double, 3> &from,
                               const std::array<double, 3> &to)
    {
        if (body >= robot_->dof())
            throw std::invalid_argument("Scene::addBodyCapsule: body index out of range");
        requirePositive("robot capsule", {radius});
        const Eigen::Vector3d a(from[0], from[1], from[2]), b(to[0], to[1], to[2]);
        const double length = (b - a).norm();
        Eigen::Isometry3d inBody = Eigen::Isometry3d::Identity();
        inBody.translation() = 0.5 * (a + b);
        std::shared_ptr<fcl::CollisionGeometryd> geometry;
        if (length < 1e-9)
            geometry = std::make_shared<fcl::Sphered>(radius);
        else
        {
            inBody.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), (b - a) / length)
                                  .toRotationMatrix();
            geometry = std::make_shared<fcl::Capsuled>(radius, length);
        }
        impl_->shapes.push_back({body, inBody, std::make_unique<fcl::CollisionObjectd>(geometry)});
    }

    std::string Scene::firstContact(const double *q) const
    {
        if (impl_->obstacles.empty() || impl_->shapes.empty())
            return "";
        std::lock_guard<std::mutex> lock(impl_->mutex);
        auto &poses = impl_->poses;
        callRust([&] {
            robot_->impl().handle->body_poses(slice(q, robot_->dof()), rust::Slice<double>(poses.data(), poses.size()));
        });
        fcl::CollisionRequestd request;
        for (auto &shape : impl_->shapes)
        {
            const double *p = &poses[12 * shape.body];
            Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
            body.linear() << p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8];
            body.translation() = Eigen::Vector3d(p[9], p[10], p[11]);
            shape.object->setTransform(body * shape.inBody);
            shape.object->computeAABB();
            for (const auto &obstacle : impl_->obstacles)
            {
                if (!shape.object->getAABB().overlap(obstacle.object->getAABB()))
                    continue;
                fcl::CollisionResultd result;
                if (fcl::collide(shape.object.get(), obstacle.object.get(), request, result) > 0)
                    return obstacle.name;
            }
        }
        return "";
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

    std::size_t Scene::robotShapeCount() const
    {
        return impl_->shapes.size();
    }

    SceneValidityChecker::SceneValidityChecker(const ompl::base::SpaceInformationPtr &si, ScenePtr scene)
      : StateValidityChecker(si), scene_(std::move(scene))
    {
    }

    bool SceneValidityChecker::isValid(const ompl::base::State *state) const
    {
        if (!si_->satisfiesBounds(state))
            return false;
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
