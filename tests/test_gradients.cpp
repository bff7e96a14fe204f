// Every hand-derived Jacobian against finite differences (ceres::GradientChecker, 1e-6 relative
// per entry, absolute where either side is exactly zero): the SO(3) right Jacobians, the paper
// estimator's axis residual and the joint models' pose residuals (estimation/src/cost_functions.hpp),
// the robust ICP's residuals (registration/src/icp_jacobians.hpp), and the joint refinement's pair
// residuals in every unknown of its solve (pipeline/src/joint_refinement_residuals.hpp). Each is probed at random, seeded points away
// from any special value (non-zero offsets, joint values, pitch, slides; anisotropic noise).
#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <functional>
#include <random>

#include "cost_functions.hpp"
#include "icp_jacobians.hpp"
#include "joint_refinement_residuals.hpp"
#include "jointscan/core/rotation.hpp"
#include "jointscan/estimation/se3_residual.hpp"

namespace jointscan {
namespace {

constexpr double kRelativePrecision = 1e-6;
constexpr int kProbes = 20;

// Random values of a seeded generator.
struct Random {
  std::mt19937 rng;
  explicit Random(unsigned seed) : rng(seed) {}
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
  Eigen::Vector3d vector(double scale) { return {uniform(-scale, scale), uniform(-scale, scale), uniform(-scale, scale)}; }
  Eigen::Vector3d unit() { return vector(1.0).normalized(); }
  Eigen::Matrix3d rotation() { return so3_exp(unit() * uniform(0.1, 3.0)); }
  Eigen::Isometry3d pose(double turn, double shift) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = so3_exp(vector(turn));
    T.translation() = vector(shift);
    return T;
  }
  // A direction-dependent rotation noise: symmetric positive whitening with determinant 1.
  NoiseLevel noise() {
    NoiseLevel noise;
    noise.rotation_rad = uniform(0.005, 0.05);
    noise.translation = uniform(0.1, 2.0);
    const Eigen::Matrix3d R = rotation();
    const Eigen::Vector3d scales(uniform(0.5, 2.0), uniform(0.5, 2.0), 1.0);
    const Eigen::Vector3d unit_det = scales / std::cbrt(scales.prod());
    noise.rotation_whitening_a = R * unit_det.asDiagonal() * R.transpose();
    return noise;
  }
};

// Probes `cost` at `parameters`; fails with Ceres's table of every entry when a Jacobian entry
// differs from its finite difference by more than kRelativePrecision.
void expect_jacobians_match(const ceres::CostFunction& cost, const std::vector<const double*>& parameters,
                            const std::string& what) {
  const ceres::NumericDiffOptions options;
  const std::vector<const ceres::Manifold*>* euclidean = nullptr;  // every block is Euclidean
  const ceres::GradientChecker checker(&cost, euclidean, options);
  ceres::GradientChecker::ProbeResults results;
  const bool ok = checker.Probe(parameters.data(), kRelativePrecision, &results);
  EXPECT_TRUE(ok) << what << ": worst relative error " << results.maximum_relative_error << "\n"
                  << results.error_log;
}

// A cost function of one parameter block from a callable r(x) with its analytic Jacobian
// (row-major R x P, or null when not asked): for derivatives that are no Ceres cost function.
template <int R, int P>
class Callable final : public ceres::SizedCostFunction<R, P> {
 public:
  using Function = std::function<void(const double* x, double* r, double* J)>;
  explicit Callable(Function f) : f_(std::move(f)) {}
  bool Evaluate(double const* const* x, double* r, double** J) const override {
    f_(x[0], r, J && J[0] ? J[0] : nullptr);
    return true;
  }

