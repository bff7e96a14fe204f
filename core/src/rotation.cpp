#include "jointscan/core/rotation.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace jointscan {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Eigen::Vector3d so3_log(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d so3_exp(const Eigen::Vector3d& v) {
  const double a = v.norm();
  if (a < 1e-12) return Eigen::Matrix3d::Identity() + skew(v);
  return Eigen::AngleAxisd(a, v / a).toRotationMatrix();
}

Eigen::Matrix3d so3_right_jacobian(const Eigen::Vector3d& v) {
  const double a2 = v.squaredNorm(), a = std::sqrt(a2);
  const Eigen::Matrix3d S = skew(v);
  // Series below 1e-4 rad: 1/2 - a^2/24 and 1/6 - a^2/120, exact to double precision there.
  const double c1 = a < 1e-4 ? 0.5 - a2 / 24 : (1 - std::cos(a)) / a2;
  const double c2 = a < 1e-4 ? 1.0 / 6 - a2 / 120 : (a - std::sin(a)) / (a2 * a);
  return Eigen::Matrix3d::Identity() - c1 * S + c2 * S * S;
}

Eigen::Matrix3d so3_right_jacobian_inverse(const Eigen::Vector3d& v) {
  const double a2 = v.squaredNorm(), a = std::sqrt(a2);
  const Eigen::Matrix3d S = skew(v);
  const double c = a < 1e-4 ? 1.0 / 12 + a2 / 720 : 1 / a2 - (1 + std::cos(a)) / (2 * a * std::sin(a));
  return Eigen::Matrix3d::Identity() + 0.5 * S + c * S * S;
}

Eigen::Isometry3d twist_to_pose(const Eigen::Matrix<double, 6, 1>& twist) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = so3_exp(twist.head<3>());
  T.translation() = twist.tail<3>();
  return T;
}

void perpendicular_basis(const Eigen::Vector3d& v, Eigen::Vector3d* e1, Eigen::Vector3d* e2) {
  const Eigen::Vector3d seed = std::abs(v.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  *e1 = v.cross(seed).normalized();
  *e2 = v.cross(*e1);
}

Eigen::Vector3d any_perpendicular(const Eigen::Vector3d& v) {
  Eigen::Vector3d e1, e2;
  perpendicular_basis(v, &e1, &e2);
  return e1;
}

Eigen::Matrix3d rotation_about(const Eigen::Vector3d& axis, double angle_rad) {
  return Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
}

double rotation_angle(const Eigen::Matrix3d& R) {
  // atan2 of |skew part| and the cosine is accurate over the whole range, unlike acos(trace).
  const Eigen::Vector3d w(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  return std::atan2(0.5 * w.norm(), 0.5 * (R.trace() - 1.0));
}

Eigen::Matrix3d smallest_rotation(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  return Eigen::Quaterniond::FromTwoVectors(from, to).toRotationMatrix();
}

double angle_between_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

double line_angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), std::abs(a.dot(b))) * 180.0 / M_PI;
}

double distance_to_line(const Eigen::Vector3d& p, const Eigen::Vector3d& point,
                        const Eigen::Vector3d& dir) {
  const Eigen::Vector3d d = p - point;
  return (d - d.dot(dir) * dir).norm();
}

Eigen::Matrix3d project_to_rotation(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  S(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * S * svd.matrixV().transpose();
}

}  // namespace jointscan
