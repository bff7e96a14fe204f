#include "jointscan/estimation/joint_models.hpp"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <memory>
#include <random>
#include <utility>
#include <vector>

#include "cost_functions.hpp"
#include "jointscan/core/robust_kernel.hpp"
#include "jointscan/estimation/paper_estimator.hpp"

namespace jointscan {
namespace {

using namespace cost_functions;

// chi^2 99.9% quantiles with 6 and 4 degrees of freedom.
constexpr double kChi2Quantile6 = 22.458;
constexpr double kChi2Quantile4 = 18.467;
// Relative noise change below which the noise iteration has converged.
constexpr double kNoiseTolerance = 0.01;

using Vector6d = Eigen::Matrix<double, 6, 1>;

// Signed angle of a rotation M that fixes the unit axis, about that axis (radians).
double twist_angle(const Eigen::Matrix3d& M, const Eigen::Vector3d& axis) {
  const Eigen::Vector3d w(M(2, 1) - M(1, 2), M(0, 2) - M(2, 0), M(1, 0) - M(0, 1));
  return std::atan2(0.5 * axis.dot(w), 0.5 * (M.trace() - 1.0));
}

// Weighted Karcher mean of rotations, minimising sum w_i |W R_i^T log(R_i R0^T)|^2 (the
// whitened rotation residual of se3_residual.hpp, W = whitening_a): chordal start, then
// Gauss-Newton steps on that cost, whose left step d (R0 <- exp([d]x) R0) solves
//   (sum_i w_i M_i) d = sum_i w_i M_i log(R_i R0^T),   M_i = R_i W^T W R_i^T
// (M_i = I for isotropic noise: the plain Karcher mean).
Eigen::Matrix3d rotation_mean(const std::vector<RigidPose>& poses, const std::vector<double>& w,
                              const Eigen::Matrix3d& whitening_a) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  double wsum = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    sum += w[i] * poses[i].R;
    wsum += w[i];
  }
  Eigen::Matrix3d R0 = project_to_rotation(sum);
  if (wsum <= 0) return R0;
  const Eigen::Matrix3d WtW = whitening_a.transpose() * whitening_a;
  for (int it = 0; it < 5; ++it) {
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < poses.size(); ++i) {
      const Eigen::Matrix3d M = poses[i].R * WtW * poses[i].R.transpose();
      H += w[i] * M;
      g += w[i] * M * so3_log(poses[i].R * R0.transpose());
    }
    const Eigen::Vector3d step = H.ldlt().solve(g);
    R0 = rotation_about(step.norm() > 0 ? step.normalized() : Eigen::Vector3d::UnitZ(), step.norm()) * R0;
    if (step.norm() < 1e-12) break;
  }
  return R0;
}

// ---------------------------------------------------------------------------------------------
// Model state and its solver: one implementation per family.
struct Information;
class Model {
 public:
  virtual ~Model() = default;
  // Fits the parameters to the active poses (robust: Cauchy loss with scale `cauchy_scale`).
  virtual void solve(const NoiseLevel& noise, bool robust, const std::vector<bool>& active) = 0;
  // Rotation residual log(R_obs R_model^T) (B's frame, rad) and squared translation residual of
  // pose i, unwhitened.
  virtual void residual(int i, Eigen::Vector3d* rot, double* trans2) const = 0;
  // Fills the type's parameters (and per-pose joint variables) of `fit`.
  virtual void export_to(JointFit* fit, const std::vector<bool>& active) const = 0;
  // Information at the optimum for the active poses (false: closed-form model, none). Re-sets
  // the anchor of the parameterisation to the current model (which does not change it).
  virtual bool information(const NoiseLevel& noise, const std::vector<bool>& active, Information* info) {
    return false;
  }
  // Revolute family: 1-sigma from `info` (information() at the optimum; others: zeros).
  virtual void uncertainty(const Information& info, const std::vector<bool>& active,
                           JointFit* fit) const {}
  // Closed-form models (no information()): 1-sigma from the noise level of the active poses.
  virtual void closed_form_uncertainty(const NoiseLevel& noise, const std::vector<bool>& active,
                                       JointFit* fit) const {}
  // JointFitOptions::chi2_tolerance of the iterative solves.
  double chi2_tolerance = 0.01;
};

// The iterative models share one structure: every pose's residual (rows values) depends on a few
// globals and on the pose's own joint variables, so the Gauss-Newton matrix is arrow-shaped. A
// dedicated Levenberg-Marquardt solves it by eliminating each pose's variables (Schur
// complement), with no generic sparse machinery: per iteration the pose blocks H_ll, H_lg, g_l
// and the globals' H_gg, g_g of  H = sum_i w_i J_i^T J_i,  g = sum_i w_i J_i^T r_i  are formed,
// and with the damped diagonal blocks A = H + lambda diag(H) (diagonal floored at 1e-6)
//   S = A_gg - sum_i H_lg,i^T A_ll,i^-1 H_lg,i,   S dg = -g_g + sum_i H_lg,i^T A_ll,i^-1 g_l,i,
//   dl_i = -A_ll,i^-1 (g_l,i + H_lg,i dg).
// Robust: the Cauchy kernel (core/robust_kernel.hpp) of the whitened residual norm |r_i| at
// scale a = kernel_scale (cauchy_scale below), by iteratively reweighted Gauss-Newton with
// w_i = 1 / (1 + |r_i|^2 / a^2) (the gradient is exact, so the minimum is the loss's). The trust
// region follows Ceres's Levenberg-Marquardt: the step quality q = actual / predicted cost
// decrease accepts a step above 1e-3 and then scales the
// radius 1/lambda by 1 / max(1/3, 1 - (2q - 1)^3), else divides it by v (doubling v).
//
// Every cost is chi^2 / 2 of whitened residuals, so an absolute tolerance has a fixed meaning: an
// accepted step that lowers chi^2 by less than JointFitOptions::chi2_tolerance (0.01) ends the
// solve. That moves the parameters by a small fraction of their standard error and BIC (penalty
// ln 6N per parameter) by nothing; relative tolerances would instead keep a fit of hundreds of
// poses crawling along a direction the data hardly determine (the spherical center of a revolute
// motion, the axis of a motionless one).

// The layout of one model's problem, with compile-time sizes: Rows residual values per pose, NG
// globals in blocks laid end to end, NL joint variables per pose. A held variable (free = 0)
// keeps a zero Jacobian column and a unit diagonal, so its step is exactly zero.
template <int Rows, int NG, int NL>
struct ArrowLayout {
  std::vector<double*> global_blocks;
  std::vector<int> global_block_sizes;  // summing to NG
  Eigen::Matrix<double, NG, 1> global_free = Eigen::Matrix<double, NG, 1>::Ones();
  Eigen::Matrix<double, NL, 1> latent_free = Eigen::Matrix<double, NL, 1>::Ones();
};

// The Levenberg-Marquardt solve of one ArrowLayout problem (above) over `poses`.
// Evaluate(i, residuals, jacobians): pose i's residual and, when jacobians is not null, the
// row-major Jacobians of every global block then of its joint-variable block (Ceres's
// CostFunction convention). Latent(i): pose i's joint-variable block.
template <int Rows, int NG, int NL, class Evaluate, class Latent>
class ArrowSolver {
  static_assert(NL <= NG, "the joint-variable block's Jacobian uses the globals' buffer size");
  using MatG = Eigen::Matrix<double, NG, NG>;
  using VecG = Eigen::Matrix<double, NG, 1>;
  using MatL = Eigen::Matrix<double, NL, NL>;
  using VecL = Eigen::Matrix<double, NL, 1>;
  using MatLG = Eigen::Matrix<double, NL, NG>;
  using VecR = Eigen::Matrix<double, Rows, 1>;
  using MatJ = Eigen::Matrix<double, Rows, NG + NL>;
  using RowMajor = Eigen::Matrix<double, Rows, Eigen::Dynamic, Eigen::RowMajor, Rows, NG>;

 public:
  ArrowSolver(const ArrowLayout<Rows, NG, NL>& layout, const std::vector<int>& poses, double kernel_scale,
              Evaluate& evaluate, Latent& latent)
      : layout_(layout),
        poses_(poses),
        m_(static_cast<int>(poses.size())),
        num_blocks_(static_cast<int>(layout.global_blocks.size())),
        kernel_scale_(kernel_scale),
        cauchy_(kernel_scale),
        evaluate_(evaluate),
        latent_(latent),
        J_(m_),
        r_(m_),
        w_(m_),
        H_ll_(m_),
        A_ll_inv_(m_),
        H_lg_(m_),
        g_l_(m_),
        step_l_(m_),
        block_jacobian_(num_blocks_ + 1),
        jacobian_ptr_(num_blocks_ + 1) {
    for (int b = 0, c = 0; b < num_blocks_; ++b)
      for (int k = 0; k < layout.global_block_sizes[b]; ++k) global_value_[c++] = layout.global_blocks[b] + k;
    for (int b = 0; b < num_blocks_; ++b) block_jacobian_[b].resize(Rows, layout.global_block_sizes[b]);
    block_jacobian_[num_blocks_].resize(Rows, NL);
    for (int b = 0; b <= num_blocks_; ++b) jacobian_ptr_[b] = block_jacobian_[b].data();
  }

