#pragma once
// The estimation library's hand-derived Ceres cost functions: the paper's axis residual
// (paper_estimator.cpp) and the joint models' pose residuals with their parameterisation
// (joint_models.cpp). Internal to the library; a header of their own so that
// tests/test_gradients.cpp checks every analytic Jacobian against finite differences
// (ceres::GradientChecker).
#include <ceres/ceres.h>

#include <Eigen/Core>
#include <cmath>

#include "jointscan/core/rotation.hpp"
#include "jointscan/estimation/se3_residual.hpp"

namespace jointscan::cost_functions {

// Residual R_i la - lb of the least-squares form of (9): |R la - lb|^2 = 2 (1 - lb^T R la).
class AxisResidual final : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  explicit AxisResidual(const Eigen::Matrix3d& R) : R_(R) {}
  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> la(x[0]), lb(x[1]);
    Eigen::Map<Eigen::Vector3d> r(residuals);
    r = R_ * la - lb;
    if (jacobians) {
      using RowMajor3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
      if (jacobians[0]) Eigen::Map<RowMajor3>{jacobians[0]} = R_;
      if (jacobians[1]) Eigen::Map<RowMajor3>{jacobians[1]} = -RowMajor3::Identity();
    }
    return true;
  }

 private:
  Eigen::Matrix3d R_;
};

// Parameters are offsets from an anchor re-set before every solve (so they stay small and the
// parameterisation regular): la = normalize(la0 + E p), Q = Q0 exp([E q]x) (E: basis
// perpendicular to la0; a rotation of Q about la is the same joint as a shift of every angle,
// so that direction is left out), and for the revolute family ca = ca0 + E c,
// cb = cb0 + F c' (F = [f1 f2 lb0], f perpendicular to lb0).
struct AxisFrame {
  Eigen::Vector3d la0 = Eigen::Vector3d::UnitZ(), ca0 = Eigen::Vector3d::Zero(), cb0 = Eigen::Vector3d::Zero();
  Eigen::Matrix3d Q0 = Eigen::Matrix3d::Identity();
  Eigen::Matrix<double, 3, 2> E;  // perpendicular to la0
  Eigen::Matrix3d F;              // f1, f2 perpendicular to lb0, then lb0

  void anchor(const Eigen::Vector3d& la, const Eigen::Matrix3d& Q, const Eigen::Vector3d& ca,
              const Eigen::Vector3d& cb) {
    la0 = la, Q0 = Q, ca0 = ca, cb0 = cb;
    Eigen::Vector3d e1, e2, f1, f2;
    perpendicular_basis(la, &e1, &e2);
    E << e1, e2;
    const Eigen::Vector3d lb = Q * la;
    perpendicular_basis(lb, &f1, &f2);
    F << f1, f2, lb;
  }
  Eigen::Vector3d la(const double* p) const { return (la0 + E * Eigen::Vector2d(p[0], p[1])).normalized(); }
  Eigen::Matrix3d Q(const double* q) const { return Q0 * so3_exp(E * Eigen::Vector2d(q[0], q[1])); }
};

// Rotation part shared by the revolute family and planar: the model rotation, and the right
// perturbation e (A's frame) and change of lb caused by each of p (2), q (2), theta (1).
struct AxisRotation {
  Eigen::Matrix3d R, Q;
  Eigen::Vector3d la, lb;
  Eigen::Matrix<double, 3, 5> e;    // columns p0, p1, q0, q1, theta
  Eigen::Matrix<double, 3, 4> dlb;  // columns p0, p1, q0, q1

  AxisRotation(const AxisFrame& f, const double* p, const double* q, double theta) {
    const Eigen::Vector3d raw = f.la0 + f.E * Eigen::Vector2d(p[0], p[1]);
    la = raw.normalized();
    const Eigen::Vector3d qv = f.E * Eigen::Vector2d(q[0], q[1]);
    Q = f.Q0 * so3_exp(qv);
    const Eigen::Matrix3d rot = so3_exp(theta * la);
    R = Q * rot;
    lb = Q * la;
    // d la / d p = (I - la la^T) E / |raw|; Rot(la + dla, theta) = Rot exp(theta Jr(theta la) dla).
    const Eigen::Matrix<double, 3, 2> dla = (Eigen::Matrix3d::Identity() - la * la.transpose()) * f.E / raw.norm();
    e.leftCols<2>() = theta * so3_right_jacobian(theta * la) * dla;
    // Q exp(eta) Rot = R exp(Rot^T eta), eta = Jr(qv) E dq.
    const Eigen::Matrix<double, 3, 2> eta = so3_right_jacobian(qv) * f.E;
    e.block<3, 2>(0, 2) = rot.transpose() * eta;
    e.col(4) = la;
    dlb.leftCols<2>() = Q * dla;
    dlb.rightCols<2>() = -Q * skew(la) * eta;
  }
};

