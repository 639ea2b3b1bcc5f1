// rmplan::Scene — an FCL collision world (boxes, spheres, cylinders, capsules) and the robot's collision shapes,
// with an OMPL state validity checker.
#pragma once

#include "rmplan/Robot.hpp"

#include <ompl/base/StateValidityChecker.h>

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace rmplan
{
    /// FCL primitives. `dims`: box edge lengths; sphere (radius); cylinder and capsule (radius, length), along z.
    enum class ShapeType
    {
        Box,
        Sphere,
        Cylinder,
        Capsule
    };

    class Scene
    {
    public:
        explicit Scene(RobotPtr robot);
        ~Scene();

        /// Read a scene file ("" for none) and the robot's geometry: from `collisionFile`, or when that is "", from
        /// NAME.collision.json beside the URDF if present, else from the URDF's primitive collision elements.
        /// (JSON formats in rmplan's README.) Throws std::runtime_error when the scene has obstacles but the robot
        /// has no collision shapes.
        static std::shared_ptr<Scene> load(RobotPtr robot, const std::string &sceneFile,
                                           const std::string &collisionFile = "");

        /// An obstacle at `position`/`rpy` (URDF roll-pitch-yaw) in the robot's base frame.
        void addObstacle(const std::string &name, ShapeType type, const std::array<double, 3> &dims,
                         const std::array<double, 3> &position, const std::array<double, 3> &rpy = {});
        void addBox(const std::string &name, const std::array<double, 3> &size, const std::array<double, 3> &position,
                    const std::array<double, 3> &rpy = {});
        void addSphere(const std::string &name, double radius, const std::array<double, 3> &position);
        void addCylinder(const std::string &name, double radius, double length, const std::array<double, 3> &position,
                         const std::array<double, 3> &rpy = {});
        void addCapsule(const std::string &name, double radius, double length, const std::array<double, 3> &position,
                        const std::array<double, 3> &rpy = {});
        /// Robot geometry: a primitive on moving body `body` (joint index), placed in that body's frame
        /// (row-major rotation, translation).
        void addBodyShape(std::size_t body, ShapeType type, const std::array<double, 3> &dims,
                          const std::array<double, 9> &rotation, const std::array<double, 3> &translation);

        /// Also check the robot's shapes against each other: every pair on bodies at least two joints apart
        /// (neighbours meet at their joint) that is apart at the `reference` configuration (dof() values; pairs
        /// touching there are taken to touch always, like an SRDF's disabled collisions). Call after adding the
        /// robot's shapes. Returns the number of pairs checked.
        std::size_t enableSelfCollision(const double *reference);

        /// True when any robot shape touches any obstacle (or, with self-collision on, another robot shape) at
        /// configuration q (dof() values). Throws std::runtime_error when there are obstacles but no robot shapes
        /// (nothing could collide with them).
        bool inCollision(const double *q) const;
        /// Name of the first obstacle touched at q ("itself (...)" for a self-collision), or "" when free. Throws
        /// as inCollision.
        std::string firstContact(const double *q) const;

        std::vector<std::string> obstacleNames() const;
        std::size_t obstacleCount() const;
        std::size_t robotShapeCount() const;
        const RobotPtr &robot() const
        {
            return robot_;
        }

    private:
        void placeRobot(const double *q) const;  // caller holds the mutex
        void requireRobotShapes() const;
        friend class SceneValidityChecker;

        struct Impl;
        RobotPtr robot_;
        std::unique_ptr<Impl> impl_;
    };

    using ScenePtr = std::shared_ptr<Scene>;

    /// Valid = within the state space bounds and collision-free in the scene. Construction and isValid throw
    /// std::runtime_error, as Scene::inCollision, when the scene has obstacles but no robot shapes.
    class SceneValidityChecker : public ompl::base::StateValidityChecker
    {
    public:
        SceneValidityChecker(const ompl::base::SpaceInformationPtr &si, ScenePtr scene);
        bool isValid(const ompl::base::State *state) const override;

    private:
        ScenePtr scene_;
    };
}  // namespace rmplan