  // Trust-region iterations from the current values (at most kMaxIterations).
  void minimise(double chi2_tolerance) {
    constexpr int kMaxIterations = 20;
    linearise();
    double current = 0;
    for (int k = 0; k < m_; ++k) current += 0.5 * loss(r_[k].squaredNorm());
    double radius = 1e4, v = 2;
    for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
      form_normal_equations();
      const VecG step_g = solve_reduced_system(1.0 / radius);
      double step_norm2 = 0, value_norm2 = 0;
      const double predicted = back_substitute(step_g, &step_norm2, &value_norm2);
      if (!(predicted > 0)) break;  // at a stationary point
      move(step_g, 1.0);
      const double trial = cost();
      const double quality = (current - trial) / predicted;
      if (std::isfinite(trial) && quality > 1e-3) {
        const double change = current - trial;
        current = trial;
        radius = std::min(1e16, radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * quality - 1.0, 3)));
        v = 2;
        // Ends: chi^2 change below the tolerance, or relative changes of cost or parameters at
        // rounding level.
        if (change < 0.5 * chi2_tolerance || change <= 1e-9 * (current + change)) break;
        if (step_norm2 <= 1e-20 * (value_norm2 + 1e-10)) break;
        linearise();
        continue;
      }
      move(step_g, -1.0);
      radius /= v;
      v *= 2;
    }
  }

 private:
  double weight(double s) const { return kernel_scale_ > 0 ? cauchy_.weight(s) : 1.0; }
  double loss(double s) const { return kernel_scale_ > 0 ? cauchy_.loss(s) : s; }

  // The robust cost at the current values.
  double cost() const {
    double c = 0;
    VecR residual;
    for (int i : poses_) {
      evaluate_(i, residual.data(), nullptr);
      c += loss(residual.squaredNorm());
    }
    return 0.5 * c;
  }

  // Per pose at the current values: the Jacobian (globals, then joint variables; held columns
  // zero), the residual and the loss weight.
  void linearise() {
    for (int k = 0; k < m_; ++k) {
      evaluate_(poses_[k], r_[k].data(), jacobian_ptr_.data());
      w_[k] = weight(r_[k].squaredNorm());
      for (int b = 0, c = 0; b <= num_blocks_; ++b) {
        J_[k].middleCols(c, block_jacobian_[b].cols()) = block_jacobian_[b];
        c += static_cast<int>(block_jacobian_[b].cols());
      }
      J_[k].template leftCols<NG>() *= layout_.global_free.asDiagonal();
      J_[k].template rightCols<NL>() *= layout_.latent_free.asDiagonal();
    }
  }

  // The blocks H_gg, g_g and per pose H_ll, H_lg, g_l of H = sum_i w_i J_i^T J_i and
  // g = sum_i w_i J_i^T r_i.
  void form_normal_equations() {
    H_gg_.setZero();
    g_g_.setZero();
    for (int k = 0; k < m_; ++k) {
      const auto Jg = J_[k].template leftCols<NG>();
      const auto Jl = J_[k].template rightCols<NL>();
      H_gg_.noalias() += w_[k] * Jg.transpose() * Jg;
      g_g_.noalias() += w_[k] * Jg.transpose() * r_[k];
      H_ll_[k].noalias() = w_[k] * Jl.transpose() * Jl;
      H_lg_[k].noalias() = w_[k] * Jl.transpose() * Jg;
      g_l_[k].noalias() = w_[k] * Jl.transpose() * r_[k];
    }
  }

  // The globals' step dg of the damped system, each pose's variables eliminated:
  //   S dg = -g_g + sum_i H_lg,i^T A_ll,i^-1 g_l,i   (keeps A_ll,i^-1 for back_substitute).
  VecG solve_reduced_system(double lambda) {
    MatG S = H_gg_;
    S.diagonal() += lambda * H_gg_.diagonal().cwiseMax(1e-6) + (VecG::Ones() - layout_.global_free);
    VecG b = -g_g_;
    for (int k = 0; k < m_; ++k) {
      MatL A = H_ll_[k];
      A.diagonal() += lambda * H_ll_[k].diagonal().cwiseMax(1e-6) + (VecL::Ones() - layout_.latent_free);
      A_ll_inv_[k] = A.inverse();
      const MatLG X = A_ll_inv_[k] * H_lg_[k];
      S.noalias() -= H_lg_[k].transpose() * X;
      b.noalias() += X.transpose() * g_l_[k];
    }
    return S.ldlt().solve(b);
  }

  // Each pose's step dl_i = -A_ll,i^-1 (g_l,i + H_lg,i dg); returns the model decrease
  // -(g^T d + 1/2 |J d|_w^2), undamped, and adds up the squared norms of the step and of the
  // values.
  double back_substitute(const VecG& step_g, double* step_norm2, double* value_norm2) {
    double predicted = 0;
    *step_norm2 = step_g.squaredNorm();
    *value_norm2 = 0;
    for (int c = 0; c < NG; ++c) *value_norm2 += *global_value_[c] * *global_value_[c];
    for (int k = 0; k < m_; ++k) {
      step_l_[k].noalias() = -A_ll_inv_[k] * (g_l_[k] + H_lg_[k] * step_g);
      const VecR Jd = J_[k].template leftCols<NG>() * step_g + J_[k].template rightCols<NL>() * step_l_[k];
      predicted -= w_[k] * (r_[k].dot(Jd) + 0.5 * Jd.squaredNorm());
      *step_norm2 += step_l_[k].squaredNorm();
      *value_norm2 += Eigen::Map<const VecL>(latent_(poses_[k])).squaredNorm();
    }
    return predicted;
  }

  // Adds sign times the step (globals step_g, joint variables step_l) to the values.
  void move(const VecG& step_g, double sign) {
    for (int c = 0; c < NG; ++c) *global_value_[c] += sign * step_g[c];
    for (int k = 0; k < m_; ++k) Eigen::Map<VecL>(latent_(poses_[k])) += sign * step_l_[k];
  }

  const ArrowLayout<Rows, NG, NL>& layout_;
  const std::vector<int>& poses_;
  const int m_;
  const int num_blocks_;
  const double kernel_scale_;  // Cauchy scale (0: least squares)
  const CauchyKernel cauchy_;
  Evaluate& evaluate_;
  Latent& latent_;
  std::array<double*, NG> global_value_;  // global column -> its value
  std::vector<MatJ> J_;
  std::vector<VecR> r_;
  std::vector<double> w_;
  std::vector<MatL> H_ll_, A_ll_inv_;
  std::vector<MatLG> H_lg_;
  std::vector<VecL> g_l_, step_l_;
  MatG H_gg_;
  VecG g_g_;
  std::vector<RowMajor> block_jacobian_;
  std::vector<double*> jacobian_ptr_;
};

template <int Rows, int NG, int NL, class Evaluate, class Latent>
void solve_arrow(const ArrowLayout<Rows, NG, NL>& layout, const std::vector<int>& poses, double kernel_scale,
                 double chi2_tolerance, Evaluate evaluate, Latent latent) {
  ArrowSolver<Rows, NG, NL, Evaluate, Latent>(layout, poses, kernel_scale, evaluate, latent).minimise(chi2_tolerance);
}

// The solve of every iterative model, in two passes: the active poses fit every parameter
// (with the robust loss if asked), then each other pose only its own joint variables, with the
// globals held.
template <int Rows, int NG, int NL, class Evaluate, class Latent>
void solve_inliers_then_others(ArrowLayout<Rows, NG, NL> layout, const std::vector<bool>& active, bool robust,
                               double kernel_scale, double chi2_tolerance, Evaluate evaluate, Latent latent) {
  for (bool inliers : {true, false}) {
    std::vector<int> poses;
    for (std::size_t i = 0; i < active.size(); ++i)
      if (active[i] == inliers) poses.push_back(static_cast<int>(i));
    if (poses.empty()) continue;
    if (!inliers) layout.global_free.setZero();
    solve_arrow(layout, poses, robust && inliers ? kernel_scale : 0.0, chi2_tolerance, evaluate, latent);
  }
}

// The Cauchy scale of the whitened residual norm: the outlier threshold's square root (the
// threshold bounds |r_i|^2), so that an outlier's weight is at most 1/2.
double cauchy_scale(JointType type) { return std::sqrt(outlier_threshold(type)); }

