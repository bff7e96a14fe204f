#include "jointscan/estimation/paper_estimator.hpp"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>

#include "cost_functions.hpp"

namespace jointscan {
namespace {

using cost_functions::AxisResidual;  // (9) in least-squares form

constexpr double kRadToDeg = 180.0 / M_PI;
// Relative size below which a singular value of M's gap or of (11) counts as zero: far above
// double rounding (~1e-16) and far below any real motion (the gap of a 0.01 degree sweep is ~1e-9).
constexpr double kDegenerateRelative = 1e-11;
constexpr double kWeakRangeDeg = 5.0;
constexpr double kMotionOverNoise = 3.0;

Eigen::Matrix3d sum_of_rotations(const std::vector<RigidPose>& poses) {
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  for (const auto& p : poses) M += p.R;
  return M;
}

// Signed angle of the rotation R about unit axis (R must fix the axis), radians in (-pi, pi];
// u is any unit vector perpendicular to the axis.
double signed_angle_about(const Eigen::Matrix3d& R, const Eigen::Vector3d& axis,
                          const Eigen::Vector3d& u) {
  const Eigen::Vector3d v = R * u;
  return std::atan2(axis.dot(u.cross(v)), u.dot(v));
}

// Joint angles (radians) relative to pose 0 about lb, from the corrected rotations R'_i:
// R'_i R'_0^T maps lb to lb, a rotation about lb by the joint angle change.
std::vector<double> joint_angles_rad(const std::vector<Eigen::Matrix3d>& corrected,
                                     const Eigen::Vector3d& axis_b) {
  std::vector<double> angles;
  angles.reserve(corrected.size());
  if (corrected.empty()) return angles;
  const Eigen::Vector3d u = any_perpendicular(axis_b);
  const Eigen::Matrix3d first_inverse = corrected[0].transpose();
  angles.push_back(0.0);
  for (std::size_t i = 1; i < corrected.size(); ++i)
    angles.push_back(signed_angle_about(corrected[i] * first_inverse, axis_b, u));
  return angles;
}

std::vector<Eigen::Matrix3d> corrected_rotations(const std::vector<RigidPose>& poses,
                                                 const AxisPair& axis) {
  std::vector<Eigen::Matrix3d> corrected;
  corrected.reserve(poses.size());
  for (const auto& p : poses) corrected.push_back(corrected_rotation(p.R, axis));
  return corrected;
}

std::vector<PoseFit> fits_from_corrected(const std::vector<RigidPose>& poses,
                                         const std::vector<Eigen::Matrix3d>& corrected,
                                         const RevoluteJoint& joint) {
  const std::vector<double> angles = joint_angles_rad(corrected, joint.axis_b);
  std::vector<PoseFit> fits(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Matrix3d& Rc = corrected[i];
    fits[i].angle_deg = angles[i] * kRadToDeg;
    fits[i].rotation_residual_deg = rotation_angle(Rc.transpose() * poses[i].R) * kRadToDeg;
    fits[i].translation_residual = (Rc * joint.center_a + poses[i].t - joint.center_b).norm();
  }
  return fits;
}

MotionDiagnostics diagnose_motion(const std::vector<RigidPose>& poses,
                                  const std::vector<PoseFit>& fits) {
  MotionDiagnostics d;
  d.num_poses = static_cast<int>(poses.size());
  if (poses.empty()) {
    d.warnings.push_back("no poses: nothing to estimate");
    return d;
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum_of_rotations(poses));
  d.singular_values = svd.singularValues();
  d.singular_value_gap = (d.singular_values(0) - d.singular_values(1)) / d.num_poses;
  std::vector<double> angles;
  for (const auto& f : fits) angles.push_back(f.angle_deg);
  d.angle_range_deg = circular_range_deg(angles, kAngleRangeTrimFraction);

  if (d.num_poses < 2) {
    d.warnings.push_back("only one pose: a joint needs at least two (three for error bars)");
  } else if (d.singular_value_gap <= kDegenerateRelative) {
    d.warnings.push_back("all poses have the same rotation: no joint motion to determine the axis");
  } else {
    d.axis_determined = true;
    if (d.num_poses < 3)
      d.warnings.push_back("only " + std::to_string(d.num_poses) +
                           " poses: the axis is fitted exactly and its uncertainty is unknown");
  }
  if (d.num_poses >= 2 && d.angle_range_deg < kWeakRangeDeg) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "observed joint-angle range %.3g deg is below %.0f deg: the axis is poorly "
                  "determined",
                  d.angle_range_deg, kWeakRangeDeg);
    d.warnings.push_back(buf);
  }
  // Motion vs noise: spread of the joint angles against the per-axis rotation noise, which
  // the off-axis residuals show (two components each, four axis DoF fitted).
  if (d.num_poses >= 3) {
    double sum = 0, sum2 = 0, sum_theta2 = 0;
    for (const auto& f : fits) {
      sum += f.angle_deg;
      sum2 += f.angle_deg * f.angle_deg;
      sum_theta2 += f.rotation_residual_deg * f.rotation_residual_deg;
    }
    const double n = d.num_poses;
    const double angle_sd = std::sqrt(std::max(0.0, sum2 / n - (sum / n) * (sum / n)));
    const double noise = std::sqrt(sum_theta2 / std::max(1.0, 2.0 * n - 4.0));
    if (d.axis_determined && angle_sd < kMotionOverNoise * noise) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "the joint angles spread %.3g deg (sd), less than %.0fx the rotation noise "
                    "%.3g deg: the motion is not distinguishable from noise",
                    angle_sd, kMotionOverNoise, noise);
      d.warnings.push_back(buf);
    }
  }
  return d;
}

