// rmplan::Scene — an FCL collision world (boxes, spheres, cylinders, capsules) and the robot's link capsules,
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
    class Scene
    {
    public:
        explicit Scene(RobotPtr robot);
        ~Scene();

        /// Read a scene file and a robot collision file (JSON formats in rmplan's README; either may be "").
        static std::shared_ptr<Scene> load(RobotPtr robot, const std::string &sceneFile,
                                           const std::string &collisionFile);

        /// Obstacles, in the robot's base frame; cylinders and capsules run along their local z axis.
        void addBox(const std::string &name, const std::array<double, 3> &size, const std::array<double, 3> &position,
                    const std::array<double, 3> &rpy = {});
        void addSphere(const std::string &name, double radius, const std::array<double, 3> &position);
        void addCylinder(const std::string &name, double radius, double length, const std::array<double, 3> &position,
                         const std::array<double, 3> &rpy = {});
        void addCapsule(const std::string &name, double radius, double length, const std::array<double, 3> &position,
                        const std::array<double, 3> &rpy = {});
        /// Robot geometry: a capsule around the segment from-to on moving body `body` (joint index), in that
        /// body's frame.
        void addBodyCapsule(std::size_t body, double radius, const std::array<double, 3> &from,
                            const std::array<double, 3> &to);

        /// True when any robot capsule touches any obstacle at configuration q (dof() values).
        bool inCollision(const double *q) const;
        /// Name of the first obstacle touched at q, or "" when free.
        std::string firstContact(const double *q) const;

        std::vector<std::string> obstacleNames() const;
        std::size_t robotShapeCount() const;
        const RobotPtr &robot() const
        {
            return robot_;
        }

    private:
        struct Impl;
        RobotPtr robot_;
        std::unique_ptr<Impl> impl_;
    };

    using ScenePtr = std::shared_ptr<Scene>;

    /// Valid = within the state space bounds and collision-free in the scene.
    class SceneValidityChecker : public ompl::base::StateValidityChecker
    {
    public:
        SceneValidityChecker(const ompl::base::SpaceInformationPtr &si, ScenePtr scene);
        bool isValid(const ompl::base::State *state) const override;

    private:
        ScenePtr scene_;
    };
}  // namespace rmplan