// Gauss-Newton information of a fit with one residual block per pose (3 rotation rows, then
// the translation rows), each depending on the shared globals and on the pose's own joint
// variables.
struct Information {
  Eigen::MatrixXd covariance;  // of the globals: inverse of the Schur complement
  double hat_rotation = 0;     // trace of the hat matrix J (J^T J)^-1 J^T over rotation rows
  double hat_translation = 0;  // ... over translation rows
  // sum_i (I - H_i) over the rotation rows (3 x 3, H_i pose i's diagonal hat block): the expected
  // scatter sum_i r_i r_i^T of the whitened rotation residuals when the noise is right.
  Eigen::Matrix3d rotation_residual_dof = Eigen::Matrix3d::Zero();
  // REML Fisher information of (log sigma_r^2, log sigma_t^2) (joint_models.hpp).
  Eigen::Matrix2d noise_information = Eigen::Matrix2d::Zero();
};

// One pose's whitened Jacobian: the free (tangent) columns of the globals and of its joint
// variables.
struct PoseJacobian {
  Eigen::MatrixXd global, latent;
};

// Evaluates `cost` at `blocks` (the globals' blocks, then the pose's joint-variable block) and
// keeps the columns `global_columns` (indices into the globals' blocks laid end to end) and
// `latent_columns` (into the last block): the others are held fixed by the model.
PoseJacobian pose_jacobian(const ceres::CostFunction& cost, const std::vector<const double*>& blocks,
                           const std::vector<int>& global_columns, const std::vector<int>& latent_columns) {
  const int rows = cost.num_residuals();
  const std::vector<int32_t>& sizes = cost.parameter_block_sizes();
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  std::vector<RowMajor> J(sizes.size());
  std::vector<double*> jacobians(sizes.size());
  for (std::size_t b = 0; b < sizes.size(); ++b) {
    J[b].resize(rows, sizes[b]);
    jacobians[b] = J[b].data();
  }
  std::vector<double> residuals(rows);
  cost.Evaluate(blocks.data(), residuals.data(), jacobians.data());
  Eigen::MatrixXd globals(rows, 0);
  for (std::size_t b = 0; b + 1 < sizes.size(); ++b) {
    globals.conservativeResize(rows, globals.cols() + sizes[b]);
    globals.rightCols(sizes[b]) = J[b];
  }
  PoseJacobian out{Eigen::MatrixXd(rows, global_columns.size()), Eigen::MatrixXd(rows, latent_columns.size())};
  for (std::size_t c = 0; c < global_columns.size(); ++c) out.global.col(c) = globals.col(global_columns[c]);
  for (std::size_t c = 0; c < latent_columns.size(); ++c) out.latent.col(c) = J.back().col(latent_columns[c]);
  return out;
}

// The information of the active poses (at least 3; else false), the joint variables of each
// eliminated by the Schur complement: Jg_i - P_i Jg_i with P_i = Jl_i (Jl_i^T Jl_i)^+ Jl_i^T.
bool schur_information(const std::vector<bool>& active, const std::function<PoseJacobian(int)>& pose,
                       Information* info) {
  std::vector<PoseJacobian> J;
  for (std::size_t i = 0; i < active.size(); ++i)
    if (active[i]) J.push_back(pose(static_cast<int>(i)));
  if (J.size() < 3) return false;
  const int num_global = static_cast<int>(J[0].global.cols());
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(num_global, num_global);
  for (PoseJacobian& b : J) {
    const Eigen::MatrixXd Hll = b.latent.transpose() * b.latent;
    const Eigen::MatrixXd Hll_inv = Hll.completeOrthogonalDecomposition().pseudoInverse();
    const Eigen::MatrixXd P = b.latent * Hll_inv * b.latent.transpose();
    b.global -= P * b.global;
    S += b.global.transpose() * b.global;
    b.latent = P;  // keep the latent projection for the hat matrix below
  }
  info->covariance = S.completeOrthogonalDecomposition().pseudoInverse();
  info->hat_rotation = info->hat_translation = 0;
  info->rotation_residual_dof.setZero();
  // Hat block of pose i: P_i + Jg_i C Jg_i^T (orthogonal split of the column space).
  // REML information I_ab = 1/2 tr(M D_a M D_b) of the residual projection
  // M = blockdiag(Q_i) - G C G^T (Q_i = I - P_i, G the stacked projected Jg_i, D_a the rows of
  // part a): 1/2 [sum_i tr(Q_i D_a Q_i D_b) - sum_i tr(C G_i^T (D_a Q_i D_b + D_b Q_i D_a) G_i)
  //              + tr(C S_a C S_b)],  S_a = sum_i G_i^T D_a G_i.
  Eigen::Matrix2d& I = info->noise_information;
  I.setZero();
  const int num_rows = static_cast<int>(J[0].global.rows());
  const int start_row[2] = {0, 3}, part_size[2] = {3, num_rows - 3};
  Eigen::MatrixXd S_part[2];
  for (Eigen::MatrixXd& Sa : S_part) Sa = Eigen::MatrixXd::Zero(num_global, num_global);
  for (const PoseJacobian& b : J) {
    const Eigen::MatrixXd H = b.latent + b.global * info->covariance * b.global.transpose();
    info->hat_rotation += H.topLeftCorner(3, 3).trace();
    info->rotation_residual_dof += Eigen::Matrix3d::Identity() - H.topLeftCorner(3, 3);
    info->hat_translation += H.bottomRightCorner(num_rows - 3, num_rows - 3).trace();
    const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(num_rows, num_rows) - b.latent;
    for (int a = 0; a < 2; ++a) {
      const auto Ga = b.global.middleRows(start_row[a], part_size[a]);
      S_part[a] += Ga.transpose() * Ga;
      for (int c = a; c < 2; ++c) {
        const auto Qac = Q.block(start_row[a], start_row[c], part_size[a], part_size[c]);
        const auto Gc = b.global.middleRows(start_row[c], part_size[c]);
        I(a, c) += 0.5 * (Qac.squaredNorm() - 2.0 * (info->covariance * Ga.transpose() * Qac * Gc).trace());
      }
    }
  }
  for (int a = 0; a < 2; ++a)
    for (int c = a; c < 2; ++c) I(a, c) += 0.5 * (info->covariance * S_part[a] * info->covariance * S_part[c]).trace();
  I(1, 0) = I(0, 1);
  return true;
}

// --- rigid and prismatic: closed forms (rotation and translation decouple) -------------------
class RigidPrismaticModel final : public Model {
 public:
  RigidPrismaticModel(JointType type, const std::vector<RigidPose>& poses)
      : type_(type), poses_(poses), d_(poses.size(), 0.0) {}

  void solve(const NoiseLevel& noise, bool robust, const std::vector<bool>& active) override {
    const int n = static_cast<int>(poses_.size());
    std::vector<double> w(n);
    for (int i = 0; i < n; ++i) w[i] = active[i] ? 1.0 : 0.0;
    // Iteratively reweighted least squares for the Cauchy kernel at cauchy_scale (a single pass
    // when not robust).
    const CauchyKernel cauchy(cauchy_scale(type_));
    for (int it = 0; it < (robust ? 20 : 1); ++it) {
      fit_weighted(w, noise.rotation_whitening_a);
      if (!robust) break;
      double change = 0;
      for (int i = 0; i < n; ++i) {
        if (!active[i]) continue;
        Eigen::Vector3d rot;
        double t2;
        residual(i, &rot, &t2);
        const double s = (rotation_whitening(noise, poses_[i].R) * rot).squaredNorm() + t2 / sq(noise.translation);
        const double wi = cauchy.weight(s);
        change = std::max(change, std::abs(wi - w[i]));
        w[i] = wi;
      }
      if (change < 1e-4) break;
    }
  }

  void residual(int i, Eigen::Vector3d* rot, double* trans2) const override {
    *rot = so3_log(poses_[i].R * R0_.transpose());
    const Eigen::Vector3d v = poses_[i].t - (t0_ + d_[i] * u_);
    *trans2 = v.squaredNorm();
  }

  // Prismatic: the least-squares line through the translations t_i = t0 + d_i u + e_i (e_i of
  // sigma_t per coordinate). To first order each of the two directions across u tilts u with
  // variance sigma_t^2 / sum d_i^2 (d_i about the inliers' mean, which t0 is) and moves t0 with
  // variance sigma_t^2 / m; axis_a = R0^T u adds the mean rotation's sigma_r^2 / m about each of
  // those directions. RMS over the two, as the revolute family's (AxisModel::uncertainty).
  void closed_form_uncertainty(const NoiseLevel& noise, const std::vector<bool>& active,
                               JointFit* fit) const override {
    if (type_ != JointType::prismatic) return;
    int m = 0;
    double spread2 = 0;
    for (std::size_t i = 0; i < poses_.size(); ++i)
      if (active[i]) ++m, spread2 += sq(d_[i]);
    if (m < 2 || !(spread2 > 0)) return;
    constexpr double kRadToDeg = 180.0 / M_PI;
    const double tilt2 = 2.0 * sq(noise.translation) / spread2;
    fit->uncertainty.axis_b_deg = std::sqrt(tilt2) * kRadToDeg;
    fit->uncertainty.axis_a_deg = std::sqrt(tilt2 + 2.0 * sq(noise.rotation_rad) / m) * kRadToDeg;
    fit->uncertainty.center_a = fit->uncertainty.center_b = std::sqrt(2.0 / m) * noise.translation;
  }

