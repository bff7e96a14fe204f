#pragma once
// The joint refinement's residuals (joint_refinement.hpp): the state one round's solve moves,
// each matched pair's point-to-plane residual and its hand-derived derivatives in the solve's
// unknowns. Internal to the pipeline library; a header of its own so that
// tests/test_gradients.cpp checks the derivatives against finite differences.
#include <Eigen/Geometry>
#include <vector>

#include "jointscan/core/rotation.hpp"
#include "jointscan/pipeline/joint_refinement.hpp"

namespace jointscan::pipeline::refinement {

// A point of scan i matched to a point of scan j of the same part, both under the round's base
// poses (before the joint motion) and the normal of the second.
struct Match {
  int j;
  Eigen::Vector3d p, q, n;
};

// Exp(delta) T: a left update (rotation vector, translation) applied to a pose.
inline Eigen::Isometry3d updated(const Eigen::Matrix<double, 6, 1>& delta, const Eigen::Isometry3d& T) {
  return twist_to_pose(delta) * T;
}

// The values one round's solve moves: each scan's left updates U of its round poses (base;
// moving without the joint), and the joint with each scan's joint values.
struct State {
  std::vector<Eigen::Isometry3d> base_update, moving_update;
  ScrewJoint joint;
  std::vector<double> phi, d;

  // Scan i's moving pose relative to its round pose before the joint motion (with the joint:
  // its base pose; without: its moving pose).
  Eigen::Isometry3d moving(int i, bool with_joint) const {
    return with_joint ? screw_motion(joint, phi[i], d[i]) * base_update[i] : moving_update[i];
  }
};

// The derivatives of one pair's residual in a fixed layout (the slots), and where each slot
// sits among the solve's unknowns (-1: held fixed, or not one of the pair's).
enum Slot {
  pose_i = 0, pose_j = 6, phi_i = 12, d_i = 13, phi_j = 14, d_j = 15, axis_turn = 16, point_shift = 18, pitch_change = 20
};
constexpr int kSlots = 21;
using PairJacobian = Eigen::Matrix<double, kSlots, 1>;

// Two unit vectors orthogonal to the axis: the directions its updates turn it about and move
// its point along.
inline Eigen::Matrix<double, 3, 2> across(const Eigen::Vector3d& u) {
  Eigen::Matrix<double, 3, 2> B;
  B.col(0) = u.unitOrthogonal();
  B.col(1) = u.cross(B.col(0));
  return B;
}

// The residual of a pair of points of one rigid part (no joint motion between the scans),
//   r = n'.(x - y),  x = U_i p, y = U_j q, n' = U_j n,
// and its derivatives in the left updates of U_i, U_j (rotation vector, translation):
//   dr/dU_i = (x x n', n'),  dr/dU_j = -(x x n', n')  (a common motion changes nothing).
inline double rigid_pair_residual(const Match& m, const Eigen::Isometry3d& U_i, const Eigen::Isometry3d& U_j,
                                  PairJacobian* J) {
  const Eigen::Vector3d x = U_i * m.p, y = U_j * m.q, n = U_j.linear() * m.n;
  J->segment<3>(pose_i) = x.cross(n);
  J->segment<3>(pose_i + 3) = n;
  J->segment<6>(pose_j) = -J->segment<6>(pose_i);
  return n.dot(x - y);
}

// The residual of a pair of moving points under the joint, the joint motion applied after
// each scan's base pose (M_i = M(phi_i, d_i), R_i its rotation, s_i = d_i + h phi_i its slide):
//   r = m.(x' - y'),  x' = M_i U_i p,  y' = M_j U_j q,  m = R_j U_j n (= R_j n'),
// and its derivatives, with a = R_i^T m (m seen before scan i's joint motion) and
// z = M_j^-1 x' (scan i's point before scan j's joint motion):
//   dr/dU_i = (x x a, a),  dr/dU_j = (n' x z, -n'),
//   dr/dphi_i = m.(u x (x' - c)) + h m.u = -dr/dphi_j,  dr/dd_i = m.u = -dr/dd_j,
//   dr/dh = (phi_i - phi_j) m.u,
// and for the axis turned by theta about c (u <- exp(theta) u) and moved by delta (c <- c +
// delta), which is every point and normal taken by the inverse of that motion:
//   dr/dtheta = (z - c) x n' - (x - c) x a,  dr/ddelta = n' - a   (both orthogonal to u).
inline double joint_pair_residual(const Match& m, int i, const State& s, const std::vector<Eigen::Isometry3d>& M,
                                  const Eigen::Matrix<double, 3, 2>& B, PairJacobian* J) {
  const Eigen::Vector3d& u = s.joint.axis;
  const Eigen::Vector3d& c = s.joint.point;
  const Eigen::Isometry3d& U_i = s.base_update[i];
  const Eigen::Isometry3d& U_j = s.base_update[m.j];
  const Eigen::Vector3d x = U_i * m.p, y = U_j * m.q, n = U_j.linear() * m.n;
  const Eigen::Vector3d x_moved = M[i] * x, y_moved = M[m.j] * y, normal = M[m.j].linear() * n;
  const Eigen::Vector3d a = M[i].linear().transpose() * normal;
  const Eigen::Vector3d z = M[m.j].inverse() * x_moved;
  J->segment<3>(pose_i) = x.cross(a);
  J->segment<3>(pose_i + 3) = a;
  J->segment<3>(pose_j) = n.cross(z);
  J->segment<3>(pose_j + 3) = -n;
  const double along = normal.dot(u);
  (*J)[phi_i] = normal.dot(u.cross(x_moved - c)) + s.joint.pitch * along;
  (*J)[phi_j] = -(*J)[phi_i];
  (*J)[d_i] = along;
  (*J)[d_j] = -along;
  (*J)[pitch_change] = (s.phi[i] - s.phi[m.j]) * along;
  J->segment<2>(axis_turn) = B.transpose() * ((z - c).cross(n) - (x - c).cross(a));
  J->segment<2>(point_shift) = B.transpose() * (n - a);
  return normal.dot(x_moved - y_moved);
}

}  // namespace jointscan::pipeline::refinement