// Revolute / helical / cylindrical residual: t = cb - R ca + (h theta + d) lb.
// Parameter blocks: the globals g (10: p (2), q (2), ca offset (2), cb offset (3), pitch h (1);
// one block, so that the Schur elimination has a single block per row to update) and the
// pose's (theta, d) (2).
constexpr int kP = 0, kQ = 2, kCa = 4, kCb = 6, kPitch = 9, kNumAxisGlobals = 10;
class AxisCost final : public ceres::SizedCostFunction<6, kNumAxisGlobals, 2> {
 public:
  AxisCost(const RigidPose& obs, const AxisFrame* frame, const NoiseLevel* noise)
      : obs_(obs), frame_(frame), noise_(noise) {}

  static void model_pose(const AxisFrame& f, const double* g, const double* latent, Eigen::Matrix3d* R,
                         Eigen::Vector3d* t) {
    const AxisRotation rot(f, g + kP, g + kQ, latent[0]);
    *R = rot.R;
    *t = center_b(f, g) - rot.R * center_a(f, g) + (g[kPitch] * latent[0] + latent[1]) * rot.lb;
  }
  static Eigen::Vector3d center_a(const AxisFrame& f, const double* g) {
    return f.ca0 + f.E * Eigen::Vector2d(g[kCa], g[kCa + 1]);
  }
  static Eigen::Vector3d center_b(const AxisFrame& f, const double* g) {
    return f.cb0 + f.F * Eigen::Vector3d(g[kCb], g[kCb + 1], g[kCb + 2]);
  }

  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override {
    const AxisFrame& f = *frame_;
    const double* g = x[0];
    const double theta = x[1][0], h = g[kPitch], s = h * theta + x[1][1];
    const AxisRotation rot(f, g + kP, g + kQ, theta);
    const Eigen::Vector3d ca = center_a(f, g);
    const Eigen::Vector3d cb = center_b(f, g);
    const Eigen::Vector3d t = cb - rot.R * ca + s * rot.lb;
    const Eigen::Vector3d w = so3_log(obs_.R * rot.R.transpose());
    Eigen::Map<Eigen::Matrix<double, 6, 1>> r(residuals);
    const Eigen::Matrix3d Wr = rotation_whitening(*noise_, obs_.R);
    r.head<3>() = Wr * w;
    r.tail<3>() = (obs_.t - t) / noise_->translation;
    if (!jacobians) return true;
    // d r_rot = -Wr Jr^-1(w) R e (Wr of se3_residual.hpp); d r_t = -dt / sigma_t with
    // dt = R [ca]x e + s dlb (+ direct terms of each parameter).
    const Eigen::Matrix3d A = -Wr * so3_right_jacobian_inverse(w) * rot.R;
    const Eigen::Matrix3d B = rot.R * skew(ca);
    const double it = -1.0 / noise_->translation;
    using J6 = Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::RowMajor>;
    const auto rotation_column = [&](int k, const Eigen::Vector3d& dlb) {
      Eigen::Matrix<double, 6, 1> c;
      c.head<3>() = A * rot.e.col(k);
      c.tail<3>() = it * (B * rot.e.col(k) + s * dlb);
      return c;
    };
    if (jacobians[0]) {
      Eigen::Map<J6> J(jacobians[0], 6, kNumAxisGlobals);
      for (int k = 0; k < 4; ++k) J.col(kP + k) = rotation_column(k, rot.dlb.col(k));
      J.block<3, 2>(0, kCa).setZero();
      J.block<3, 2>(3, kCa) = -it * rot.R * f.E;
      J.block<3, 3>(0, kCb).setZero();
      J.block<3, 3>(3, kCb) = it * f.F;
      J.block<3, 1>(0, kPitch).setZero();
      J.block<3, 1>(3, kPitch) = it * theta * rot.lb;
    }
    if (jacobians[1]) {
      Eigen::Map<J6> J(jacobians[1], 6, 2);
      J.col(0) = rotation_column(4, Eigen::Vector3d::Zero());
      J.col(0).tail<3>() += it * h * rot.lb;
      J.col(1).head<3>().setZero();
      J.col(1).tail<3>() = it * rot.lb;
    }
    return true;
  }

