// Joint-constrained refinement of part poses against the simulator's ground truth: simulated
// scans of the cabinet (a flat door on a box: each part alone slides along its faces), true
// part labels, part poses and joint perturbed, refined back.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <random>
#include <tuple>

#include "articulated_placement.hpp"
#include "jointscan/core/rotation.hpp"
#include "jointscan/estimation/se3_residual.hpp"
#include "jointscan/pipeline/joint_refinement.hpp"
#include "jointscan/registration/local_geometry.hpp"
#include "jointscan/simulation/articulated_object.hpp"
#include "jointscan/simulation/scan_session.hpp"

namespace {

using namespace jointscan;
using namespace jointscan::pipeline;

Eigen::Isometry3d iso(const RigidPose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = p.R;
  T.translation() = p.t;
  return T;
}

double rotation_deg(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) {
  return rotation_angle(A.linear().transpose() * B.linear()) * 180.0 / M_PI;
}

// How far B moves the points of `part` (scan frame) from where A puts them: the largest.
double displacement(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B, const PointCloud& part) {
  double worst = 0;
  for (const auto& p : part.points) worst = std::max(worst, (A * p - B * p).norm());
  return worst;
}

// A random rotation by `deg` about a random axis through `c`, then a shift of length `shift`.
Eigen::Isometry3d perturbation(double deg, double shift, const Eigen::Vector3d& c, std::mt19937& rng) {
  std::normal_distribution<double> g;
  const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  const Eigen::Vector3d dir = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotation_about(axis, deg * M_PI / 180.0);
  T.translation() = c - T.linear() * c + shift * dir;
  return T;
}

// Simulated scans of an object at joint values in its native units (repositioned between
// scans), each scan's true part points (every other one, with normals) and true part poses;
// the part poses perturbed by `deg` and `shift_fraction` of the object's size (the reference
// keeps its gauge).
struct Session {
  sim::ScanSession session;
  std::vector<double> joint_values;
  std::vector<PartSamples> parts;
  std::vector<Eigen::Isometry3d> true_base, true_moving, start_base, start_moving;
  double spacing = 0, noise = 0, size = 0;
};

Session make_session(const sim::ArticulatedObject& object, const std::vector<double>& joint_values,
                     double perturb_deg, double shift_fraction) {
  Session s;
  sim::ScanPlan plan;
  plan.joint_values = joint_values;
  s.joint_values = plan.joint_values;
  plan.reposition = true;
  plan.reposition_yaw_deg = 10.0;
  plan.seed = 3;
  sim::PinholeCamera camera;
  camera.width = 200;
  camera.height = 150;
  const sim::SensorSetup setup = sim::default_sensor_setup(object, plan, camera);
  s.session = sim::simulate_session(object, setup, plan, true, true);
  const int n = static_cast<int>(s.session.scans.size());
  s.parts.resize(n);
  Eigen::AlignedBox3d box;
  for (int i = 0; i < n; ++i) {
    const auto& scan = s.session.scans[i];
    const auto geometry = registration::estimate_local_geometry(scan.cloud.points);
    s.spacing = std::max(s.spacing, registration::estimate_point_spacing(scan.cloud.points));
    s.noise = std::max(s.noise, geometry.noise_sigma);
    for (std::size_t k = 0; k < scan.cloud.size(); ++k) {
      if (i == 0) box.extend(scan.cloud.points[k]);
      const int label = scan.cloud.labels[k];
      if ((label != 0 && label != 1) || k % 2) continue;  // every other point, as the pipeline subsamples
      PointCloud& part = label == 0 ? s.parts[i].base : s.parts[i].moving;
      part.points.push_back(scan.cloud.points[k]);
      part.normals.push_back(geometry.normals[k]);
    }
    s.true_base.push_back(iso(s.session.scans[0].pose_base) * iso(scan.pose_base).inverse());
    s.true_moving.push_back(iso(s.session.scans[0].pose_moving) * iso(scan.pose_moving).inverse());
  }
  s.size = box.diagonal().norm();
  std::mt19937 rng(11);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d c = s.true_base[i] * s.parts[i].base.points[s.parts[i].base.size() / 2];
    s.start_base.push_back(i == 0 ? s.true_base[i]
                                  : perturbation(perturb_deg, shift_fraction * s.size, c, rng) * s.true_base[i]);
    s.start_moving.push_back(i == 0 ? s.true_moving[i]
                                    : perturbation(perturb_deg, shift_fraction * s.size, c, rng) * s.true_moving[i]);
  }
  return s;
}