EstimateUncertainty estimate_uncertainty(const std::vector<RigidPose>& corrected,
                                         const RevoluteEstimate& e) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  EstimateUncertainty u;
  const int n = static_cast<int>(e.poses.size());
  double sum_theta2 = 0, sum_r2 = 0;
  std::complex<double> resultant = 0;
  for (const auto& f : e.poses) {
    const double theta = f.rotation_residual_deg / kRadToDeg;
    sum_theta2 += theta * theta;
    sum_r2 += f.translation_residual * f.translation_residual;
    resultant += std::polar(1.0, f.angle_deg / kRadToDeg);
  }
  const int rot_dof = 2 * n - 4, trans_dof = 3 * n - 5;
  const double sigma = rot_dof > 0 ? std::sqrt(sum_theta2 / rot_dof) : kInf;
  const double sigma_t = trans_dof > 0 ? std::sqrt(sum_r2 / trans_dof) : kInf;
  u.rotation_noise_deg = sigma * kRadToDeg;
  u.translation_noise = sigma_t;

  // Axis: the bound 2 sigma^2 / (N (1 - Rbar^2)) (docs/estimator.md#error-bound) with the observed
  // spread, 1 - Rbar^2.
  const double rbar = n > 0 ? std::abs(resultant) / n : 0.0;
  const double spread = 1.0 - rbar * rbar;
  u.axis_deg = 90.0;
  if (e.diagnostics.axis_determined && std::isfinite(sigma) && spread > kDegenerateRelative)
    u.axis_deg = std::min(90.0, std::sqrt(2.0 * sigma * sigma / (n * spread)) * kRadToDeg);

  // Centers: cov [ca; cb] = sigma_t^2 H^+, H = sum A_i^T A_i without its null space.
  u.center_a = u.center_b = kInf;
  if (!e.diagnostics.axis_determined || !std::isfinite(sigma_t)) return u;
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  for (const auto& p : corrected) {
    Eigen::Matrix<double, 3, 6> A;
    A << -p.R, Eigen::Matrix3d::Identity();
    H += A.transpose() * A;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(H);
  const auto& w = eig.eigenvalues();  // ascending; w(0) is the null space
  if (w(1) <= kDegenerateRelative * w(5)) return u;
  Eigen::Matrix<double, 6, 6> H_pinv = Eigen::Matrix<double, 6, 6>::Zero();
  for (int k = 1; k < 6; ++k)
    H_pinv += eig.eigenvectors().col(k) * eig.eigenvectors().col(k).transpose() / w(k);
  const Eigen::Matrix3d Pa = Eigen::Matrix3d::Identity() - e.joint.axis_a * e.joint.axis_a.transpose();
  const Eigen::Matrix3d Pb = Eigen::Matrix3d::Identity() - e.joint.axis_b * e.joint.axis_b.transpose();
  u.center_a = sigma_t * std::sqrt((Pa * H_pinv.topLeftCorner<3, 3>() * Pa).trace());
  u.center_b = sigma_t * std::sqrt((Pb * H_pinv.bottomRightCorner<3, 3>() * Pb).trace());
  return u;
}

}  // namespace

