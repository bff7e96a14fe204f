#include "jointscan/estimation/crlb.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <complex>

#include "jointscan/core/rotation.hpp"

namespace jointscan {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
constexpr int kGlobals = 9;  // la (2), lb (2), ca perpendicular (2), cb (3)

}  // namespace

RevoluteBound revolute_crlb_se3(const RevoluteJoint& truth, const std::vector<double>& angles,
                                const NoiseLevel& noise) {
  const int n = static_cast<int>(angles.size());
  // Fix the along-axis freedom as the estimators do: cb nearest the mean origin of A in B.
  Eigen::Vector3d mean_t = Eigen::Vector3d::Zero();
  const Eigen::Matrix3d R_zero = smallest_rotation(truth.axis_a, truth.axis_b);
  for (double phi : angles)
    mean_t += truth.center_b - rotation_about(truth.axis_b, phi) * R_zero * truth.center_a;
  mean_t /= std::max(n, 1);
  const double slide = truth.axis_b.dot(mean_t - truth.center_b);
  const Eigen::Vector3d ca = truth.center_a + slide * truth.axis_a;
  const Eigen::Vector3d cb = truth.center_b + slide * truth.axis_b;

  Eigen::Vector3d a1, a2, b1, b2;
  perpendicular_basis(truth.axis_a, &a1, &a2);
  perpendicular_basis(truth.axis_b, &b1, &b2);
  const double length = 1.0 + ca.norm() + cb.norm();
  // Model pose for globals g (offsets from the truth) and joint angle phi.
  const auto pose = [&](const Eigen::Matrix<double, kGlobals, 1>& g, double phi) {
    const Eigen::Vector3d la = (truth.axis_a + g[0] * a1 + g[1] * a2).normalized();
    const Eigen::Vector3d lb = (truth.axis_b + g[2] * b1 + g[3] * b2).normalized();
    RigidPose p;
    // S(G la, lb) G with G = S(la0, lb0): the same rotation at the truth, smooth around it
    // even when la0 and lb0 are nearly opposite.
    p.R = rotation_about(lb, phi) * smallest_rotation(R_zero * la, lb) * R_zero;
    const Eigen::Vector3d c_a = ca + g[4] * a1 + g[5] * a2;
    const Eigen::Vector3d c_b = cb + Eigen::Vector3d(g[6], g[7], g[8]);
    p.t = c_b - p.R * c_a;
    return p;
  };
  // Whitened residual of pose p against the reference pose q.
  const auto residual = [&](const RigidPose& p, const RigidPose& q) {
    return se3_residual(p.R, p.t, q.R, q.t, noise);
  };

  Eigen::Matrix<double, kGlobals, kGlobals> S = Eigen::Matrix<double, kGlobals, kGlobals>::Zero();
  const Eigen::Matrix<double, kGlobals, 1> zero = Eigen::Matrix<double, kGlobals, 1>::Zero();
  for (double phi : angles) {
    const RigidPose q = pose(zero, phi);
    Eigen::Matrix<double, 6, kGlobals> Jg;
    for (int k = 0; k < kGlobals; ++k) {
      // Central differences; steps in radians for directions, relative to the size for lengths.
      const double h = (k < 4 ? 1e-6 : 1e-6 * length);
      Eigen::Matrix<double, kGlobals, 1> d = zero;
      d[k] = h;
      Jg.col(k) = (residual(pose(d, phi), q) - residual(pose(-d, phi), q)) / (2 * h);
    }
    const double h = 1e-6;
    const Eigen::Matrix<double, 6, 1> Jl = (residual(pose(zero, phi + h), q) - residual(pose(zero, phi - h), q)) / (2 * h);
    // Schur complement of this pose's joint angle: F_gg - F_gl F_ll^-1 F_lg.
    const Eigen::Matrix<double, kGlobals, 1> Fgl = Jg.transpose() * Jl;
    S += Jg.transpose() * Jg - Fgl * Fgl.transpose() / Jl.squaredNorm();
  }
  const Eigen::Matrix<double, kGlobals, kGlobals> C = S.completeOrthogonalDecomposition().pseudoInverse();
  const Eigen::Matrix3d Pb = Eigen::Matrix3d::Identity() - truth.axis_b * truth.axis_b.transpose();
  RevoluteBound b;
  b.axis_a_deg = std::sqrt(std::max(0.0, C.block<2, 2>(0, 0).trace())) * kRadToDeg;
  b.axis_b_deg = std::sqrt(std::max(0.0, C.block<2, 2>(2, 2).trace())) * kRadToDeg;
  b.center_a = std::sqrt(std::max(0.0, C.block<2, 2>(4, 4).trace()));
  b.center_b = std::sqrt(std::max(0.0, (Pb * C.block<3, 3>(6, 6) * Pb).trace()));
  return b;
}

double revolute_axis_crlb_rotation_only_deg(const std::vector<double>& angles, double sigma) {
  const int n = static_cast<int>(angles.size());
  std::complex<double> resultant = 0;
  for (double phi : angles) resultant += std::polar(1.0, phi);
  const double rbar = n > 0 ? std::abs(resultant) / n : 1.0;
  const double spread = 1.0 - rbar * rbar;
  if (n == 0 || spread <= 0) return 90.0;
  return std::min(90.0, std::sqrt(2.0 * sigma * sigma / (n * spread)) * kRadToDeg);
}

}  // namespace jointscan