std::vector<double> radians(std::vector<double> deg) {
  for (double& d : deg) d *= M_PI / 180.0;
  return deg;
}

JointRefinementOptions options_for(const Session& s) {
  JointRefinementOptions options;
  options.match_distance = 2.0 * s.spacing + 4.0 * s.noise;  // as the pipeline's
  options.residual_scale = std::max(4.0 * s.noise, 0.5 * s.spacing);
  options.threads = 2;
  return options;
}

// Tracking errors of 1 deg and 2% of the object's size, the hinge 2 deg and 3% off: the door
// alone slides in its plane, the box alone along its edges; under the joint neither can.
TEST(JointRefinement, CabinetPosesAndHingeRecoveredFromPerturbedTracking) {
  const Session s = make_session(sim::builtin_object("cabinet"), radians({0.0, 20.0, 40.0, 60.0, 80.0}), 1.0, 0.02);
  const int n = static_cast<int>(s.parts.size());
  const auto& session = s.session;
  const double size = s.size;
  ScrewJoint start;
  start.family = ScrewFamily::revolute;
  start.axis = Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()) * session.axis_dir_ref;
  start.point = session.axis_point_ref + 0.03 * size * session.axis_dir_ref.unitOrthogonal();

  const JointRefinement refined = refine_with_joint(s.parts, 0, s.start_base, s.start_moving, start, options_for(s));

  ASSERT_EQ(refined.T_ref_from_base.size(), static_cast<std::size_t>(n));
  EXPECT_LT(line_angle_deg(refined.joint.axis, session.axis_dir_ref), 0.3);
  EXPECT_LT(distance_to_line(refined.joint.point, session.axis_point_ref, session.axis_dir_ref), 0.003 * size);
  for (int i = 1; i < n; ++i) {
    EXPECT_LT(rotation_deg(refined.T_ref_from_base[i], s.true_base[i]), 0.3) << "scan " << i;
    EXPECT_LT(rotation_deg(refined.T_ref_from_moving[i], s.true_moving[i]), 0.3) << "scan " << i;
    EXPECT_LT(displacement(refined.T_ref_from_base[i], s.true_base[i], s.parts[i].base), 0.004 * size) << "scan " << i;
    EXPECT_LT(displacement(refined.T_ref_from_moving[i], s.true_moving[i], s.parts[i].moving), 0.004 * size)
        << "scan " << i;
    // The joint value is the true door angle relative to the reference, up to the axis sign.
    EXPECT_NEAR(std::abs(refined.angles_rad[i]), s.joint_values[i], 0.3 * M_PI / 180.0) << "scan " << i;
  }
}

// The cabinet's door made a drawer front, sliding out of the box along its normal: under a
// prismatic joint the same tracking errors and an axis 2 deg off come back, and every scan's
// slide is the true one. (The axis's tilt shifts the front across the slide, in its plane,
// which its outline alone fixes: 0.6 deg is 2 mm over the 0.2 m slide, about the range noise.)
TEST(JointRefinement, DrawerPosesAndSlideRecoveredUnderAPrismaticJoint) {
  sim::ArticulatedObject drawer = sim::builtin_object("cabinet");
  drawer.joint.type = sim::JointType::prismatic;
  drawer.joint.axis = -Eigen::Vector3d::UnitY();
  drawer.joint.max_value = 0.3;
  const Session s = make_session(drawer, {0.0, 0.05, 0.1, 0.15, 0.2}, 1.0, 0.02);
  ScrewJoint start;
  start.family = ScrewFamily::prismatic;
  start.axis = Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()) * s.session.axis_dir_ref;

  const JointRefinement refined = refine_with_joint(s.parts, 0, s.start_base, s.start_moving, start, options_for(s));

  EXPECT_LT(line_angle_deg(refined.joint.axis, s.session.axis_dir_ref), 0.6);
  for (std::size_t i = 1; i < s.parts.size(); ++i) {
    EXPECT_LT(rotation_deg(refined.T_ref_from_base[i], s.true_base[i]), 0.3) << "scan " << i;
    EXPECT_LT(rotation_deg(refined.T_ref_from_moving[i], s.true_moving[i]), 0.3) << "scan " << i;
    EXPECT_LT(displacement(refined.T_ref_from_base[i], s.true_base[i], s.parts[i].base), 0.004 * s.size)
        << "scan " << i;
    EXPECT_LT(displacement(refined.T_ref_from_moving[i], s.true_moving[i], s.parts[i].moving), 0.004 * s.size)
        << "scan " << i;
    EXPECT_DOUBLE_EQ(refined.angles_rad[i], 0.0) << "scan " << i;
    // The slide is the true one relative to the reference, up to the axis sign.
    EXPECT_NEAR(std::abs(refined.displacements[i]), s.joint_values[i], 0.002 * s.size) << "scan " << i;
  }
}

