// rmplan::Robot — a handle to the Rust robot model (URDF chain, kinematics, reflected mass).
#pragma once

#include <array>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace rmplan
{
    /// A rigid body attached to the tip link (a gripper, tool or workpiece): mass (kg), centre of mass (m) and
    /// rotational inertia about it (kg m²: Ixx, Iyy, Izz, Ixy, Ixz, Iyz), in the tip link's frame.
    struct Payload
    {
        double mass = 0.0;
        std::array<double, 3> com{};
        std::array<double, 6> inertia{};
    };

    struct RobotFactory;

    /// A serial chain loaded from a URDF. Read-only and safe to share; all math runs in the Rust core.
    class Robot
    {
    public:
        /// Load the chain from `base` (default: the URDF root) to `tip` (default: `tool0`, else the single
        /// deepest link). Throws std::runtime_error with a one-line message on any problem.
        static std::shared_ptr<Robot> load(const std::string &urdf, const std::string &base = "",
                                           const std::string &tip = "");
        /// The same chain carrying `payload` on its tip link: M, RM and everything downstream include it.
        /// Throws std::runtime_error for a negative or non-finite mass or an unphysical inertia.
        static std::shared_ptr<Robot> load(const std::string &urdf, const std::string &base, const std::string &tip,
                                           const Payload &payload);
        ~Robot();
        Robot(const Robot &) = delete;
        Robot &operator=(const Robot &) = delete;

        /// Number of movable joints.
        std::size_t dof() const;
        const std::vector<std::string> &jointNames() const;
        /// Position limits (±inf for continuous joints) and velocity limits of each joint.
        const std::vector<double> &lowerLimits() const;
        const std::vector<double> &upperLimits() const;
        const std::vector<double> &velocityLimits() const;

        /// World position of the tip link origin; `q` holds dof() values.
        std::array<double, 3> tipPosition(const double *q) const;
        /// The tip link frame's orientation (row-major rotation, world axes) at `q`: what a TipPoseGoal takes.
        std::array<double, 9> tipOrientation(const double *q) const;
        /// Reflected mass (kg) at the tip along `direction` (normalised).
        double reflectedMass(const double *q, const std::array<double, 3> &direction) const;

        struct Impl;
        const Impl &impl() const
        {
            return *impl_;
        }

    private:
        friend struct RobotFactory;  // the shim's: a Robot around a chain the Rust core has loaded already
        explicit Robot(std::unique_ptr<Impl> impl);
        std::unique_ptr<Impl> impl_;
        std::vector<std::string> jointNames_;
        std::vector<double> lower_, upper_, velocity_;
    };

    using RobotPtr = std::shared_ptr<Robot>;
}  // namespace rmplan