 private:
  RigidPose obs_;
  const AxisFrame* frame_;
  const NoiseLevel* noise_;
};

// Rotation residual (3) and the out-of-plane translation (nb . t - h) / sigma_t (1): the
// in-plane translation is free, so its residual is zero at its optimum and is profiled out.
// Parameter blocks: p (2), q (2), h (1), theta (1).
class PlanarCost final : public ceres::SizedCostFunction<4, 2, 2, 1, 1> {
 public:
  PlanarCost(const RigidPose& obs, const AxisFrame* frame, const NoiseLevel* noise)
      : obs_(obs), frame_(frame), noise_(noise) {}

  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override {
    const AxisRotation rot(*frame_, x[0], x[1], x[3][0]);
    const Eigen::Vector3d w = so3_log(obs_.R * rot.R.transpose());
    Eigen::Map<Eigen::Vector4d> r(residuals);
    const Eigen::Matrix3d Wr = rotation_whitening(*noise_, obs_.R);
    r.head<3>() = Wr * w;
    r[3] = (rot.lb.dot(obs_.t) - x[2][0]) / noise_->translation;
    if (!jacobians) return true;
    const Eigen::Matrix3d A = -Wr * so3_right_jacobian_inverse(w) * rot.R;
    const double it = 1.0 / noise_->translation;
    using J4 = Eigen::Matrix<double, 4, Eigen::Dynamic, Eigen::RowMajor>;
    for (int b = 0; b < 2; ++b) {
      if (!jacobians[b]) continue;
      Eigen::Map<J4> J(jacobians[b], 4, 2);
      for (int k = 0; k < 2; ++k) {
        J.col(k).head<3>() = A * rot.e.col(2 * b + k);
        J(3, k) = it * rot.dlb.col(2 * b + k).dot(obs_.t);
      }
    }
    if (jacobians[2]) {
      Eigen::Map<Eigen::Vector4d> J(jacobians[2]);
      J << 0, 0, 0, -it;
    }
    if (jacobians[3]) {
      Eigen::Map<Eigen::Vector4d> J(jacobians[3]);
      J.head<3>() = A * rot.e.col(4);
      J[3] = 0;
    }
    return true;
  }

 private:
  RigidPose obs_;
  const AxisFrame* frame_;
  const NoiseLevel* noise_;
};

// Parameter blocks: ca (3), cb (3), and per pose d (3) with R_i = R0_i exp([d]x) (R0_i the
// anchor, re-set before every solve).
class SphericalCost final : public ceres::SizedCostFunction<6, 3, 3, 3> {
 public:
  SphericalCost(const RigidPose& obs, const Eigen::Matrix3d* R0, const NoiseLevel* noise)
      : obs_(obs), R0_(R0), noise_(noise) {}

  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> ca(x[0]), cb(x[1]), d(x[2]);
    const Eigen::Matrix3d R = *R0_ * so3_exp(d);
    const Eigen::Vector3d w = so3_log(obs_.R * R.transpose());
    Eigen::Map<Eigen::Matrix<double, 6, 1>> r(residuals);
    const Eigen::Matrix3d Wr = rotation_whitening(*noise_, obs_.R);
    r.head<3>() = Wr * w;
    r.tail<3>() = (obs_.t - (cb - R * ca)) / noise_->translation;
    if (!jacobians) return true;
    const double it = 1.0 / noise_->translation;
    using J6 = Eigen::Matrix<double, 6, 3, Eigen::RowMajor>;
    if (jacobians[0]) {
      Eigen::Map<J6> J(jacobians[0]);
      J.topRows<3>().setZero();
      J.bottomRows<3>() = it * R;
    }
    if (jacobians[1]) {
      Eigen::Map<J6> J(jacobians[1]);
      J.topRows<3>().setZero();
      J.bottomRows<3>() = -it * Eigen::Matrix3d::Identity();
    }
    if (jacobians[2]) {
      // e = Jr(d) dd; d r_rot = -Wr Jr^-1(w) R e; d t = R [ca]x e.
      const Eigen::Matrix3d e = so3_right_jacobian(d);
      Eigen::Map<J6> J(jacobians[2]);
      J.topRows<3>() = -Wr * so3_right_jacobian_inverse(w) * R * e;
      J.bottomRows<3>() = -it * R * skew(ca) * e;
    }
    return true;
  }

 private:
  RigidPose obs_;
  const Eigen::Matrix3d* R0_;
  const NoiseLevel* noise_;
};

}  // namespace jointscan::cost_functions