  void export_to(JointFit* fit, const std::vector<bool>&) const override {
    fit->rest.R = R0_;
    fit->rest.t = t0_;
    fit->center_b = t0_;
    if (type_ == JointType::prismatic) {
      fit->axis_b = u_;
      fit->axis_a = R0_.transpose() * u_;
      fit->displacements = d_;
    }
  }

 private:
  static double sq(double x) { return x * x; }

  void fit_weighted(const std::vector<double>& w, const Eigen::Matrix3d& rotation_whitening_a) {
    R0_ = rotation_mean(poses_, w, rotation_whitening_a);
    double wsum = 0;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < poses_.size(); ++i) {
      mean += w[i] * poses_[i].t;
      wsum += w[i];
    }
    t0_ = wsum > 0 ? Eigen::Vector3d(mean / wsum) : Eigen::Vector3d::Zero();
    if (type_ != JointType::prismatic) return;
    // Prismatic: the line through the weighted mean along the top principal direction.
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < poses_.size(); ++i) {
      const Eigen::Vector3d d = poses_[i].t - t0_;
      scatter += w[i] * d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
    Eigen::Vector3d u = eig.eigenvectors().col(2);
    if (u.dot(u_) < 0) u = -u;  // keep the sign stable across reweighting
    u_ = u;
    for (std::size_t i = 0; i < poses_.size(); ++i) d_[i] = u_.dot(poses_[i].t - t0_);
  }

  JointType type_;
  const std::vector<RigidPose>& poses_;
  Eigen::Matrix3d R0_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t0_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d u_ = Eigen::Vector3d::UnitX();
  std::vector<double> d_;
};

// --- revolute family and planar: R = Q Rot(la, theta), lb = Q la ----------------------------
// Parameterisation and residual: AxisFrame, AxisRotation, AxisCost (cost_functions.hpp).

// Model rotations of the start: the observed ones corrected onto (a, b), and a rotation G
// taking a onto b whose twist is the circular mean of theirs, so that the joint angles
// theta_i (Rm_i = G Rot(a, theta_i)) stay near 0 and never wrap below a half turn.
Eigen::Matrix3d start_rotations(const std::vector<RigidPose>& poses, const Eigen::Vector3d& a,
                                const Eigen::Vector3d& b, const std::vector<bool>& active,
                                std::vector<Eigen::Matrix3d>* Rm, std::vector<double>* theta) {
  const int n = static_cast<int>(poses.size());
  Rm->resize(n);
  theta->resize(n);
  for (int i = 0; i < n; ++i) (*Rm)[i] = smallest_rotation(poses[i].R * a, b) * poses[i].R;
  int ref = 0;
  while (ref < n - 1 && !active[ref]) ++ref;
  Eigen::Matrix3d G = (*Rm)[ref];
  double sin_sum = 0, cos_sum = 0;
  for (int i = 0; i < n; ++i) {
    if (!active[i]) continue;
    const double phi = twist_angle(G.transpose() * (*Rm)[i], a);
    sin_sum += std::sin(phi), cos_sum += std::cos(phi);
  }
  G = G * rotation_about(a, std::atan2(sin_sum, cos_sum));
  for (int i = 0; i < n; ++i) (*theta)[i] = twist_angle(G.transpose() * (*Rm)[i], a);
  return G;
}

class AxisModel final : public Model {
 public:
  AxisModel(JointType type, const std::vector<RigidPose>& poses, const RevoluteJoint& start,
            double pitch, const std::vector<bool>& active)
      : type_(type), poses_(poses), latent_(2 * poses.size(), 0.0) {
    const int n = static_cast<int>(poses.size());
    std::vector<Eigen::Matrix3d> Rm;
    std::vector<double> theta;
    const Eigen::Matrix3d G = start_rotations(poses, start.axis_a, start.axis_b, active, &Rm, &theta);
    Eigen::Vector3d cb = start.center_b;
    for (int i = 0; i < n; ++i) latent_[2 * i] = theta[i];
    g_[kPitch] = pitch;
    // Along-axis translation left by the revolute part: u_i = lb . (t_i - cb + R_i ca).
    std::vector<double> along(n);
    for (int i = 0; i < n; ++i) along[i] = start.axis_b.dot(poses[i].t - cb + Rm[i] * start.center_a);
    if (type == JointType::helical && pitch == 0) {
      // u_i = h theta_i + c by least squares over the active poses; c moves into cb.
      double st = 0, su = 0, stt = 0, stu = 0, m = 0;
      for (int i = 0; i < n; ++i) {
        if (!active[i]) continue;
        st += theta[i], su += along[i], stt += theta[i] * theta[i], stu += theta[i] * along[i], m += 1;
      }
      const double det = m * stt - st * st;
      g_[kPitch] = det > 1e-12 * m * m ? (m * stu - st * su) / det : 0.0;
      cb += ((su - g_[kPitch] * st) / std::max(m, 1.0)) * start.axis_b;
    }
    if (type == JointType::cylindrical)
      for (int i = 0; i < n; ++i) latent_[2 * i + 1] = along[i];
    frame_.anchor(start.axis_a, G, start.center_a, cb);
  }

  void solve(const NoiseLevel& noise, bool robust, const std::vector<bool>& active) override {
    reanchor();
    noise_ = noise;
    ArrowLayout<6, kNumAxisGlobals, 2> layout;
    layout.global_blocks = {g_};
    layout.global_block_sizes = {kNumAxisGlobals};
    layout.global_free.setZero();
    for (int c : free_globals()) layout.global_free[c] = 1;
    layout.latent_free.setZero();
    for (int c : latent_columns()) layout.latent_free[c] = 1;
    solve_inliers_then_others(
        layout, active, robust, cauchy_scale(type_), chi2_tolerance,
        [this](int i, double* r, double** J) {
          const double* x[] = {g_, &latent_[2 * i]};
          AxisCost(poses_[i], &frame_, &noise_).Evaluate(x, r, J);
        },
        [this](int i) { return &latent_[2 * i]; });
  }

  void residual(int i, Eigen::Vector3d* rot, double* trans2) const override {
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    AxisCost::model_pose(frame_, g_, &latent_[2 * i], &R, &t);
    *rot = so3_log(poses_[i].R * R.transpose());
    *trans2 = (poses_[i].t - t).squaredNorm();
  }

  void export_to(JointFit* fit, const std::vector<bool>& active) const override {
    fit->axis_a = la();
    fit->axis_b = lb();
    const double s = center_shift(active);
    fit->center_a = ca() + s * la();
    fit->center_b = cb() + s * lb();
    fit->pitch = type_ == JointType::helical ? g_[kPitch] : 0.0;
    const int n = static_cast<int>(poses_.size());
    fit->angles_rad.resize(n);
    if (type_ != JointType::revolute) fit->displacements.resize(n);
    for (int i = 0; i < n; ++i) {
      // Relative to pose 0, in (-pi, pi].
      fit->angles_rad[i] = std::remainder(latent_[2 * i] - latent_[0], 2 * M_PI);
      if (type_ == JointType::helical) fit->displacements[i] = g_[kPitch] * latent_[2 * i];
      if (type_ == JointType::cylindrical) fit->displacements[i] = latent_[2 * i + 1];
    }
  }

  bool information(const NoiseLevel& noise, const std::vector<bool>& active, Information* info) override;
  void uncertainty(const Information& info, const std::vector<bool>& active,
                   JointFit* fit) const override;

 private:
  Eigen::Vector3d la() const { return frame_.la(g_ + kP); }
  Eigen::Matrix3d Q() const { return frame_.Q(g_ + kQ); }
  Eigen::Vector3d lb() const { return Q() * la(); }
  Eigen::Vector3d ca() const { return AxisCost::center_a(frame_, g_); }
  Eigen::Vector3d cb() const { return AxisCost::center_b(frame_, g_); }

  // New anchor at the current parameters; every offset back to zero (the pitch stays).
  void reanchor() {
    frame_.anchor(la(), Q(), ca(), cb());
    std::fill(g_, g_ + kPitch, 0.0);
  }

  // Slide along the axis putting cb nearest the mean observed origin of A (paper_estimator).
  double center_shift(const std::vector<bool>& active) const {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    int n = 0;
    for (std::size_t i = 0; i < poses_.size(); ++i)
      if (active[i]) mean += poses_[i].t, ++n;
    return n == 0 ? 0.0 : lb().dot(mean / n - cb());
  }

