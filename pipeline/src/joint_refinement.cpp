#include "jointscan/pipeline/joint_refinement.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include "jointscan/core/parallel.hpp"
#include "jointscan/core/robust_kernel.hpp"
#include "jointscan/core/rotation.hpp"
#include "joint_refinement_residuals.hpp"

namespace jointscan::pipeline {

namespace {

using namespace refinement;  // the state, the pair residuals and their derivatives

// Which joint variables a family frees: the turn phi (all but prismatic), the slide d
// (cylindrical, prismatic; helical slides by h phi).
bool turns(ScrewFamily f) { return f != ScrewFamily::prismatic; }
bool slides(ScrewFamily f) { return f == ScrewFamily::cylindrical || f == ScrewFamily::prismatic; }

// Every scan's points of one part under their poses, hashed into cubes of the match distance,
// so that a point's nearest neighbour of another scan within that distance is in one of the
// 27 cubes about it. The points are stored cube by cube, each cube's points contiguous.
//
// Kept instead of core's k-d tree for identical results: a k-d tree a scan (nearest within the
// match distance in every other scan, then the nearest of those) was measured on `jointscan
// process testdata/pliers --threads 1`: building and matching 2.0-2.1 s instead of 2.8-3.3 s
// over the rounds and the uncertainties, but the tree's float distances flip near-equal
// matches, and the run ended 0.18 deg away on the axis (its 1-sigma: 0.17 deg; the point
// 0.03 across the axis, its 1-sigma 1.26; one more base point).
class PartGrid {
 public:
  PartGrid(const std::vector<const PointCloud*>& clouds, const std::vector<Eigen::Isometry3d>& T_model_from_scan,
           double cell)
      : cell_(cell) {
    std::vector<std::pair<std::int64_t, Point>> keyed;
    for (std::size_t j = 0; j < clouds.size(); ++j)
      for (std::size_t k = 0; k < clouds[j]->size(); ++k) {
        const Eigen::Vector3d x = T_model_from_scan[j] * clouds[j]->points[k];
        keyed.push_back({key(cube(x)), {x, static_cast<int>(j), static_cast<int>(k)}});
      }
    std::sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    points_.reserve(keyed.size());
    for (std::size_t m = 0; m < keyed.size(); ++m) {
      if (m == 0 || keyed[m].first != keyed[m - 1].first) cells_[keyed[m].first] = {static_cast<int>(m), 0};
      ++cells_[keyed[m].first].second;
      points_.push_back(keyed[m].second);
    }
  }

  struct Point {
    Eigen::Vector3d x;
    int scan, index;
  };

