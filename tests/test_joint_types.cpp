// Every joint type: ML fits and BIC selection on simulated sequences (joint_simulation.hpp),
// the parameter counts, and the real kitchen logs when present.
#include <gtest/gtest.h>

#include "jointscan/estimation/joint_simulation.hpp"
#include "jointscan/estimation/model_selection.hpp"
#include "jointscan/estimation/pose_io.hpp"
#include "test_helpers.hpp"

namespace jointscan {
namespace {

TEST(JointTypes, ParameterCountsFollowTheNesting) {
  const int n = 40;
  for (JointType outer : kAllJointTypes)
    for (JointType inner : kAllJointTypes)
      if (outer != inner && joint_type_contains(outer, inner)) {
        EXPECT_GT(joint_parameter_count(outer, n), joint_parameter_count(inner, n))
            << joint_type_name(outer) << " > " << joint_type_name(inner);
      }
  JointType t;
  EXPECT_TRUE(parse_joint_type("helical", &t));
  EXPECT_EQ(t, JointType::helical);
  EXPECT_FALSE(parse_joint_type("hinge", &t));
}

TEST(JointTypes, SelectionFindsEverySimulatedType) {
  for (JointType type : kAllJointTypes) {
    int correct = 0;
    const int trials = 4;
    for (int k = 0; k < trials; ++k) {
      std::mt19937_64 rng(1000 * static_cast<int>(type) + k);
      JointSimulation s;
      s.type = type;
      s.samples = 40;
      s.range_deg = 40;
      const SimulatedJoint sim = simulate_joint(s, rng);
      const JointSelection sel = select_joint_type(sim.poses);
      correct += sel.best().type == type;
      ASSERT_EQ(sel.candidates.size(), kAllJointTypes.size());
    }
    EXPECT_EQ(correct, trials) << joint_type_name(type);
  }
}

TEST(JointTypes, FittedParametersMatchTheTruth) {
  std::mt19937_64 rng(5);
  for (JointType type : {JointType::prismatic, JointType::helical, JointType::planar, JointType::spherical}) {
    JointSimulation s;
    s.type = type;
    s.samples = 60;
    s.range_deg = 60;
    const SimulatedJoint sim = simulate_joint(s, rng);
    const JointFit f = fit_joint(type, sim.poses);
    if (type == JointType::spherical) {
      EXPECT_LT((f.center_a - sim.frame.center_a).norm(), 5.0);
      EXPECT_LT((f.center_b - sim.frame.center_b).norm(), 5.0);
    } else {
      // Direction (prismatic), axis (helical), normal (planar): the joint frame's z axis.
      EXPECT_LT(line_angle_deg(f.axis_a, sim.frame.axis_a), 2.0) << joint_type_name(type);
      EXPECT_LT(line_angle_deg(f.axis_b, sim.frame.axis_b), 2.0) << joint_type_name(type);
    }
    if (type == JointType::helical) {
      EXPECT_NEAR(std::abs(f.pitch), s.travel / (s.range_deg * M_PI / 180), 2.0);
    }
  }
}

// A prismatic joint's error bars (the least-squares line through the translations, closed form):
// over 300 simulated drawers (40 poses over a 50 mm travel, 1 mm and 1 deg of noise) the mean
// reported 1-sigma of the direction in B's frame is the RMS of its error within 25%, and the
// error lies within it in 55-80% of the trials (63% for an isotropic 2-D Gaussian error).
// Measured: 0.905 deg reported, 0.904 deg RMS, within it in 185 of 300. It was 0 before: the
// closed-form fit reported none.
TEST(JointTypes, PrismaticErrorBarsMatchTheScatter) {
  std::mt19937_64 rng(11);
  const int trials = 300;
  double err2 = 0, sigma_sum = 0;
  int covered = 0;
  for (int k = 0; k < trials; ++k) {
    JointSimulation s;
    s.type = JointType::prismatic;
    s.samples = 40;
    const SimulatedJoint sim = simulate_joint(s, rng);
    const JointFit f = fit_joint(JointType::prismatic, sim.poses);
    const double err = line_angle_deg(f.axis_b, sim.frame.axis_b);
    err2 += err * err, sigma_sum += f.uncertainty.axis_b_deg, covered += err <= f.uncertainty.axis_b_deg;
  }
  const double rms = std::sqrt(err2 / trials), mean_sigma = sigma_sum / trials;
  EXPECT_GT(mean_sigma, 0.8 * rms);
  EXPECT_LT(mean_sigma, 1.25 * rms);
  EXPECT_GE(covered, 0.55 * trials) << covered << " of " << trials << "; rms " << rms << " sigma " << mean_sigma;
  EXPECT_LE(covered, 0.80 * trials) << covered << " of " << trials << "; rms " << rms << " sigma " << mean_sigma;
}

// A drawer that tilts as it is pulled out: a revolute motion turning by 1.5 degrees about an
// axis up to 20 m from A's origin moves it by up to 0.5 m on an arc that leaves a straight line
// by 0.3% of its length. The rotation is far above the noise, so BIC prefers a rotating type, but a
// prismatic joint explains the motion to a negligible misfit (model_selection.hpp) and wins;
// the same joint turning by 30 degrees stays revolute.
TEST(JointTypes, NegligibleRotationIsPrismaticNotRevolute) {
  for (const double range_deg : {1.5, 30.0}) {
    std::mt19937_64 rng(7);
    JointSimulation s;
    s.type = JointType::revolute;
    s.samples = 100;
    s.range_deg = range_deg;
    s.center_offset = 20000;  // mm
    s.gaussian = NoiseLevel{0.1 * M_PI / 180, 0.5};
    const SimulatedJoint sim = simulate_joint(s, rng);
    const JointSelection sel = select_joint_type(sim.poses);
    const int prismatic = 1;
    ASSERT_EQ(sel.candidates[prismatic].type, JointType::prismatic);
    if (range_deg < 5) {
      EXPECT_NE(sel.candidates[sel.bic_winner].type, JointType::prismatic);
      EXPECT_LE(sel.relative_misfit[prismatic], kNegligibleMisfit);
      EXPECT_EQ(sel.best().type, JointType::prismatic);
    } else {
      EXPECT_GT(sel.relative_misfit[prismatic], kNegligibleMisfit);
      EXPECT_EQ(sel.best().type, JointType::revolute);
    }
  }
}

// A rotation about A's own origin leaves the origin (nearly) in place: the motion's size L is
// at the noise level, and the negligible-misfit rule must still see the rotation a rigid joint
// leaves unexplained (its misfit counts rotation at the lever L, relative to L).
TEST(JointTypes, RotationAboutTheOriginStaysRevolute) {
  std::mt19937_64 rng(3);
  JointSimulation s;
  s.type = JointType::revolute;
  s.samples = 30;
  s.center_offset = 0;
  s.gaussian = NoiseLevel{1e-7, 1e-7};
  const JointSelection sel = select_joint_type(simulate_joint(s, rng).poses);
  EXPECT_EQ(sel.best().type, JointType::revolute);
}

}  // namespace
}  // namespace jointscan