  // The globals that move: all but the cb offset along the axis for cylindrical (d_i slides)
  // and the pitch for all but helical.
  std::vector<int> free_globals() const {
    std::vector<int> free;
    for (int c = 0; c < kNumAxisGlobals; ++c)
      if (!(type_ == JointType::cylindrical && c == kCb + 2) && !(type_ != JointType::helical && c == kPitch))
        free.push_back(c);
    return free;
  }
  // The joint variables of each pose that move: theta_i, and d_i for cylindrical.
  std::vector<int> latent_columns() const {
    return type_ == JointType::cylindrical ? std::vector<int>{0, 1} : std::vector<int>{0};
  }

  JointType type_;
  const std::vector<RigidPose>& poses_;
  AxisFrame frame_;
  NoiseLevel noise_;
  double g_[kNumAxisGlobals] = {};  // layout kP, kQ, kCa, kCb, kPitch
  std::vector<double> latent_;  // per pose: theta_i, slide d_i
};

bool AxisModel::information(const NoiseLevel& noise, const std::vector<bool>& active, Information* info) {
  reanchor();
  noise_ = noise;
  const std::vector<int> globals = free_globals();
  const std::vector<int> latents = latent_columns();
  return schur_information(active, [&](int i) {
    return pose_jacobian(AxisCost(poses_[i], &frame_, &noise_), {g_, &latent_[2 * i]}, globals, latents);
  }, info);
}

void AxisModel::uncertainty(const Information& info, const std::vector<bool>& active,
                            JointFit* fit) const {
  // Covariance of the globals: inverse Fisher information of the whitened inlier residuals
  // (Gauss-Newton), the per-pose joint variables eliminated by the Schur complement. At the
  // anchor (p = q = 0): d la = E dp, d lb = Q E dp - Q [la]x E dq (AxisRotation).
  const Eigen::MatrixXd& C = info.covariance;
  const int num_global = static_cast<int>(C.rows());
  const Eigen::Vector3d a = la(), b = lb();
  const Eigen::Matrix3d Qm = Q();
  const Eigen::Matrix3d Pa = Eigen::Matrix3d::Identity() - a * a.transpose();
  const Eigen::Matrix3d Pb = Eigen::Matrix3d::Identity() - b * b.transpose();
  Eigen::MatrixXd Da = Eigen::MatrixXd::Zero(3, num_global), Db = Eigen::MatrixXd::Zero(3, num_global);
  Da.leftCols(2) = frame_.E;
  Db.leftCols(2) = Qm * frame_.E;
  Db.middleCols(2, 2) = -Qm * skew(a) * frame_.E;
  // Reported centers: ca + s la, cb + s lb; their displacement perpendicular to the axis.
  const double s = center_shift(active);
  Eigen::MatrixXd Ma = s * Pa * Da, Mb = s * Pb * Db;
  Ma.middleCols(4, 2) += Pa * frame_.E;
  const int cb_size = type_ == JointType::cylindrical ? 2 : 3;
  Mb.middleCols(6, cb_size) += Pb * frame_.F.leftCols(cb_size);
  constexpr double kRadToDeg = 180.0 / M_PI;
  const auto rms = [&](const Eigen::MatrixXd& M) { return std::sqrt(std::max(0.0, (M * C * M.transpose()).trace())); };
  fit->uncertainty.axis_a_deg = rms(Da) * kRadToDeg;
  fit->uncertainty.axis_b_deg = rms(Db) * kRadToDeg;
  fit->uncertainty.center_a = rms(Ma);
  fit->uncertainty.center_b = rms(Mb);
}

// --- planar: R = Q Rot(na, theta), nb = Q na; nb . t = h ---------------------------------------
// Residual: PlanarCost (cost_functions.hpp).