double axis_cost(const std::vector<RigidPose>& poses, const AxisPair& axis) {
  double cost = 0;
  for (const auto& p : poses) cost += 1.0 - axis.axis_b.dot(p.R * axis.axis_a);
  return cost;
}

AxisPair axis_closed_form(const std::vector<RigidPose>& poses) {
  AxisPair axis;
  if (poses.empty()) return axis;
  // (9) = N - lb^T M la: maximised over unit vectors by the top singular pair of M.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum_of_rotations(poses),
                                        Eigen::ComputeFullU | Eigen::ComputeFullV);
  axis.axis_a = svd.matrixV().col(0);
  axis.axis_b = svd.matrixU().col(0);
  return axis;
}

std::pair<int, int> pair_closest_to_90deg(const std::vector<RigidPose>& poses) {
  // angle(R_i^T R_j) closest to 90 deg <=> |cos| smallest <=> |trace(R_i^T R_j) - 1| smallest.
  std::pair<int, int> best{0, 0};
  double best_score = std::numeric_limits<double>::infinity();
  const int n = static_cast<int>(poses.size());
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const double score = std::abs(poses[i].R.cwiseProduct(poses[j].R).sum() - 1.0);
      if (score < best_score) {
        best_score = score;
        best = {i, j};
      }
    }
  return best;
}

AxisPair axis_method_a(const std::vector<RigidPose>& poses) {
  AxisPair axis;
  if (poses.size() < 2) return axis;
  const auto [i, j] = pair_closest_to_90deg(poses);
  // R_i^T R_j maps A's frame to itself and fixes la.
  const Eigen::Matrix3d relative = poses[i].R.transpose() * poses[j].R;
  const Eigen::AngleAxisd aa(relative);
  if (std::abs(aa.angle()) > 0) axis.axis_a = aa.axis();
  axis.axis_b = poses[i].R * axis.axis_a;
  return axis;
}

AxisPair axis_paper_iterative(const std::vector<RigidPose>& poses) {
  AxisPair axis = axis_method_a(poses);
  if (poses.size() < 2) return axis;
  ceres::Problem problem;
  double* la = axis.axis_a.data();
  double* lb = axis.axis_b.data();
  for (const auto& p : poses) problem.AddResidualBlock(new AxisResidual(p.R), nullptr, la, lb);
  problem.SetManifold(la, new ceres::SphereManifold<3>());
  problem.SetManifold(lb, new ceres::SphereManifold<3>());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 200;
  options.function_tolerance = 1e-15;
  options.gradient_tolerance = 1e-15;
  options.parameter_tolerance = 1e-15;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  axis.axis_a.normalize();
  axis.axis_b.normalize();
  return axis;
}

Eigen::Matrix3d corrected_rotation(const Eigen::Matrix3d& R, const AxisPair& axis) {
  return smallest_rotation(R * axis.axis_a, axis.axis_b) * R;
}

CenterSolution solve_centers(const std::vector<RigidPose>& corrected, const AxisPair& axis,
                             const Eigen::Vector3d& reference_point_b) {
  CenterSolution s;
  // (11): (sum A_i^T A_i) x = sum A_i^T t_i, A_i = [-R'_i, I], x = [ca; cb].
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
  for (const auto& p : corrected) {
    Eigen::Matrix<double, 3, 6> A;
    A << -p.R, Eigen::Matrix3d::Identity();
    H += A.transpose() * A;
    g += A.transpose() * p.t;
  }
  // H is symmetric positive semidefinite, so its SVD is its eigendecomposition (U = V).
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> svd(H);
  const Eigen::Matrix<double, 6, 6> V = svd.eigenvectors().rowwise().reverse();  // descending
  s.singular_values = svd.eigenvalues().reverse().cwiseMax(0.0);
  if (corrected.empty()) return s;
  // Minimum-norm solution without the null space (the last singular value, ~0 by construction,
  // and any further ones that vanish when the motion is degenerate).
  const double floor = kDegenerateRelative * s.singular_values(0);
  Eigen::Matrix<double, 6, 1> x = Eigen::Matrix<double, 6, 1>::Zero();
  for (int k = 0; k < 5; ++k)
    if (s.singular_values(k) > floor) x += V.col(k) * (V.col(k).dot(g) / s.singular_values(k));
  s.null_direction = V.col(5);
  if (s.null_direction.tail<3>().dot(axis.axis_b) < 0) s.null_direction = -s.null_direction;
  // Fix the freedom: x + s n with cb + s n_b nearest the reference point.
  const Eigen::Vector3d n_b = s.null_direction.tail<3>();
  if (n_b.squaredNorm() > 1e-6) x += ((reference_point_b - x.tail<3>()).dot(n_b) / n_b.squaredNorm()) * s.null_direction;
  s.center_a = x.head<3>();
  s.center_b = x.tail<3>();
  return s;
}