 private:
  Function f_;
};

// ---------------------------------------------------------------------------------------------
// SO(3) right Jacobians (se3_residual.hpp): exp(v + dv) = exp(v) exp(Jr(v) dv), so
// Jr(v) = d/d(dv) log(exp(v)^T exp(v + dv)) and Jr^-1(v) = d/de (log(exp(v) exp(e)) - v), at 0.
TEST(Gradients, So3RightJacobianAndItsInverse) {
  Random random(1);
  for (int probe = 0; probe < kProbes; ++probe) {
    const Eigen::Vector3d v = random.unit() * random.uniform(0.05, 3.0);
    using RowMajor3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
    const Callable<3, 3> right([&](const double* dv, double* r, double* J) {
      Eigen::Map<Eigen::Vector3d>{r} = so3_log(so3_exp(v).transpose() * so3_exp(v + Eigen::Vector3d(dv)));
      if (J) Eigen::Map<RowMajor3>{J} = so3_right_jacobian(v);
    });
    const Callable<3, 3> inverse([&](const double* e, double* r, double* J) {
      Eigen::Map<Eigen::Vector3d>{r} = so3_log(so3_exp(v) * so3_exp(Eigen::Vector3d(e))) - v;
      if (J) Eigen::Map<RowMajor3>{J} = so3_right_jacobian_inverse(v);
    });
    const double zero[3] = {0, 0, 0};
    expect_jacobians_match(right, {zero}, "Jr, probe " + std::to_string(probe));
    expect_jacobians_match(inverse, {zero}, "Jr^-1, probe " + std::to_string(probe));
  }
}

// ---------------------------------------------------------------------------------------------
// The estimation library's cost functions.
TEST(Gradients, PaperAxisResidual) {
  Random random(2);
  for (int probe = 0; probe < kProbes; ++probe) {
    const cost_functions::AxisResidual cost(random.rotation());
    const Eigen::Vector3d la = random.unit(), lb = random.unit();
    expect_jacobians_match(cost, {la.data(), lb.data()}, "AxisResidual, probe " + std::to_string(probe));
  }
}

// An anchor of the axis parameterisation (AxisFrame) at a random joint.
cost_functions::AxisFrame random_frame(Random& random) {
  cost_functions::AxisFrame frame;
  frame.anchor(random.unit(), random.rotation(), random.vector(50.0), random.vector(50.0));
  return frame;
}

// A pose near the model's: the model pose at the parameters, moved by a few noise levels.
RigidPose observed_near(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, Random& random) {
  return {so3_exp(random.vector(0.1)) * R, t + random.vector(3.0)};
}

TEST(Gradients, RevoluteHelicalCylindricalPoseResidual) {
  Random random(3);
  using cost_functions::AxisCost;
  for (int probe = 0; probe < kProbes; ++probe) {
    const cost_functions::AxisFrame frame = random_frame(random);
    const NoiseLevel noise = random.noise();
    // Offsets p, q (radians), ca, cb (lengths) and the pitch; the pose's joint angle and slide.
    double g[cost_functions::kNumAxisGlobals];
    for (int k = 0; k < 4; ++k) g[k] = random.uniform(-0.2, 0.2);
    for (int k = 4; k < 9; ++k) g[k] = random.uniform(-5.0, 5.0);
    g[cost_functions::kPitch] = random.uniform(-3.0, 3.0);
    const double latent[2] = {random.uniform(-2.5, 2.5), random.uniform(-20.0, 20.0)};
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    AxisCost::model_pose(frame, g, latent, &R, &t);
    const AxisCost cost(observed_near(R, t, random), &frame, &noise);
    expect_jacobians_match(cost, {g, latent}, "AxisCost, probe " + std::to_string(probe));
  }
}

TEST(Gradients, PlanarPoseResidual) {
  Random random(4);
  for (int probe = 0; probe < kProbes; ++probe) {
    const cost_functions::AxisFrame frame = random_frame(random);
    const NoiseLevel noise = random.noise();
    const double p[2] = {random.uniform(-0.2, 0.2), random.uniform(-0.2, 0.2)};
    const double q[2] = {random.uniform(-0.2, 0.2), random.uniform(-0.2, 0.2)};
    const double h = random.uniform(-30.0, 30.0), theta = random.uniform(-2.5, 2.5);
    const cost_functions::AxisRotation model(frame, p, q, theta);
    const RigidPose obs = observed_near(model.R, random.vector(40.0), random);
    const cost_functions::PlanarCost cost(obs, &frame, &noise);
    expect_jacobians_match(cost, {p, q, &h, &theta}, "PlanarCost, probe " + std::to_string(probe));
  }
}

TEST(Gradients, SphericalPoseResidual) {
  Random random(5);
  for (int probe = 0; probe < kProbes; ++probe) {
    const Eigen::Matrix3d R0 = random.rotation();
    const NoiseLevel noise = random.noise();
    const Eigen::Vector3d ca = random.vector(50.0), cb = random.vector(50.0), d = random.vector(0.3);
    const Eigen::Matrix3d R = R0 * so3_exp(d);
    const cost_functions::SphericalCost cost(observed_near(R, cb - R * ca, random), &R0, &noise);
    expect_jacobians_match(cost, {ca.data(), cb.data(), d.data()}, "SphericalCost, probe " + std::to_string(probe));
  }
}

// ---------------------------------------------------------------------------------------------
// The robust ICP's residuals in the twist it steps by: p' -> exp(omega) p' + dt, at 0.
TEST(Gradients, IcpPointToPlaneAndPointToPoint) {
  Random random(8);
  for (int probe = 0; probe < kProbes; ++probe) {
    const Eigen::Vector3d p = random.vector(50.0), q = p + random.vector(2.0), n = random.unit();
    const auto moved = [&](const double* twist) {
      return Eigen::Vector3d(so3_exp(Eigen::Vector3d(twist)) * p + Eigen::Vector3d(twist + 3));
    };
    const Callable<1, 6> plane([&](const double* twist, double* r, double* J) {
      *r = n.dot(moved(twist) - q);
      if (J) Eigen::Map<Eigen::Matrix<double, 6, 1>>{J} = registration::point_to_plane_jacobian(p, n);
    });
    const Callable<3, 6> point([&](const double* twist, double* r, double* J) {
      Eigen::Map<Eigen::Vector3d>{r} = moved(twist) - q;
      if (J) Eigen::Map<Eigen::Matrix<double, 3, 6, Eigen::RowMajor>>{J} = registration::point_to_point_jacobian(p);
    });
    const double zero[6] = {0, 0, 0, 0, 0, 0};
    expect_jacobians_match(plane, {zero}, "point to plane, probe " + std::to_string(probe));
    expect_jacobians_match(point, {zero}, "point to point, probe " + std::to_string(probe));
  }
}

// ---------------------------------------------------------------------------------------------
// The joint refinement's pair residuals. Their derivatives are in the solve's unknowns, each a
// step from the round's state as the solve takes it: left updates of the two scans' poses
// (rotation vector, translation), joint values added, the axis turned about its point by
// exp(B theta), its point moved by B delta (B = across(axis)), the pitch added. A cost of the
// 21 slot values at 0 that applies such a step and evaluates the residual there has as its
// Jacobian at 0 exactly the slot derivatives the residual functions return.
namespace refinement = pipeline::refinement;

refinement::State stepped_state(const refinement::State& s, int i, int j, const double* step, bool joint) {
  using namespace refinement;
  refinement::State out = s;
  const Eigen::Map<const Eigen::Matrix<double, kSlots, 1>> x(step);
  std::vector<Eigen::Isometry3d>& poses = joint ? out.base_update : out.moving_update;
  const std::vector<Eigen::Isometry3d>& held = joint ? s.base_update : s.moving_update;
  poses[i] = updated(x.segment<6>(pose_i), held[i]);
  poses[j] = updated(x.segment<6>(pose_j), held[j]);
  if (!joint) return out;
  out.phi[i] += x[phi_i], out.d[i] += x[d_i], out.phi[j] += x[phi_j], out.d[j] += x[d_j];
  const Eigen::Matrix<double, 3, 2> B = across(s.joint.axis);
  out.joint.axis = (so3_exp(B * x.segment<2>(axis_turn)) * s.joint.axis).normalized();
  out.joint.point += B * x.segment<2>(point_shift);
  out.joint.pitch += x[pitch_change];
  return out;
}

// Scans 0 and 1 of a refinement round: poses moved from the round's by random updates, random
// joint values and a random screw joint (pitch and slides non-zero: every family's terms).
refinement::State random_state(Random& random) {
  refinement::State s;
  s.base_update = {random.pose(0.3, 5.0), random.pose(0.3, 5.0)};
  s.moving_update = {random.pose(0.3, 5.0), random.pose(0.3, 5.0)};
  s.joint.family = pipeline::ScrewFamily::helical;
  s.joint.axis = random.unit();
  s.joint.point = random.vector(50.0);
  s.joint.pitch = random.uniform(-3.0, 3.0);
  s.phi = {random.uniform(-1.5, 1.5), random.uniform(-1.5, 1.5)};
  s.d = {random.uniform(-10.0, 10.0), random.uniform(-10.0, 10.0)};
  return s;
}

// A matched pair of scan 0's point p and scan 1's point q with its unit normal n, near each
// other on a surface some 50 units across.
refinement::Match random_match(Random& random) {
  const Eigen::Vector3d p = random.vector(50.0);
  return {1, p, p + random.vector(2.0), random.unit()};
}

TEST(Gradients, JointRefinementRigidPairResidual) {
  Random random(6);
  using refinement::kSlots;
  for (int probe = 0; probe < kProbes; ++probe) {
    const refinement::State s = random_state(random);
    const refinement::Match m = random_match(random);
    const Callable<1, kSlots> cost([&](const double* step, double* r, double* J) {
      const refinement::State at = stepped_state(s, 0, 1, step, false);
      refinement::PairJacobian jacobian = refinement::PairJacobian::Zero();
      *r = rigid_pair_residual(m, at.moving_update[0], at.moving_update[1], &jacobian);
      if (J) Eigen::Map<refinement::PairJacobian>{J} = jacobian;
    });
    const std::vector<double> zero(kSlots, 0.0);
    expect_jacobians_match(cost, {zero.data()}, "rigid pair, probe " + std::to_string(probe));
  }
}

// The joint pair's residual as a cost of the slot values; `wrong_slot` >= 0 has that slot's
// derivative off by 10 times the tolerance (relative), for the check of the check below.
Callable<1, refinement::kSlots> joint_pair_cost(const refinement::State& s, const refinement::Match& m,
                                                int wrong_slot = -1) {
  return Callable<1, refinement::kSlots>([=](const double* step, double* r, double* J) {
    const refinement::State at = stepped_state(s, 0, 1, step, true);
    const std::vector<Eigen::Isometry3d> M{pipeline::screw_motion(at.joint, at.phi[0], at.d[0]),
                                           pipeline::screw_motion(at.joint, at.phi[1], at.d[1])};
    refinement::PairJacobian jacobian = refinement::PairJacobian::Zero();
    *r = joint_pair_residual(m, 0, at, M, refinement::across(at.joint.axis), &jacobian);
    if (wrong_slot >= 0) jacobian[wrong_slot] *= 1.0 + 10 * kRelativePrecision;
    if (J) Eigen::Map<refinement::PairJacobian>{J} = jacobian;
  });
}

TEST(Gradients, JointRefinementJointPairResidual) {
  Random random(7);
  for (int probe = 0; probe < kProbes; ++probe) {
    const refinement::State s = random_state(random);
    const refinement::Match m = random_match(random);
    const std::vector<double> zero(refinement::kSlots, 0.0);
    expect_jacobians_match(joint_pair_cost(s, m), {zero.data()}, "joint pair, probe " + std::to_string(probe));
  }
}

// The check itself: a derivative off by 10 times the tolerance (relative) in any one unknown
// of the joint pair must be caught, so that a pass above means agreement to 1e-6.
TEST(Gradients, CheckerCatchesAnErrorAboveItsTolerance) {
  Random random(7);
  const refinement::State s = random_state(random);
  const refinement::Match m = random_match(random);
  const std::vector<double> zero(refinement::kSlots, 0.0);
  const double* parameters[] = {zero.data()};
  const std::vector<const ceres::Manifold*>* euclidean = nullptr;
  for (int slot = 0; slot < refinement::kSlots; ++slot) {
    const auto wrong = joint_pair_cost(s, m, slot);
    const ceres::GradientChecker checker(&wrong, euclidean, ceres::NumericDiffOptions());
    EXPECT_FALSE(checker.Probe(parameters, kRelativePrecision, nullptr)) << "slot " << slot;
  }
}

}  // namespace
}  // namespace jointscan