  // f(point, squared distance) for every point within the cell size of x.
  template <class F>
  void for_each_near(const Eigen::Vector3d& x, F f) const {
    const Eigen::Array3i c = cube(x);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(key(c + Eigen::Array3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          const auto [first, count] = it->second;
          for (const Point* q = &points_[first]; q != &points_[first] + count; ++q) {
            const double d2 = (q->x - x).squaredNorm();
            if (d2 <= cell_ * cell_) f(*q, d2);
          }
        }
  }

  // The nearest point within the cell size that is not scan `i`'s: (scan, point) or (-1, -1).
  std::pair<int, int> nearest_other(const Eigen::Vector3d& x, int i) const {
    double best = cell_ * cell_;
    const Point* found = nullptr;
    for_each_near(x, [&](const Point& q, double d2) {
      if (q.scan != i && d2 <= best) best = d2, found = &q;
    });
    return found ? std::pair{found->scan, found->index} : std::pair{-1, -1};
  }

 private:
  Eigen::Array3i cube(const Eigen::Vector3d& x) const { return (x / cell_).array().floor().cast<int>(); }
  static std::int64_t key(const Eigen::Array3i& c) {
    return (static_cast<std::int64_t>(c.x() & 0x1fffff) << 42) | (static_cast<std::int64_t>(c.y() & 0x1fffff) << 21) |
           static_cast<std::int64_t>(c.z() & 0x1fffff);
  }
  double cell_;
  std::vector<Point> points_;
  std::unordered_map<std::int64_t, std::pair<int, int>> cells_;  // first point, count
};

// Scan i's points of a part matched to the nearest point of that part in the other scans
// (all under T_model_from_scan: the joint motion included for the moving part), returned
// under T_base_from_scan.
std::vector<Match> matches(const std::vector<const PointCloud*>& clouds, int i, const PartGrid& grid,
                           const std::vector<Eigen::Isometry3d>& T_model_from_scan,
                           const std::vector<Eigen::Isometry3d>& T_base_from_scan) {
  std::vector<Match> out;
  for (std::size_t k = 0; k < clouds[i]->size(); ++k) {
    const auto [j, m] = grid.nearest_other(T_model_from_scan[i] * clouds[i]->points[k], i);
    if (j < 0) continue;
    out.push_back({j, T_base_from_scan[i] * clouds[i]->points[k], T_base_from_scan[j] * clouds[j]->points[m],
                   T_base_from_scan[j].linear() * clouds[j]->normals[m]});
  }
  return out;
}

// RMS distance of the points from their centroid (to express pose changes as displacements).
double rms_radius(const std::vector<PartSamples>& parts) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  std::size_t count = 0;
  for (const auto& p : parts)
    for (const PointCloud* cloud : {&p.base, &p.moving})
      for (const auto& x : cloud->points) c += x, ++count;
  if (count == 0) return 0.0;
  c /= static_cast<double>(count);
  double sum = 0;
  for (const auto& p : parts)
    for (const PointCloud* cloud : {&p.base, &p.moving})
      for (const auto& x : cloud->points) sum += (x - c).squaredNorm();
  return std::sqrt(sum / count);
}

// How far the change from one state to another moves the parts: the largest over the scans
// and parts of a pose change's turn at the points' RMS radius plus its shift.
double displacement(const State& from, const State& to, bool joint, double radius) {
  auto moved = [radius](const Eigen::Isometry3d& change) {
    return rotation_angle(change.linear()) * radius + change.translation().norm();
  };
  double out = 0;
  for (int i = 0; i < static_cast<int>(from.base_update.size()); ++i)
    out = std::max({out, moved(to.base_update[i] * from.base_update[i].inverse()),
                    moved(to.moving(i, joint) * from.moving(i, joint).inverse())});
  return out;
}

// The unknowns of a round's solve, numbered: per scan the first of its 6 pose update values
// (base; moving without the joint) and its joint values; the first of the 2 values turning
// the axis (about the tangent basis, through the axis point) and moving the axis point across
// the axis (its position along the axis is no unknown: it changes no motion); the pitch.
struct Unknowns {
  std::vector<int> base, moving, phi, d;
  int axis = -1, point = -1, pitch = -1;
  int count = 0;
  bool joint;

  Unknowns(int n, int reference, const ScrewJoint* joint)
      : base(n, -1), moving(n, -1), phi(n, -1), d(n, -1), joint(joint != nullptr) {
    auto next = [this](int size) { return (count += size) - size; };
    for (int i = 0; i < n; ++i) {
      if (i == reference) continue;  // the gauge: the reference's poses, or base pose and joint value
      base[i] = next(6);
      if (!joint) moving[i] = next(6);
      if (joint && turns(joint->family)) phi[i] = next(1);
      if (joint && slides(joint->family)) d[i] = next(1);
    }
    if (!joint) return;
    axis = next(2);
    if (turns(joint->family)) point = next(2);
    if (joint->family == ScrewFamily::helical) pitch = next(1);
  }