// Without the joint each part is refined on its own, every scan against all the others: the
// pliers' plates come back from 0.5 deg and 1% of the size (1.8 mm) to within 0.3% everywhere
// on them, the reference's poses staying put. (A plate's turn about its normal is fixed by its
// outline alone: on these small scans it comes back only part of the way, how far depending on
// the solver's path, so its rotation is only held below the start's 0.5 deg.)
TEST(JointRefinement, PartsTogetherRecoverThePliersPlatePoses) {
  const Session s = make_session(sim::builtin_object("pliers"), radians({0.0, 10.0, 20.0, 30.0}), 0.5, 0.01);
  std::vector<Eigen::Isometry3d> base = s.start_base, moving = s.start_moving;
  const int rounds = refine_parts_together(s.parts, 0, options_for(s), &base, &moving);
  EXPECT_GT(rounds, 0);
  EXPECT_TRUE(base[0].isApprox(s.true_base[0], 1e-12));
  EXPECT_TRUE(moving[0].isApprox(s.true_moving[0], 1e-12));
  for (std::size_t i = 1; i < s.parts.size(); ++i) {
    for (const auto& [refined, truth, start, part] :
         {std::tuple{base[i], s.true_base[i], s.start_base[i], &s.parts[i].base},
          std::tuple{moving[i], s.true_moving[i], s.start_moving[i], &s.parts[i].moving}}) {
      EXPECT_LT(displacement(refined, truth, *part), 0.003 * s.size) << "scan " << i;
      EXPECT_LT(displacement(refined, truth, *part), displacement(start, truth, *part) / 3) << "scan " << i;
      EXPECT_LT(rotation_deg(refined, truth), rotation_deg(start, truth)) << "scan " << i;
    }
  }
}

// The pipeline's scans (all points, normals, spacing) and true part labels of a session.
void pipeline_scans(const Session& s, std::vector<Scan>* scans, segmentation::ScanLabels* labels) {
  for (const auto& scan : s.session.scans) {
    Scan out;
    out.cloud.points = scan.cloud.points;
    const auto geometry = registration::estimate_local_geometry(scan.cloud.points);
    out.cloud.normals = geometry.normals;
    out.spacing = registration::estimate_point_spacing(scan.cloud.points);
    out.noise = geometry.noise_sigma;
    scans->push_back(out);
    std::vector<std::int32_t> l;
    for (int label : scan.cloud.labels) l.push_back(label == 0 || label == 1 ? label : segmentation::kUnassigned);
    labels->push_back(l);
  }
}

