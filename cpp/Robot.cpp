#include "rmplan/Robot.hpp"

#include "internal.hpp"

namespace rmplan
{
    Robot::Robot(std::unique_ptr<Impl> impl) : impl_(std::move(impl))
    {
        for (const auto &name : impl_->handle->joint_names())
            jointNames_.emplace_back(std::string(name));
        for (double v : impl_->handle->lower_limits())
            lower_.push_back(v);
        for (double v : impl_->handle->upper_limits())
            upper_.push_back(v);
        for (double v : impl_->handle->velocity_limits())
            velocity_.push_back(v);
    }

    Robot::~Robot() = default;

    std::shared_ptr<Robot> Robot::load(const std::string &urdf, const std::string &base, const std::string &tip)
    {
        auto handle = callRust([&] { return ffi::load_robot(urdf, base, tip); });
        return std::shared_ptr<Robot>(new Robot(std::make_unique<Impl>(Impl{std::move(handle)})));
    }

    std::shared_ptr<Robot> Robot::load(const std::string &urdf, const std::string &base, const std::string &tip,
                                       const Payload &payload)
    {
        auto handle = callRust([&] {
            return ffi::load_robot_with_payload(urdf, base, tip, payload.mass, payload.com, payload.inertia);
        });
        return std::shared_ptr<Robot>(new Robot(std::make_unique<Impl>(Impl{std::move(handle)})));
    }

    std::size_t Robot::dof() const
    {
        return jointNames_.size();
    }

    const std::vector<std::string> &Robot::jointNames() const
    {
        return jointNames_;
    }

    const std::vector<double> &Robot::lowerLimits() const
    {
        return lower_;
    }

    const std::vector<double> &Robot::upperLimits() const
    {
        return upper_;
    }

    const std::vector<double> &Robot::velocityLimits() const
    {
        return velocity_;
    }

    std::array<double, 3> Robot::tipPosition(const double *q) const
    {
        return callRust([&] { return impl_->handle->tip_position(slice(q, dof())); });
    }

    std::array<double, 9> Robot::tipOrientation(const double *q) const
    {
        const auto pose = callRust([&] { return impl_->handle->tip_pose(slice(q, dof())); });
        std::array<double, 9> rotation{};
        std::copy(pose.begin(), pose.begin() + 9, rotation.begin());
        return rotation;
    }

    double Robot::reflectedMass(const double *q, const std::array<double, 3> &direction) const
    {
        return callRust([&] { return impl_->handle->reflected_mass(slice(q, dof()), direction); });
    }
}  // namespace rmplan