  // The unknown of each slot for a pair of scans i, j of the base or the moving part.
  std::array<int, kSlots> slots(int i, int j, bool moving_part) const {
    std::array<int, kSlots> s;
    s.fill(-1);
    const std::vector<int>& pose = moving_part && !joint ? moving : base;
    for (int k = 0; k < 6; ++k) {
      if (pose[i] >= 0) s[pose_i + k] = pose[i] + k;
      if (pose[j] >= 0) s[pose_j + k] = pose[j] + k;
    }
    if (!moving_part || !joint) return s;
    s[phi_i] = phi[i], s[d_i] = d[i], s[phi_j] = phi[j], s[d_j] = d[j], s[pitch_change] = pitch;
    for (int k = 0; k < 2; ++k) {
      if (axis >= 0) s[axis_turn + k] = axis + k;
      if (point >= 0) s[point_shift + k] = point + k;
    }
    return s;
  }
};

// The robust cost (1/2) sum rho(r) of a state (the Cauchy kernel of core/robust_kernel.hpp at
// the residual scale a), its gradient g and the Gauss-Newton matrix H of its iteratively
// reweighted least squares: the weights w = 1 / (1 + r^2 / a^2),
//   g = sum w r J,  H = sum w J J^T.
struct NormalEquations {
  double cost = 0;
  Eigen::VectorXd g;
  Eigen::MatrixXd H;
};

NormalEquations normal_equations(const std::vector<std::vector<Match>>& base_matches,
                                 const std::vector<std::vector<Match>>& moving_matches, const Unknowns& unknowns,
                                 const State& s, bool joint, double residual_scale, int threads) {
  const int n = static_cast<int>(base_matches.size());
  const CauchyKernel cauchy(residual_scale);
  std::vector<Eigen::Isometry3d> M;
  if (joint)
    for (int i = 0; i < n; ++i) M.push_back(screw_motion(s.joint, s.phi[i], s.d[i]));
  const Eigen::Matrix<double, 3, 2> B = across(s.joint.axis);
  // Summed per scan pair and part in the slot layout, then spread to the unknowns in scan
  // order (the same sums whatever the thread count).
  struct PairSums {
    Eigen::Matrix<double, kSlots, kSlots> H = Eigen::Matrix<double, kSlots, kSlots>::Zero();
    PairJacobian g = PairJacobian::Zero();
  };
  std::vector<std::vector<PairSums>> sums(n, std::vector<PairSums>(2 * n));  // [i][2 j + moving]
  std::vector<double> cost(n, 0.0);
  parallel_for(n, threads, [&](int i) {
    PairJacobian J = PairJacobian::Zero();
    for (const bool moving_part : {false, true})
      for (const Match& m : moving_part ? moving_matches[i] : base_matches[i]) {
        const double r = !moving_part ? rigid_pair_residual(m, s.base_update[i], s.base_update[m.j], &J)
                         : joint      ? joint_pair_residual(m, i, s, M, B, &J)
                                      : rigid_pair_residual(m, s.moving_update[i], s.moving_update[m.j], &J);
        const double w = cauchy.weight(r * r);
        cost[i] += 0.5 * cauchy.loss(r * r);
        PairSums& sum = sums[i][2 * m.j + moving_part];
        if (joint && moving_part) {
          sum.g += w * r * J;
          sum.H.noalias() += (w * J) * J.transpose();
        } else {  // a rigid pair has the two pose slots only
          sum.g.head<12>() += w * r * J.head<12>();
          sum.H.topLeftCorner<12, 12>().noalias() += (w * J.head<12>()) * J.head<12>().transpose();
        }
      }
  });
  NormalEquations out;
  out.g = Eigen::VectorXd::Zero(unknowns.count);
  out.H = Eigen::MatrixXd::Zero(unknowns.count, unknowns.count);
  for (int i = 0; i < n; ++i) {
    out.cost += cost[i];
    for (int j = 0; j < n; ++j)
      for (const bool moving_part : {false, true}) {
        const PairSums& sum = sums[i][2 * j + moving_part];
        const std::array<int, kSlots> slot = unknowns.slots(i, j, moving_part);
        for (int a = 0; a < kSlots; ++a) {
          if (slot[a] < 0) continue;
          out.g[slot[a]] += sum.g[a];
          for (int c = 0; c < kSlots; ++c)
            if (slot[c] >= 0) out.H(slot[a], slot[c]) += sum.H(a, c);
        }
      }
  }
  return out;
}

// The state moved by a step of the unknowns.
State stepped(const State& s, const Unknowns& unknowns, const Eigen::VectorXd& step) {
  State out = s;
  for (std::size_t i = 0; i < s.base_update.size(); ++i) {
    if (unknowns.base[i] >= 0) out.base_update[i] = updated(step.segment<6>(unknowns.base[i]), s.base_update[i]);
    if (unknowns.moving[i] >= 0)
      out.moving_update[i] = updated(step.segment<6>(unknowns.moving[i]), s.moving_update[i]);
    if (unknowns.phi[i] >= 0) out.phi[i] += step[unknowns.phi[i]];
    if (unknowns.d[i] >= 0) out.d[i] += step[unknowns.d[i]];
  }
  const Eigen::Matrix<double, 3, 2> B = across(s.joint.axis);
  if (unknowns.axis >= 0)
    out.joint.axis = (so3_exp(B * step.segment<2>(unknowns.axis)) * s.joint.axis).normalized();
  if (unknowns.point >= 0) out.joint.point += B * step.segment<2>(unknowns.point);
  if (unknowns.pitch >= 0) out.joint.pitch += step[unknowns.pitch];
  return out;
}

// Levenberg-Marquardt on the reweighted normal equations of the round's matches: a step
// solves (H + lambda diag H) step = -g, and is taken when it lowers the robust cost (lambda
// then shrinks, else it grows and the step is retried). Stops when a step lowers the cost by
// less than kCostTolerance of it, or after kMaxIterations steps. (The cost tolerance leaves
// the directions the surfaces hardly fix, a plate's slide in its plane, short of convergence
// in each round; solved to convergence there, the poses free of the joint drift farther from
// where the joint put them, and the joint estimated from them scatters more.)
void minimise(const std::vector<std::vector<Match>>& base_matches,
              const std::vector<std::vector<Match>>& moving_matches, const Unknowns& unknowns, bool joint,
              const JointRefinementOptions& options, State* s) {
  constexpr int kMaxIterations = 20;
  constexpr double kCostTolerance = 1e-6;
  auto evaluate = [&](const State& state) {
    return normal_equations(base_matches, moving_matches, unknowns, state, joint, options.residual_scale,
                            options.threads);
  };
  NormalEquations at = evaluate(*s);
  // Unknowns no residual depends on (a scan without matches) get a floor under their
  // damping, so that their step is zero rather than undetermined.
  const double floor = 1e-12 * std::max(1.0, at.H.diagonal().maxCoeff());
  double lambda = 1e-4;
  for (int iteration = 0; iteration < kMaxIterations && lambda < 1e12; ++iteration) {
    Eigen::MatrixXd damped = at.H;
    damped.diagonal() += lambda * at.H.diagonal().cwiseMax(floor);
    State trial = stepped(*s, unknowns, damped.ldlt().solve(-at.g));
    NormalEquations after = evaluate(trial);
    if (!(after.cost < at.cost)) {
      lambda *= 10;
      continue;
    }
    const bool converged = at.cost - after.cost < kCostTolerance * at.cost;
    *s = std::move(trial);
    at = std::move(after);
    lambda = std::max(lambda / 10, 1e-12);
    if (converged) return;
  }
}

// The rounds of the header, with the joint (`joint` set: phi, d its values) or without it
// (each part's poses free). Updates the poses (T_moving only without the joint), the joint and
// its values; returns the number of rounds.
int solve_rounds(const std::vector<PartSamples>& parts, int reference, const JointRefinementOptions& options,
                 ScrewJoint* joint, std::vector<double>* phi, std::vector<double>* d,
                 std::vector<Eigen::Isometry3d>* T_base, std::vector<Eigen::Isometry3d>* T_moving) {
  const int n = static_cast<int>(parts.size());
  std::vector<const PointCloud*> base_clouds, moving_clouds;
  for (const auto& p : parts) {
    base_clouds.push_back(&p.base);
    moving_clouds.push_back(&p.moving);
  }
  const Unknowns unknowns(n, reference, joint);
  const double radius = rms_radius(parts);
  int rounds = 0;
  // No match distance (points all alike): nothing to match, the poses stay as they are.
  while (rounds < options.rounds && options.match_distance > 0 && unknowns.count > 0) {
    if (joint)
      for (int i = 0; i < n; ++i) (*T_moving)[i] = screw_motion(*joint, (*phi)[i], (*d)[i]) * (*T_base)[i];
    // Moving points are searched under their moving poses; with the joint they are kept under
    // the base poses, the residual applying the joint motion.
    const std::vector<Eigen::Isometry3d>& T_moving_kept = joint ? *T_base : *T_moving;
    std::vector<std::vector<Match>> base_matches(n), moving_matches(n);
    const PartGrid base_grid(base_clouds, *T_base, options.match_distance);
    const PartGrid moving_grid(moving_clouds, *T_moving, options.match_distance);
    parallel_for(n, options.threads, [&](int i) {
      base_matches[i] = matches(base_clouds, i, base_grid, *T_base, *T_base);
      moving_matches[i] = matches(moving_clouds, i, moving_grid, *T_moving, T_moving_kept);
    });
    std::size_t match_count = 0;
    for (int i = 0; i < n; ++i) match_count += base_matches[i].size() + moving_matches[i].size();
    if (match_count == 0) break;

    State s;
    s.base_update.assign(n, Eigen::Isometry3d::Identity());
    s.moving_update = s.base_update;
    if (joint) s.joint = *joint, s.phi = *phi, s.d = *d;
    const State start = s;
    minimise(base_matches, moving_matches, unknowns, joint != nullptr, options, &s);
    const double change = displacement(start, s, joint != nullptr, radius);
    for (int i = 0; i < n; ++i) {
      (*T_base)[i] = s.base_update[i] * (*T_base)[i];
      if (!joint) (*T_moving)[i] = s.moving_update[i] * (*T_moving)[i];
    }
    if (joint) *joint = s.joint, *phi = s.phi, *d = s.d;
    ++rounds;
    if (change < 0.01 * options.match_distance) break;
  }
  if (joint)
    for (int i = 0; i < n; ++i) (*T_moving)[i] = screw_motion(*joint, (*phi)[i], (*d)[i]) * (*T_base)[i];
  return rounds;
}

// The covariance of scan i's pose of one part from its matches to the other scans' points of
// it (header: part_pose_uncertainties).
PoseUncertainty pose_uncertainty(const std::vector<Match>& ms, double residual_scale, double radius) {
  PoseUncertainty out;
  out.residuals = ms.size();
  const CauchyKernel cauchy(residual_scale);
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  double weight = 0, weighted_r2 = 0;
  std::vector<double> wr(ms.size());  // w r per residual, for the correlation sum
  PointCloud at;                      // where each residual is
  PairJacobian J = PairJacobian::Zero();
  for (std::size_t k = 0; k < ms.size(); ++k) {
    const Eigen::Isometry3d identity = Eigen::Isometry3d::Identity();
    const double r = rigid_pair_residual(ms[k], identity, identity, &J);
    const double w = cauchy.weight(r * r);
    H.noalias() += (w * J.head<6>()) * J.head<6>().transpose();
    weight += w;
    weighted_r2 += w * r * r;
    wr[k] = w * r;
    at.points.push_back(ms[k].p);
  }
  if (!(weight > 6.0) || !(weighted_r2 > 0.0)) return out;
  out.residual_sigma = std::sqrt(weighted_r2 / (weight - 6.0));
  // Correlated neighbours: var(sum_k w_k r_k J_k) = sum_k,m w_k w_m J_k J_m^T cov(r_k, r_m), with
  // J_m ~ J_k for neighbours, is kappa sigma^2 H where kappa = 1 + sum_{k, m ~ k} w_k r_k w_m r_m /
  // sum_k (w_k r_k)^2, the pairs m ~ k within `radius` (the effective sample size is the count
  // over kappa; the sum stops at the radius, beyond which the correlation is taken as zero).
  const PartGrid grid({&at}, {Eigen::Isometry3d::Identity()}, radius);
  double same = 0, cross = 0;
  for (std::size_t k = 0; k < ms.size(); ++k) {
    same += wr[k] * wr[k];
    grid.for_each_near(ms[k].p, [&](const PartGrid::Point& q, double) {
      if (q.index != static_cast<int>(k)) cross += wr[k] * wr[q.index];
    });
  }
  out.inflation = std::max(1.0, 1.0 + cross / same);
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(H);
  out.covariance = out.inflation * out.residual_sigma * out.residual_sigma *
                   ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity());
  out.covariance = 0.5 * (out.covariance + out.covariance.transpose());
  out.determined = ldlt.info() == Eigen::Success && out.covariance.allFinite();
  return out;
}

}  // namespace