class PlanarModel final : public Model {
 public:
  PlanarModel(const std::vector<RigidPose>& poses, const AxisPair& start, const std::vector<bool>& active)
      : poses_(poses), theta_(poses.size(), 0.0) {
    std::vector<Eigen::Matrix3d> Rm;
    const Eigen::Matrix3d G = start_rotations(poses, start.axis_a, start.axis_b, active, &Rm, &theta_);
    frame_.anchor(start.axis_a, G, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    std::vector<double> heights;
    for (std::size_t i = 0; i < poses.size(); ++i)
      if (active[i]) heights.push_back(start.axis_b.dot(poses[i].t));
    if (!heights.empty()) {
      std::nth_element(heights.begin(), heights.begin() + heights.size() / 2, heights.end());
      h_ = heights[heights.size() / 2];
    }
  }

  void solve(const NoiseLevel& noise, bool robust, const std::vector<bool>& active) override {
    reanchor();
    noise_ = noise;
    ArrowLayout<4, 5, 1> layout;
    layout.global_blocks = {p_, q_, &h_};
    layout.global_block_sizes = {2, 2, 1};
    solve_inliers_then_others(
        layout, active, robust, cauchy_scale(JointType::planar), chi2_tolerance,
        [this](int i, double* r, double** J) {
          const double* x[] = {p_, q_, &h_, &theta_[i]};
          PlanarCost(poses_[i], &frame_, &noise_).Evaluate(x, r, J);
        },
        [this](int i) { return &theta_[i]; });
  }

  void residual(int i, Eigen::Vector3d* rot, double* trans2) const override {
    const AxisRotation model(frame_, p_, q_, theta_[i]);
    *rot = so3_log(poses_[i].R * model.R.transpose());
    *trans2 = std::pow(model.lb.dot(poses_[i].t) - h_, 2);
  }

  bool information(const NoiseLevel& noise, const std::vector<bool>& active, Information* info) override {
    reanchor();
    noise_ = noise;
    return schur_information(active, [&](int i) {
      return pose_jacobian(PlanarCost(poses_[i], &frame_, &noise_), {p_, q_, &h_, &theta_[i]}, {0, 1, 2, 3, 4}, {0});
    }, info);
  }

  void export_to(JointFit* fit, const std::vector<bool>&) const override {
    const Eigen::Vector3d na = frame_.la(p_), nb = frame_.Q(q_) * na;
    fit->axis_a = na;
    fit->axis_b = nb;
    fit->center_b = h_ * nb;
    const int n = static_cast<int>(poses_.size());
    fit->angles_rad.resize(n);
    for (int i = 0; i < n; ++i) fit->angles_rad[i] = std::remainder(theta_[i] - theta_[0], 2 * M_PI);
  }

 private:
  void reanchor() {
    frame_.anchor(frame_.la(p_), frame_.Q(q_), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    std::fill(p_, p_ + 2, 0.0);
    std::fill(q_, q_ + 2, 0.0);
  }

  const std::vector<RigidPose>& poses_;
  AxisFrame frame_;
  NoiseLevel noise_;
  double p_[2] = {0, 0}, q_[2] = {0, 0};
  double h_ = 0;
  std::vector<double> theta_;
};

// --- spherical: R_i free, t = cb - R_i ca -----------------------------------------------------
// Residual: SphericalCost (cost_functions.hpp).

class SphericalModel final : public Model {
 public:
  SphericalModel(const std::vector<RigidPose>& poses, const std::vector<bool>& active)
      : poses_(poses), R0_(poses.size()), d_(3 * poses.size(), 0.0) {
    for (std::size_t i = 0; i < poses.size(); ++i) R0_[i] = poses[i].R;
    // Start: linear least squares of t_i = cb - R_i ca over the active poses (minimum norm:
    // for a revolute motion the center is free along the axis).
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Vector6d g = Vector6d::Zero();
    for (std::size_t i = 0; i < poses.size(); ++i) {
      if (!active[i]) continue;
      Eigen::Matrix<double, 3, 6> A;
      A << -poses[i].R, Eigen::Matrix3d::Identity();
      H += A.transpose() * A;
      g += A.transpose() * poses[i].t;
    }
    const Vector6d x = H.completeOrthogonalDecomposition().solve(g);
    for (int k = 0; k < 3; ++k) ca_[k] = x[k], cb_[k] = x[3 + k];
  }

  void solve(const NoiseLevel& noise, bool robust, const std::vector<bool>& active) override {
    reanchor();
    noise_ = noise;
    // The active poses fit the centers; the others then only their own rotation.
    ArrowLayout<6, 6, 3> layout;
    layout.global_blocks = {ca_, cb_};
    layout.global_block_sizes = {3, 3};
    solve_inliers_then_others(
        layout, active, robust, cauchy_scale(JointType::spherical), chi2_tolerance,
        [this](int i, double* r, double** J) {
          const double* x[] = {ca_, cb_, &d_[3 * i]};
          SphericalCost(poses_[i], &R0_[i], &noise_).Evaluate(x, r, J);
        },
        [this](int i) { return &d_[3 * i]; });
  }

  void residual(int i, Eigen::Vector3d* rot, double* trans2) const override {
    const Eigen::Matrix3d R = rotation(i);
    *rot = so3_log(poses_[i].R * R.transpose());
    *trans2 = (poses_[i].t - (Eigen::Vector3d(cb_) - R * Eigen::Vector3d(ca_))).squaredNorm();
  }

  bool information(const NoiseLevel& noise, const std::vector<bool>& active, Information* info) override {
    reanchor();
    noise_ = noise;
    return schur_information(active, [&](int i) {
      return pose_jacobian(SphericalCost(poses_[i], &R0_[i], &noise_), {ca_, cb_, &d_[3 * i]}, {0, 1, 2, 3, 4, 5},
                           {0, 1, 2});
    }, info);
  }

  void export_to(JointFit* fit, const std::vector<bool>&) const override {
    fit->center_a = Eigen::Vector3d(ca_[0], ca_[1], ca_[2]);
    fit->center_b = Eigen::Vector3d(cb_[0], cb_[1], cb_[2]);
  }

 private:
  Eigen::Matrix3d rotation(int i) const { return R0_[i] * so3_exp(Eigen::Vector3d(&d_[3 * i])); }
  void reanchor() {
    for (std::size_t i = 0; i < poses_.size(); ++i) R0_[i] = rotation(static_cast<int>(i));
    std::fill(d_.begin(), d_.end(), 0.0);
  }

  const std::vector<RigidPose>& poses_;
  NoiseLevel noise_;
  double ca_[3], cb_[3];
  std::vector<Eigen::Matrix3d> R0_;
  std::vector<double> d_;
};

std::unique_ptr<Model> make_model(JointType type, const std::vector<RigidPose>& poses,
                                  const JointFitStart& fit_start, const JointFit* previous,
                                  std::vector<bool>* active) {
  if (type == JointType::rigid || type == JointType::prismatic) {
    active->assign(poses.size(), true);
    return std::make_unique<RigidPrismaticModel>(type, poses);
  }
  RevoluteJoint start;
  double pitch = 0;
  if (previous) {
    *active = std::vector<bool>(previous->outlier.size());
    for (std::size_t i = 0; i < active->size(); ++i) (*active)[i] = !previous->outlier[i];
    start = RevoluteJoint{previous->axis_a, previous->axis_b, previous->center_a, previous->center_b};
    pitch = previous->pitch;
  } else {
    *active = fit_start.active;
    start = fit_start.joint;
  }
  switch (type) {
    case JointType::spherical:
      return std::make_unique<SphericalModel>(poses, *active);
    case JointType::planar:
      return std::make_unique<PlanarModel>(poses, AxisPair{start.axis_a, start.axis_b}, *active);
    default:
      return std::make_unique<AxisModel>(type, poses, start, pitch, *active);
  }
}

double square(double x) { return x * x; }

// chi^2 quantile at the 3-sigma level (0.9973) with 5 degrees of freedom.
constexpr double kChi2Quantile5ThreeSigma = 18.21;

// The direction dependence of the rotation noise (se3_residual.hpp) from the scatter
// C = sum_i r_i r_i^T of the inliers' rotation residuals whitened with the current W and
// sigma_r, and its expectation D = sum_i (I - H_i) were W right (Information). In the whitened
// coordinates the residual covariance is estimated (REML-like, fitted freedoms removed per
// direction) by K = D^-1/2 C D^-1/2, so e_A has covariance sigma_r^2 W^-1 K W^-1 and the new
// W = S^-1/2 with S = W^-1 K W^-1 / det(.)^(1/3). Directions of D with less than a tenth of the
// mean dof (the joint angle absorbs the rotation about the axis when the lever arm is short),
// or fewer than 3, carry no information on their own variance and keep the mean one; with
// fewer than two such directions W is kept. From the isotropic noise
// (W = I) the shape is adopted only when the likelihood-ratio test of isotropy rejects it,
//   nu (3 ln(tr K / 3) - ln det K) > q_0.9973(chi^2_5),   nu = tr D / 3,
// so that isotropic noise keeps the isotropic model and its full efficiency.
Eigen::Matrix3d updated_rotation_whitening(const Eigen::Matrix3d& W, const Eigen::Matrix3d& C,
                                           const Eigen::Matrix3d& D) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig_d(D);
  const Eigen::Vector3d d = eig_d.eigenvalues();
  const double mean_dof = d.sum() / 3;
  if (!(mean_dof > 0)) return W;
  // K in D's eigenbasis, then back.
  const Eigen::Matrix3d V = eig_d.eigenvectors();
  Eigen::Matrix3d K = V.transpose() * C * V;
  bool determined[3];
  int num_determined = 0;
  for (int k = 0; k < 3; ++k) num_determined += (determined[k] = d[k] >= std::max(3.0, 0.1 * mean_dof));
  if (num_determined < 2) return W;
  double determined_variance = 0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) K(a, b) = determined[a] && determined[b] ? K(a, b) / std::sqrt(d[a] * d[b]) : 0.0;
  for (int k = 0; k < 3; ++k) determined_variance += determined[k] ? K(k, k) / num_determined : 0.0;
  for (int k = 0; k < 3; ++k)
    if (!determined[k]) K(k, k) = determined_variance;
  K = V * K * V.transpose();
  const double det = K.determinant();
  if (!(det > 0)) return W;
  const bool isotropic = W == Eigen::Matrix3d::Identity();  // exactly, until a shape is adopted
  if (isotropic && mean_dof * (3 * std::log(K.trace() / 3) - std::log(det)) <= kChi2Quantile5ThreeSigma) return W;
  const Eigen::Matrix3d W_inv = W.inverse();
  const Eigen::Matrix3d S = W_inv * K * W_inv / std::cbrt(det / (W.determinant() * W.determinant()));
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig_s(0.5 * (S + S.transpose()));
  const Eigen::Matrix3d W_new = eig_s.eigenvectors() * eig_s.eigenvalues().cwiseInverse().cwiseSqrt().asDiagonal() *
                                eig_s.eigenvectors().transpose();
  return W_new.allFinite() ? W_new : W;
}

// One fit of a type: the model, the noise its residuals are whitened with, the active poses,
// and every pose's residuals under the current model. run_fit() iterates least squares (robust
// when a pose lies beyond the outlier threshold) and the noise estimate, then reports.
class FitState {
 public:
  FitState(JointType type, const std::vector<RigidPose>& poses, const JointFitOptions& options,
           const JointFitStart& fit_start, const JointFit* previous)
      : type_(type),
        poses_(poses),
        options_(options),
        start_(fit_start.noise),
        n_(static_cast<int>(poses.size())),
        threshold_(outlier_threshold(type)) {
    model_ = make_model(type, poses, fit_start, previous, &active_);
    model_->chi2_tolerance = options.chi2_tolerance;
    noise_ = options.noise;
    if (!(noise_.rotation_rad > 0)) noise_.rotation_rad = start_.rotation_rad;
    if (!(noise_.translation > 0)) noise_.translation = start_.translation;
    fit_.type = type;
    rot_a_.resize(n_);
    rot2_.resize(n_);
    trans2_.resize(n_);
    s_.resize(n_);
  }

  // Rounds of fit_once() and the noise estimate until the noise has converged.
  void fit_with_noise_rounds() {
    const int rounds = options_.estimate_noise ? std::max(1, options_.max_noise_rounds) : 1;
    for (int round = 0; round < rounds; ++round) {
      fit_once();
      if (!options_.estimate_noise) break;
      std::vector<bool> inlier(n_);
      for (int i = 0; i < n_; ++i) inlier[i] = !options_.robust || s_[i] <= threshold_;
      const NoiseLevel e = estimate_noise(inlier);
      const bool converged = std::abs(e.rotation_rad / noise_.rotation_rad - 1) < kNoiseTolerance &&
                             std::abs(e.translation / noise_.translation - 1) < kNoiseTolerance &&
                             (e.rotation_whitening_a - noise_.rotation_whitening_a).norm() < kNoiseTolerance;
      noise_ = e;
      if (converged) break;
      evaluate_residuals();  // whitened with the new noise for the next round's outlier test
    }
  }

  // The fit at the final model and noise: residuals, outliers, chi^2 and BIC, the parameters,
  // and with `covariance` the noise estimate and the uncertainties. The state's last step: the
  // fit is moved out.
  JointFit result() && {
    fit_.noise = noise_;
    const std::vector<bool> inlier = record_residuals();
    if (options_.covariance) fit_.noise_estimate = estimate_noise(inlier);
    fit_.num_parameters = joint_parameter_count(type_, n_);
    fit_.bic = fit_.chi2 + fit_.num_parameters * std::log(6.0 * n_);
    model_->export_to(&fit_, inlier);
    if (options_.covariance) {
      if (have_info_)
        model_->uncertainty(info_, inlier, &fit_);
      else
        model_->closed_form_uncertainty(noise_, inlier, &fit_);
      widen_for_serial_correlation(inlier);
    }
    return std::move(fit_);
  }