// A scan whose moving part the tracking lost keeps the pose it started from (its base's: the
// door where the reference has it, 63.5 deg off). Placed under the true hinge it is found where
// it fits over the others' range of joint values, to within the score's plateau (points count
// as fitting within a match distance, 1.5 deg at the door's far edge; the refinement under the
// joint takes it from there); the search about its own value (10 deg either way) cannot reach it.
TEST(ArticulatedPlacement, LostMovingPartIsFoundOverTheJointRange) {
  const Session s = make_session(sim::builtin_object("cabinet"), radians({0.0, 20.0, 40.0, 63.5, 80.0}), 0.0, 0.0);
  std::vector<Scan> scans;
  segmentation::ScanLabels labels;
  pipeline_scans(s, &scans, &labels);
  const ScrewJoint hinge{ScrewFamily::revolute, s.session.axis_dir_ref, s.session.axis_point_ref, 0.0};
  const int lost = 3;
  const double match_distance = options_for(s).match_distance;
  for (const bool flagged : {true, false}) {
    std::vector<Eigen::Isometry3d> base = s.true_base, moving = s.true_moving;
    moving[lost] = base[lost];
    std::vector<char> lost_flags(scans.size(), 0);
    lost_flags[lost] = flagged;
    place_under_joint(scans, labels, 0, hinge, std::vector<char>(scans.size(), 0), lost_flags, match_distance, 2, 3,
                      &base, &moving);
    const double moving_error_deg = rotation_deg(moving[lost], s.true_moving[lost]);
    if (flagged) {
      EXPECT_LT(moving_error_deg, 2.0);
      EXPECT_LT(displacement(moving[lost], s.true_moving[lost], s.parts[lost].moving), 0.02 * s.size);  // 2 deg at 0.6 m
      for (int i = 0; i < static_cast<int>(scans.size()); ++i)
        EXPECT_LT(rotation_deg(base[i], s.true_base[i]), 0.5) << "scan " << i;
    } else {
      EXPECT_GT(moving_error_deg, 40.0);
    }
  }
}

}  // namespace

// relative_pose_covariance against sampling: both poses perturbed as T <- Exp(xi) T with their
// covariances, the relative pose's error in se3_residual.hpp's convention scatters as predicted.
TEST(PoseUncertainty, RelativePoseCovarianceMatchesSampledScatter) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  const Eigen::Isometry3d T_b = perturbation(20.0, 0.5, Eigen::Vector3d(0.3, -0.2, 1.0), rng);
  const Eigen::Isometry3d T_m = perturbation(50.0, 0.8, Eigen::Vector3d(-0.4, 0.1, 2.0), rng);
  auto random_covariance = [&](double scale) {
    Eigen::Matrix<double, 6, 6> A;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) A(r, c) = scale * g(rng);
    return PoseCovariance(A * A.transpose() + scale * scale * PoseCovariance::Identity());
  };
  const PoseCovariance C_b = random_covariance(1e-3), C_m = random_covariance(2e-3);
  const PoseCovariance predicted = relative_pose_covariance(T_b, T_m, C_b, C_m);
  const Eigen::Matrix<double, 6, 6> L_b = C_b.llt().matrixL(), L_m = C_m.llt().matrixL();
  auto exp_left = [](const Eigen::Matrix<double, 6, 1>& xi, const Eigen::Isometry3d& T) {
    Eigen::Isometry3d U = Eigen::Isometry3d::Identity();
    U.linear() = so3_exp(xi.head<3>());
    U.translation() = xi.tail<3>();
    return U * T;
  };
  const Eigen::Isometry3d P = T_b * T_m.inverse();
  PoseCovariance sampled = PoseCovariance::Zero();
  const int draws = 20000;
  for (int k = 0; k < draws; ++k) {
    Eigen::Matrix<double, 6, 1> z_b, z_m;
    for (int a = 0; a < 6; ++a) z_b[a] = g(rng), z_m[a] = g(rng);
    const Eigen::Isometry3d P_k = exp_left(L_b * z_b, T_b) * exp_left(L_m * z_m, T_m).inverse();
    Eigen::Matrix<double, 6, 1> e;
    e << so3_log(P_k.linear() * P.linear().transpose()), P_k.translation() - P.translation();
    sampled += e * e.transpose() / draws;
  }
  // Sampling error of a covariance entry: about sqrt(2 / draws) = 1% of the diagonal scale.
  for (int a = 0; a < 6; ++a)
    for (int c = 0; c < 6; ++c)
      EXPECT_NEAR(sampled(a, c), predicted(a, c), 0.05 * std::sqrt(predicted(a, a) * predicted(c, c)))
          << a << "," << c;
}