std::vector<PartPoseUncertainty> part_pose_uncertainties(const std::vector<PartSamples>& parts, int reference,
                                                         const JointRefinementOptions& options,
                                                         const std::vector<Eigen::Isometry3d>& T_ref_from_base,
                                                         const std::vector<Eigen::Isometry3d>& T_ref_from_moving) {
  const int n = static_cast<int>(parts.size());
  std::vector<const PointCloud*> base_clouds, moving_clouds;
  for (const auto& p : parts) {
    base_clouds.push_back(&p.base);
    moving_clouds.push_back(&p.moving);
  }
  std::vector<PartPoseUncertainty> out(n);
  if (!(options.match_distance > 0)) return out;
  const PartGrid base_grid(base_clouds, T_ref_from_base, options.match_distance);
  const PartGrid moving_grid(moving_clouds, T_ref_from_moving, options.match_distance);
  parallel_for(n, options.threads, [&](int i) {
    if (i == reference) return;
    out[i].base = pose_uncertainty(matches(base_clouds, i, base_grid, T_ref_from_base, T_ref_from_base),
                                   options.residual_scale, options.match_distance);
    out[i].moving = pose_uncertainty(matches(moving_clouds, i, moving_grid, T_ref_from_moving, T_ref_from_moving),
                                     options.residual_scale, options.match_distance);
  });
  return out;
}