 private:
  // Per pose: the rotation residual in A's frame (e_A of se3_residual.hpp), its squared norm
  // whitened by the noise's direction dependence only (rot2, rad^2), the squared translation
  // residual, and s_i.
  void evaluate_residuals() {
    for (int i = 0; i < n_; ++i) {
      Eigen::Vector3d rot;
      model_->residual(i, &rot, &trans2_[i]);
      rot_a_[i] = poses_[i].R.transpose() * rot;
      rot2_[i] = (noise_.rotation_whitening_a * rot_a_[i]).squaredNorm();
      s_[i] = rot2_[i] / square(noise_.rotation_rad) + trans2_[i] / square(noise_.translation);
    }
  }

  // One least-squares fit of the active poses; only when a pose then lies beyond the outlier
  // threshold, the robust (Cauchy) fit of all poses decides the inliers and least squares is
  // repeated on them (so clean data is fitted with full efficiency, and no pose is left out
  // for good by an earlier decision).
  void fit_once() {
    model_->solve(noise_, false, active_);
    evaluate_residuals();
    const auto beyond = std::count_if(s_.begin(), s_.end(), [&](double x) { return x > threshold_; });
    if (!options_.robust || beyond == 0) {
      if (std::find(active_.begin(), active_.end(), false) == active_.end()) return;
      // Poses the start left out fit as well as the rest: take them back.
      active_.assign(n_, true);
      model_->solve(noise_, false, active_);
      evaluate_residuals();
      return;
    }
    // A model that leaves most poses beyond the threshold does not hold the motion; the robust
    // fit (breakdown point one half) cannot find a majority for it either, so its least-squares
    // fit stands.
    if (2 * beyond > n_) return;
    model_->solve(noise_, true, std::vector<bool>(n_, true));
    evaluate_residuals();
    for (int i = 0; i < n_; ++i) active_[i] = s_[i] <= threshold_;
    if (std::count(active_.begin(), active_.end(), true) < 3) return;
    model_->solve(noise_, false, active_);
    evaluate_residuals();
  }

  // Noise from the inliers by REML (joint_models.hpp): one Fisher-scoring step per round.
  NoiseLevel estimate_noise(const std::vector<bool>& inlier) {
    int m = 0;
    double sr = 0, st = 0;
    for (int i = 0; i < n_; ++i)
      if (inlier[i]) sr += rot2_[i], st += trans2_[i], ++m;
    const int values_per_pose = type_ == JointType::planar ? 1 : 3;
    have_info_ = model_->information(noise_, inlier, &info_);
    NoiseLevel e = noise_;
    const Eigen::Vector2d effective_dof =
        have_info_ ? reml_scoring_step(m, sr, st, values_per_pose, &e) : decoupled_noise(m, sr, st, &e);
    // Floors: 1e-3 of the start's noise (a rotation noise the fit cannot see from the
    // translations tends to 0, where the information degenerates), and 1e-9 rad.
    e.rotation_rad = std::max(e.rotation_rad, std::max(1e-9, 1e-3 * start_.rotation_rad));
    if (options_.estimate_rotation_shape) e.rotation_whitening_a = rotation_shape(inlier, m);
    e.translation = std::max(e.translation, 1e-9 * (1.0 + start_.translation));
    fit_.noise_dof[0] = std::max(effective_dof[0], 0.0);
    fit_.noise_dof[1] = std::max(effective_dof[1], 0.0);
    fit_.noise_estimable[0] = effective_dof[0] >= std::max(3.0, 0.3 * m);
    fit_.noise_estimable[1] = effective_dof[1] >= std::max(3.0, 0.1 * values_per_pose * m);
    return e;
  }

  // One Fisher-scoring step of (log sigma_r^2, log sigma_t^2) from the information at the
  // optimum (m inliers, sums sr, st of their squared residuals) into *e, and the REML score
  // test of the current noise (fit.noise_score_z). Returns the effective dof of each part.
  Eigen::Vector2d reml_scoring_step(int m, double sr, double st, int values_per_pose, NoiseLevel* e) {
    const Eigen::Vector2d dof(3 * m - info_.hat_rotation, values_per_pose * m - info_.hat_translation);
    const Eigen::Vector2d chi2(sr / square(noise_.rotation_rad), st / square(noise_.translation));
    Eigen::Vector2d score = Eigen::Vector2d::Zero();
    for (int a = 0; a < 2; ++a) {
      if (dof[a] > 0 && chi2[a] > 0) score[a] = 0.5 * dof[a] * std::log(chi2[a] / dof[a]);
      const double I_aa = info_.noise_information(a, a);
      fit_.noise_score_z[a] = I_aa > 0 ? 0.5 * (chi2[a] - dof[a]) / std::sqrt(I_aa) : 0.0;
    }
    // nu_a = 2 / (I^-1)_aa: the Schur complement of the other part's information, doubled.
    const Eigen::Matrix2d& I = info_.noise_information;
    Eigen::Vector2d effective_dof;
    for (int a = 0; a < 2; ++a) {
      const int b = 1 - a;
      effective_dof[a] = 2.0 * (I(b, b) > 0 ? I(a, a) - I(a, b) * I(a, b) / I(b, b) : I(a, a));
    }
    Eigen::Vector2d step = Eigen::Vector2d::Zero();  // in log sigma^2
    const double det = I.determinant();
    if (det > 1e-12 * I(0, 0) * I(1, 1) && det > 0) {
      step = I.inverse() * score;
    } else {
      for (int a = 0; a < 2; ++a) step[a] = I(a, a) > 0 ? score[a] / I(a, a) : 0.0;
    }
    // At most a factor 10 in sigma per round (a weakly determined part can take large steps).
    const double kMaxStep = std::log(100.0);
    for (int a = 0; a < 2; ++a) step[a] = std::clamp(step[a], -kMaxStep, kMaxStep);
    e->rotation_rad *= std::exp(0.5 * step[0]);
    e->translation *= std::exp(0.5 * step[1]);
    return effective_dof;
  }

  // Rigid, prismatic: rotation and translation decouple, h_r = 3, h_t = 3 (rigid) or 4 + m, so
  // each sigma is its residuals' RMS over the remaining dof. Returns those dof.
  Eigen::Vector2d decoupled_noise(int m, double sr, double st, NoiseLevel* e) const {
    Eigen::Vector2d effective_dof;
    effective_dof << 3 * m - 3.0, 3 * m - (type_ == JointType::prismatic ? 4.0 + m : 3.0);
    if (effective_dof[0] > 0) e->rotation_rad = std::sqrt(sr / effective_dof[0]);
    if (effective_dof[1] > 0) e->translation = std::sqrt(st / effective_dof[1]);
    return effective_dof;
  }

  // The direction dependence of the rotation noise (updated_rotation_whitening) from the
  // scatter of the m inliers' whitened rotation residuals. Rigid and prismatic have no hat
  // matrix: their mean rotation takes one dof per direction.
  Eigen::Matrix3d rotation_shape(const std::vector<bool>& inlier, int m) const {
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (int i = 0; i < n_; ++i)
      if (inlier[i]) {
        const Eigen::Vector3d r = noise_.rotation_whitening_a * rot_a_[i] / noise_.rotation_rad;
        scatter += r * r.transpose();
      }
    const Eigen::Matrix3d expected_scatter =
        have_info_ ? info_.rotation_residual_dof : Eigen::Matrix3d(std::max(m - 1, 0) * Eigen::Matrix3d::Identity());
    return updated_rotation_whitening(noise_.rotation_whitening_a, scatter, expected_scatter);
  }

  // Per-pose residuals, outliers and the chi^2 (each pose's s_i capped at outlier_cost) of the
  // fit; returns the inliers.
  std::vector<bool> record_residuals() {
    fit_.outlier.resize(n_);
    fit_.rotation_residual_rad.resize(n_);
    fit_.translation_residual.resize(n_);
    fit_.squared_residual = s_;
    fit_.chi2 = 0;
    std::vector<bool> inlier(n_);
    for (int i = 0; i < n_; ++i) {
      fit_.outlier[i] = options_.robust && s_[i] > threshold_;
      fit_.num_outliers += fit_.outlier[i];
      fit_.rotation_residual_rad[i] = rot_a_[i].norm();
      fit_.translation_residual[i] = std::sqrt(trans2_[i]);
      fit_.chi2 += std::min(s_[i], outlier_cost(n_));
      inlier[i] = !fit_.outlier[i];
    }
    return inlier;
  }

