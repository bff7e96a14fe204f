#include "jointscan/estimation/two_pose_joint.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <stdexcept>

#include "jointscan/estimation/model_selection.hpp"
#include "jointscan/estimation/se3_residual.hpp"

namespace jointscan {

namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

// The screw of a motion as one vector: axis u (3), the axis point nearest the reference point
// (3), the turn theta and the slide d along u (header).
using Screw = Eigen::Matrix<double, 8, 1>;
enum : int { kAxis = 0, kPoint = 3, kAngle = 6, kSlide = 7 };

Screw screw_of(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector3d& reference) {
  const Eigen::Vector3d w = so3_log(R);
  const double theta = w.norm();
  const Eigen::Vector3d u = w / theta;
  const double d = u.dot(t);
  const Eigen::Vector3d t_perp = t - d * u;
  // (I - R) c = t_perp for c perpendicular to u: R turns c by theta about u, so with
  // c x-ed by u the two-dimensional solve gives c = (t_perp + cot(theta/2) u x t_perp) / 2.
  const Eigen::Vector3d c0 = 0.5 * (t_perp + u.cross(t_perp) / std::tan(0.5 * theta));
  Screw s;
  s.segment<3>(kAxis) = u;
  s.segment<3>(kPoint) = c0 + (reference - c0).dot(u) * u;
  s[kAngle] = theta;
  s[kSlide] = d;
  return s;
}

// The perturbed motion of the header's convention.
RigidPose perturbed(const RigidPose& motion, const Eigen::Matrix<double, 6, 1>& xi) {
  return {so3_exp(xi.head<3>()) * motion.R, motion.t + xi.tail<3>()};
}

// Covariance of the screw by first-order propagation: with C = L L^T, the Jacobian times each
// column of L by central differences at eps of that 1-sigma step (the screw is smooth there;
// eps small beside 1 keeps the linearisation, large beside the rounding of the log map).
Eigen::Matrix<double, 8, 8> screw_covariance(const RigidPose& motion, const Eigen::Matrix<double, 6, 6>& L,
                                             const Eigen::Vector3d& reference) {
  constexpr double eps = 1e-3;
  Eigen::Matrix<double, 8, 6> JL;
  for (int k = 0; k < 6; ++k) {
    const RigidPose plus = perturbed(motion, eps * L.col(k)), minus = perturbed(motion, -eps * L.col(k));
    JL.col(k) = (screw_of(plus.R, plus.t, reference) - screw_of(minus.R, minus.t, reference)) / (2 * eps);
  }
  return JL * JL.transpose();
}

// RMS length of the part of a vector's covariance perpendicular to unit u.
double rms_across(const Eigen::Matrix3d& C, const Eigen::Vector3d& u) {
  const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - u * u.transpose();
  return std::sqrt(std::max(0.0, (P * C * P).trace()));
}

}  // namespace

TwoPoseJoint two_pose_joint(const RigidPose& motion, const PoseCovariance& covariance,
                            const TwoPoseJointOptions& options) {
  if (!motion.R.allFinite() || !motion.t.allFinite())
    throw std::invalid_argument("two_pose_joint: the motion has non-finite entries");
  const Eigen::LLT<PoseCovariance> llt(0.5 * (covariance + covariance.transpose()));
  if (!covariance.allFinite() || llt.info() != Eigen::Success)
    throw std::invalid_argument("two_pose_joint: the covariance is not symmetric positive definite");
  const Eigen::Vector3d& p = options.reference_point;
  const Eigen::Vector3d w = so3_log(motion.R);
  Eigen::Matrix<double, 6, 1> xi;
  xi << w, motion.t;

  TwoPoseJoint out;
  out.motion_chi2 = xi.dot(llt.solve(xi));
  const Eigen::Matrix3d C_ww = covariance.topLeftCorner<3, 3>(), C_tw = covariance.bottomLeftCorner<3, 3>();
  const Eigen::LLT<Eigen::Matrix3d> llt_ww(C_ww);
  out.rotation_chi2 = w.dot(llt_ww.solve(w));
  const double size = (motion.R * p + motion.t - p).norm();
  const double theta = w.norm();
  const bool rotation_negligible =
      options.part_radius > 0 && theta * options.part_radius <= kNegligibleMisfit * size;

  out.point = p;
  if (out.motion_chi2 < chi2_quantile_3sigma(6)) {
    out.type = JointType::rigid;
  } else if (out.rotation_chi2 < chi2_quantile_3sigma(3) || rotation_negligible) {
    // A translation: t given no rotation, t - C_tw C_ww^-1 w, and its covariance.
    out.type = JointType::prismatic;
    const Eigen::Vector3d t = motion.t - C_tw * llt_ww.solve(w);
    const Eigen::Matrix3d C_t =
        covariance.bottomRightCorner<3, 3>() - C_tw * llt_ww.solve(C_tw.transpose());
    out.displacement = t.norm();
    out.axis = t / out.displacement;
    out.displacement_sigma = std::sqrt(std::max(0.0, out.axis.dot(C_t * out.axis)));
    out.axis_sigma_deg = rms_across(C_t, out.axis) / out.displacement * kDegPerRad;
    out.model_motion = {Eigen::Matrix3d::Identity(), t};
  } else {
    Screw s = screw_of(motion.R, motion.t, p);
    Eigen::Matrix<double, 8, 8> C = screw_covariance(motion, llt.matrixL(), p);
    out.slide_chi2 = s[kSlide] * s[kSlide] / C(kSlide, kSlide);
    const bool slide_negligible = std::abs(s[kSlide]) <= kNegligibleMisfit * size;
    out.type = out.slide_chi2 < chi2_quantile_3sigma(1) || slide_negligible ? JointType::revolute
                                                                             : JointType::helical;
    if (out.type == JointType::revolute) {
      // Conditioned on no slide (header).
      const Screw gain = C.col(kSlide) / C(kSlide, kSlide);
      const double slide = s[kSlide];
      s -= gain * slide;
      C -= gain * C.row(kSlide);
    }
    out.axis = s.segment<3>(kAxis).normalized();
    out.point = s.segment<3>(kPoint) + (p - s.segment<3>(kPoint)).dot(out.axis) * out.axis;
    out.angle_rad = s[kAngle];
    out.displacement = out.type == JointType::helical ? s[kSlide] : 0.0;
    out.pitch = out.displacement / out.angle_rad;
    out.axis_sigma_deg = rms_across(C.block<3, 3>(kAxis, kAxis), out.axis) * kDegPerRad;
    out.point_sigma = rms_across(C.block<3, 3>(kPoint, kPoint), out.axis);
    out.angle_sigma_rad = std::sqrt(std::max(0.0, C(kAngle, kAngle)));
    out.displacement_sigma = out.type == JointType::helical ? std::sqrt(C(kSlide, kSlide)) : 0.0;
    const Eigen::Matrix3d R = rotation_about(out.axis, out.angle_rad);
    out.model_motion = {R, out.point - R * out.point + out.displacement * out.axis};
  }
  out.rotation_residual_rad = rotation_angle(motion.R * out.model_motion.R.transpose());
  out.translation_residual = (motion.t - out.model_motion.t).norm();
  return out;
}

}  // namespace jointscan