PoseCovariance relative_pose_covariance(const Eigen::Isometry3d& T_ref_from_base,
                                        const Eigen::Isometry3d& T_ref_from_moving,
                                        const PoseCovariance& base, const PoseCovariance& moving) {
  // P = T_b T_m^-1 under T <- Exp(xi) T for both: P <- Exp(xi_b) P Exp(-xi_m), to first order
  // R_P <- exp([w_b - R_P w_m]x) R_P and t_P <- t_P + v_b + w_b x t_P - R_P v_m.
  const Eigen::Isometry3d P = T_ref_from_base * T_ref_from_moving.inverse();
  Eigen::Matrix<double, 6, 6> J_b = Eigen::Matrix<double, 6, 6>::Identity(), J_m = Eigen::Matrix<double, 6, 6>::Zero();
  J_b.block<3, 3>(3, 0) = -skew(P.translation());
  J_m.block<3, 3>(0, 0) = J_m.block<3, 3>(3, 3) = -P.linear();
  return J_b * base * J_b.transpose() + J_m * moving * J_m.transpose();
}

Eigen::Isometry3d screw_motion(const ScrewJoint& joint, double phi, double d) {
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = rotation_about(joint.axis, phi);
  M.translation() = joint.point - M.linear() * joint.point + (d + joint.pitch * phi) * joint.axis;
  return M;
}

