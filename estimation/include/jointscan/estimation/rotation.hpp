#pragma once
// Small SO(3) helpers shared by the estimators and the simulators.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace jointscan {

// A rigid transform as rotation and translation: p_to = R * p_from + t.
struct RigidPose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

// Rotation by `angle_rad` about the unit `axis` (Rodrigues).
Eigen::Matrix3d rotation_about(const Eigen::Vector3d& axis, double angle_rad);

// Angle of a rotation matrix in [0, pi], robust near 0 and pi.
double rotation_angle(const Eigen::Matrix3d& R);

// The smallest rotation taking unit vector `from` onto unit vector `to`
// (axis from x to, angle between them; a half turn about any perpendicular when opposite).
Eigen::Matrix3d smallest_rotation(const Eigen::Vector3d& from, const Eigen::Vector3d& to);

// Angle between two unit vectors in degrees, in [0, 180].
double angle_between_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

// Angle between two lines (undirected axes) in degrees, in [0, 90].
double line_angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

// Distance from point p to the line through `point` with unit direction `dir`.
double distance_to_line(const Eigen::Vector3d& p, const Eigen::Vector3d& point,
                        const Eigen::Vector3d& dir);

// The rotation closest to M in the Frobenius norm (SVD projection onto SO(3)).
Eigen::Matrix3d project_to_rotation(const Eigen::Matrix3d& M);

}  // namespace jointscan
