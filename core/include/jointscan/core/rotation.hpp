#pragma once
// Rotations and rigid poses (SO(3), SE(3)), shared by every library: the rotation of an axis and
// angle, the exp and log maps and their Jacobians, angles between directions and lines.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace jointscan {

// A rigid transform as rotation and translation: p_to = R * p_from + t.
struct RigidPose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

// [v]x: the matrix of the cross product v x .
Eigen::Matrix3d skew(const Eigen::Vector3d& v);

// Rotation vector of R (log map of SO(3)), norm in [0, pi].
Eigen::Vector3d so3_log(const Eigen::Matrix3d& R);

// exp of a rotation vector (Rodrigues; I + [v]x below 1e-12 rad).
Eigen::Matrix3d so3_exp(const Eigen::Vector3d& v);

// Right Jacobian of SO(3): exp(v + dv) = exp(v) exp(Jr(v) dv) to first order, and its inverse:
//   Jr(v)    = I - (1 - cos a) / a^2 [v]x + (a - sin a) / a^3 [v]x^2,   a = |v|
//   Jr^-1(v) = I + 1/2 [v]x + (1 / a^2 - (1 + cos a) / (2 a sin a)) [v]x^2
Eigen::Matrix3d so3_right_jacobian(const Eigen::Vector3d& v);
Eigen::Matrix3d so3_right_jacobian_inverse(const Eigen::Vector3d& v);

// exp of a twist (rotation vector omega, translation t) as a left update: x -> exp([omega]x) x + t.
Eigen::Isometry3d twist_to_pose(const Eigen::Matrix<double, 6, 1>& twist);

// Two unit vectors completing unit v to a right-handed orthonormal basis (e1, e2, v):
// e1 = v x (x or y axis, whichever is further from v), normalised; e2 = v x e1.
void perpendicular_basis(const Eigen::Vector3d& v, Eigen::Vector3d* e1, Eigen::Vector3d* e2);
// e1 of perpendicular_basis: a unit vector perpendicular to unit v.
Eigen::Vector3d any_perpendicular(const Eigen::Vector3d& v);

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