std::vector<PoseFit> fit_poses(const std::vector<RigidPose>& poses, const RevoluteJoint& joint) {
  return fits_from_corrected(poses, corrected_rotations(poses, {joint.axis_a, joint.axis_b}), joint);
}

double circular_range_deg(const std::vector<double>& angles_deg, double trim_fraction) {
  const std::size_t n = angles_deg.size();
  if (n < 2) return 0.0;
  std::vector<double> a;
  a.reserve(n);
  for (double x : angles_deg) a.push_back(std::fmod(std::fmod(x, 360.0) + 360.0, 360.0));
  std::sort(a.begin(), a.end());
  // Cut the circle open at the largest gap (between a[cut - 1] and a[cut]).
  std::size_t cut = 0;
  double largest_gap = a.front() + 360.0 - a.back();
  for (std::size_t i = 1; i < n; ++i)
    if (a[i] - a[i - 1] > largest_gap) {
      largest_gap = a[i] - a[i - 1];
      cut = i;
    }
  std::vector<double> line;
  line.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = (cut + k) % n;
    line.push_back(i < cut ? a[i] + 360.0 : a[i]);
  }
  const auto drop = static_cast<std::size_t>(std::floor(std::max(0.0, trim_fraction) * n));
  if (2 * drop >= n) return 0.0;
  return line[n - 1 - drop] - line[drop];
}

RevoluteEstimate estimate_revolute(const std::vector<RigidPose>& poses,
                                   const PaperEstimatorOptions& options) {
  using Method = PaperEstimatorOptions::AxisMethod;
  AxisPair axis = options.axis_method == Method::method_a        ? axis_method_a(poses)
                  : options.axis_method == Method::paper_iterative ? axis_paper_iterative(poses)
                                                                   : axis_closed_form(poses);
  // The correction does not depend on the sign of (la, lb): compute it once.
  const std::vector<Eigen::Matrix3d> Rc = corrected_rotations(poses, axis);
  // Sign convention: mean joint angle relative to pose 0 is >= 0.
  double mean_angle = 0;
  for (double a : joint_angles_rad(Rc, axis.axis_b)) mean_angle += a;
  if (mean_angle < 0) {
    axis.axis_a = -axis.axis_a;
    axis.axis_b = -axis.axis_b;
  }

  std::vector<RigidPose> corrected = poses;
  Eigen::Vector3d mean_origin_b = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < poses.size(); ++i) {
    corrected[i].R = Rc[i];
    mean_origin_b += poses[i].t;
  }
  if (!poses.empty()) mean_origin_b /= static_cast<double>(poses.size());
  const CenterSolution centers =
      solve_centers(corrected, axis, options.reference_point_b.value_or(mean_origin_b));

  RevoluteEstimate e;
  e.joint = RevoluteJoint{axis.axis_a, axis.axis_b, centers.center_a, centers.center_b};
  e.center_null_direction = centers.null_direction;
  e.poses = fits_from_corrected(poses, Rc, e.joint);
  double sum_rot2 = 0, sum_trans2 = 0;
  for (const auto& f : e.poses) {
    sum_rot2 += f.rotation_residual_deg * f.rotation_residual_deg;
    sum_trans2 += f.translation_residual * f.translation_residual;
  }
  if (!e.poses.empty()) {
    e.rms_rotation_deg = std::sqrt(sum_rot2 / e.poses.size());
    e.rms_translation = std::sqrt(sum_trans2 / e.poses.size());
  }
  e.diagnostics = diagnose_motion(poses, e.poses);
  e.uncertainty = estimate_uncertainty(corrected, e);
  return e;
}

}  // namespace jointscan