  // Serial correlation (joint_models.hpp): lag-1 autocorrelation of the whitened rotation
  // residuals over consecutive inliers, and the AR(1) variance factor of the error bars.
  void widen_for_serial_correlation(const std::vector<bool>& inlier) {
    double lagged = 0, total = 0;
    int pairs = 0;
    for (int i = 0; i < n_; ++i) {
      if (!inlier[i]) continue;
      const Eigen::Vector3d e = noise_.rotation_whitening_a * rot_a_[i];
      total += e.squaredNorm();
      if (i + 1 < n_ && inlier[i + 1]) lagged += e.dot(noise_.rotation_whitening_a * rot_a_[i + 1]), ++pairs;
    }
    const double rho = total > 0 ? lagged / total : 0.0;
    fit_.serial_correlation = rho;
    if (rho * std::sqrt(3.0 * pairs) >= 3.0) {
      const double factor = std::sqrt((1 + std::min(rho, 0.99)) / (1 - std::min(rho, 0.99)));
      for (double* u : {&fit_.uncertainty.axis_a_deg, &fit_.uncertainty.axis_b_deg, &fit_.uncertainty.center_a,
                        &fit_.uncertainty.center_b})
        *u *= factor;
    }
  }

  const JointType type_;
  const std::vector<RigidPose>& poses_;
  const JointFitOptions& options_;
  const NoiseLevel& start_;  // the start's noise (joint_fit_start)
  const int n_;
  const double threshold_;  // outlier threshold on s_i
  std::vector<bool> active_;
  std::unique_ptr<Model> model_;
  NoiseLevel noise_;
  JointFit fit_;
  std::vector<Eigen::Vector3d> rot_a_;
  std::vector<double> rot2_, trans2_, s_;
  Information info_;  // at the last estimate_noise(), when have_info_
  bool have_info_ = false;
};

JointFit run_fit(JointType type, const std::vector<RigidPose>& poses, const JointFitOptions& options,
                 const JointFitStart& fit_start, const JointFit* previous) {
  FitState state(type, poses, options, fit_start, previous);
  state.fit_with_noise_rounds();
  return std::move(state).result();
}

}  // namespace

const char* joint_type_name(JointType type) {
  switch (type) {
    case JointType::rigid: return "rigid";
    case JointType::prismatic: return "prismatic";
    case JointType::revolute: return "revolute";
    case JointType::helical: return "helical";
    case JointType::cylindrical: return "cylindrical";
    case JointType::spherical: return "spherical";
    case JointType::planar: return "planar";
  }
  return "?";
}

bool parse_joint_type(const std::string& name, JointType* type) {
  for (JointType t : kAllJointTypes)
    if (name == joint_type_name(t)) {
      *type = t;
      return true;
    }
  return false;
}

int joint_parameter_count(JointType type, int n) {
  switch (type) {
    case JointType::rigid: return 6;
    case JointType::prismatic: return 7 + n;
    case JointType::revolute: return 9 + n;
    case JointType::helical: return 10 + n;
    case JointType::cylindrical: return 8 + 2 * n;
    case JointType::spherical: return 6 + 3 * n;
    case JointType::planar: return 5 + 3 * n;
  }
  return 0;
}

double outlier_cost(int num_poses) { return 6.0 * std::log(6.0 * std::max(num_poses, 1)); }

double outlier_threshold(JointType type) {
  return type == JointType::planar ? kChi2Quantile4 : kChi2Quantile6;
}

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Least-median start robust to outlier poses: the relative motion of two poses of a revolute
// joint is a pure rotation about the axis, in A's frame R_i^T R_j = Rot(la, dphi) and
// R_i^T (t_j - t_i) = (I - R_i^T R_j) ca, so each pose pair gives a joint hypothesis
// (la, ca; lb = R_i la, cb = R_i ca + t_i). Hypotheses from random pairs (fixed seed) are scored
// by the medians of the rotation and translation residuals of the poses (each relative to the
// best median over the hypotheses, so that neither unit dominates); the best one is returned.
RevoluteJoint least_median_revolute(const std::vector<RigidPose>& poses) {
  const int n = static_cast<int>(poses.size());
  constexpr int kHypotheses = 40, kScored = 100;
  std::vector<RigidPose> scored;  // evenly spread subset scoring the hypotheses
  for (int k = 0; k < std::min(n, kScored); ++k) scored.push_back(poses[static_cast<std::size_t>(k) * n / std::min(n, kScored)]);
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::vector<RevoluteJoint> hypotheses;
  std::vector<double> med_rot, med_trans;
  for (int h = 0; h < 4 * kHypotheses && static_cast<int>(hypotheses.size()) < kHypotheses; ++h) {
    const int i = pick(rng), j = pick(rng);
    if (i == j) continue;
    const Eigen::Matrix3d R_rel = poses[i].R.transpose() * poses[j].R;
    const Eigen::AngleAxisd aa(R_rel);
    if (!(aa.angle() > 1e-6)) continue;
    const Eigen::Vector3d t_rel = poses[i].R.transpose() * (poses[j].t - poses[i].t);
    RevoluteJoint joint;
    joint.axis_a = aa.axis();
    joint.center_a = (Eigen::Matrix3d::Identity() - R_rel).jacobiSvd(Eigen::ComputeFullU | Eigen::ComputeFullV).solve(t_rel);
    joint.axis_b = poses[i].R * joint.axis_a;
    joint.center_b = poses[i].R * joint.center_a + poses[i].t;
    std::vector<double> rot, trans;
    for (const auto& f : fit_poses(scored, joint)) {
      rot.push_back(f.rotation_residual_deg);
      trans.push_back(f.translation_residual);
    }
    hypotheses.push_back(joint);
    med_rot.push_back(median(rot));
    med_trans.push_back(median(trans));
  }
  if (hypotheses.empty()) return estimate_revolute(poses).joint;
  const double best_rot = std::max(*std::min_element(med_rot.begin(), med_rot.end()), 1e-12);
  const double best_trans = std::max(*std::min_element(med_trans.begin(), med_trans.end()), 1e-12);
  std::size_t best = 0;
  for (std::size_t h = 1; h < hypotheses.size(); ++h)
    if (med_rot[h] / best_rot + med_trans[h] / best_trans < med_rot[best] / best_rot + med_trans[best] / best_trans)
      best = h;
  return hypotheses[best];
}

}  // namespace

JointFitStart joint_fit_start(const std::vector<RigidPose>& poses) {
  const int n = static_cast<int>(poses.size());
  JointFitStart s;
  s.active.assign(n, true);
  RevoluteEstimate estimate = estimate_revolute(poses);
  std::vector<PoseFit> fits = n >= 3 ? fit_poses(poses, least_median_revolute(poses)) : estimate.poses;
  // Median of a 2-D (rotation) / 3-D (translation) Gaussian residual magnitude: 1.177 / 1.538
  // sigma; poses beyond 4 sigma are dropped and the closed form refitted without them.
  const auto screen = [&](bool rotation) {
    std::vector<double> r;
    for (const auto& f : fits) r.push_back(rotation ? f.rotation_residual_deg : f.translation_residual);
    std::vector<double> sorted = r;
    std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
    const double sigma = sorted[n / 2] / (rotation ? 1.177 : 1.538);
    std::vector<bool> keep(n);
    int kept = 0;
    for (int i = 0; i < n; ++i) kept += (keep[i] = s.active[i] && r[i] <= 4.0 * sigma);
    if (kept < std::max(3, n / 2)) return;  // no clear majority: left to the robust fit
    std::vector<RigidPose> subset;
    for (int i = 0; i < n; ++i)
      if (keep[i]) subset.push_back(poses[i]);
    estimate = estimate_revolute(subset);
    s.active = keep;
    fits = fit_poses(poses, estimate.joint);
  };
  if (n >= 3) {
    screen(true);
    screen(false);
  }
  s.joint = estimate.joint;
  double extent = 0;
  for (const auto& p : poses) extent = std::max(extent, p.t.norm());
  // Floors keep the whitening finite for noise-free input: 1e-6 rad, 1e-9 of the extent.
  const double rot = estimate.uncertainty.rotation_noise_deg * M_PI / 180.0;
  const double trans = estimate.uncertainty.translation_noise;
  s.noise.rotation_rad = std::isfinite(rot) ? std::max(rot, 1e-6) : 1e-6;
  s.noise.translation = std::isfinite(trans) ? std::max(trans, 1e-9 * (1.0 + extent)) : 1e-9 * (1.0 + extent);
  return s;
}

JointFit fit_joint(JointType type, const std::vector<RigidPose>& poses, const JointFitOptions& options,
                   const JointFitStart* start) {
  if (start) return run_fit(type, poses, options, *start, nullptr);
  return run_fit(type, poses, options, joint_fit_start(poses), nullptr);
}

JointFit refit_joint(const JointFit& previous, const std::vector<RigidPose>& poses,
                     const JointFitOptions& options) {
  JointFitStart start;
  start.noise = previous.noise;
  return run_fit(previous.type, poses, options, start, &previous);
}

}  // namespace jointscan