JointRefinement refine_with_joint(const std::vector<PartSamples>& parts, int reference,
                                  const std::vector<Eigen::Isometry3d>& T_ref_from_base,
                                  const std::vector<Eigen::Isometry3d>& T_ref_from_moving,
                                  const ScrewJoint& initial, const JointRefinementOptions& options) {
  const int n = static_cast<int>(parts.size());
  JointRefinement out;
  out.joint = initial;
  out.joint.axis.normalize();
  out.T_ref_from_base = T_ref_from_base;
  out.T_ref_from_moving = T_ref_from_moving;
  // Initial joint values: those of the tracked relative motions D_i = T_ref_from_moving_i
  // T_ref_from_base_i^-1 about and along the axis (a rotation about u moves no point along u,
  // so the translation of D along u is the slide whatever c is).
  std::vector<double> phi(n, 0.0), d(n, 0.0);
  for (int i = 0; i < n; ++i) {
    if (i == reference) continue;
    const Eigen::Isometry3d D = T_ref_from_moving[i] * T_ref_from_base[i].inverse();
    if (turns(initial.family)) phi[i] = so3_log(D.linear()).dot(out.joint.axis);
    if (slides(initial.family)) d[i] = D.translation().dot(out.joint.axis) - out.joint.pitch * phi[i];
  }
  out.rounds = solve_rounds(parts, reference, options, &out.joint, &phi, &d, &out.T_ref_from_base,
                            &out.T_ref_from_moving);
  out.angles_rad = phi;
  for (int i = 0; i < n; ++i) out.displacements.push_back(d[i] + out.joint.pitch * phi[i]);
  return out;
}

int refine_parts_together(const std::vector<PartSamples>& parts, int reference,
                          const JointRefinementOptions& options, std::vector<Eigen::Isometry3d>* T_ref_from_base,
                          std::vector<Eigen::Isometry3d>* T_ref_from_moving) {
  return solve_rounds(parts, reference, options, nullptr, nullptr, nullptr, T_ref_from_base, T_ref_from_moving);
}

}  // namespace jointscan::pipeline
