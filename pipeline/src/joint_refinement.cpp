#include "jointscan/pipeline/joint_refinement.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <unordered_map>

#include "jointscan/estimation/rotation.hpp"
#include "jointscan/estimation/se3_residual.hpp"
#include "jointscan/segmentation/parallel_for.hpp"

namespace jointscan::pipeline {

namespace {

// x = Exp(delta) p: the small left update delta = (rotation vector, translation) of a pose
// applied to a point p already under that pose.
template <class T>
void apply_update(const T* delta, const Eigen::Vector3d& p, T* x) {
  const T pp[3] = {T(p.x()), T(p.y()), T(p.z())};
  ceres::AngleAxisRotatePoint(delta, pp, x);
  for (int k = 0; k < 3; ++k) x[k] += delta[3 + k];
}

// M(phi, d) x of the header, with u a unit vector.
template <class T>
void apply_screw(const T* phi, const T* d, const T* h, const T* u, const T* c, const T* x, T* out) {
  const T y[3] = {x[0] - c[0], x[1] - c[1], x[2] - c[2]};
  const T rotation[3] = {phi[0] * u[0], phi[0] * u[1], phi[0] * u[2]};
  ceres::AngleAxisRotatePoint(rotation, y, out);
  const T slide = d[0] + h[0] * phi[0];
  for (int k = 0; k < 3; ++k) out[k] += c[k] + slide * u[k];
}

// A base point p of scan i matched to the base point q (normal n) of scan j, both under the
// round's base poses: n_j . (Exp(delta_i) p - Exp(delta_j) q), n_j = Exp(delta_j) rotating n.
struct BasePair {
  Eigen::Vector3d p, q, n;
  template <class T>
  bool operator()(const T* delta_i, const T* delta_j, T* r) const {
    T x[3], y[3], m[3];
    apply_update(delta_i, p, x);
    apply_update(delta_j, q, y);
    const T nn[3] = {T(n.x()), T(n.y()), T(n.z())};
    ceres::AngleAxisRotatePoint(delta_j, nn, m);
    r[0] = m[0] * (x[0] - y[0]) + m[1] * (x[1] - y[1]) + m[2] * (x[2] - y[2]);
    return true;
  }
};

// The same for moving points, each scan's joint motion applied after its base pose.
struct MovingPair {
  Eigen::Vector3d p, q, n;
  template <class T>
  bool operator()(const T* delta_i, const T* phi_i, const T* d_i, const T* delta_j, const T* phi_j,
                  const T* d_j, const T* h, const T* u, const T* c, T* r) const {
    T x[3], y[3], x_m[3], y_m[3], m[3], m_m[3];
    apply_update(delta_i, p, x);
    apply_update(delta_j, q, y);
    apply_screw(phi_i, d_i, h, u, c, x, x_m);
    apply_screw(phi_j, d_j, h, u, c, y, y_m);
    const T nn[3] = {T(n.x()), T(n.y()), T(n.z())};
    ceres::AngleAxisRotatePoint(delta_j, nn, m);
    const T rotation[3] = {phi_j[0] * u[0], phi_j[0] * u[1], phi_j[0] * u[2]};
    ceres::AngleAxisRotatePoint(rotation, m, m_m);
    r[0] = m_m[0] * (x_m[0] - y_m[0]) + m_m[1] * (x_m[1] - y_m[1]) + m_m[2] * (x_m[2] - y_m[2]);
    return true;
  }
};

// Which joint variables a family frees: the turn phi (all but prismatic), the slide d
// (cylindrical, prismatic; helical slides by h phi).
bool turns(ScrewFamily f) { return f != ScrewFamily::prismatic; }
bool slides(ScrewFamily f) { return f == ScrewFamily::cylindrical || f == ScrewFamily::prismatic; }

// M(phi, d) as an isometry.
Eigen::Isometry3d screw_motion(const ScrewJoint& joint, double phi, double d) {
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = rotation_about(joint.axis, phi);
  M.translation() = joint.point - M.linear() * joint.point + (d + joint.pitch * phi) * joint.axis;
  return M;
}

// A point of scan i matched to a point of scan j of the same part, both under the round's base
// poses (before the joint motion) and the normal of the second.
struct Match {
  int j;
  Eigen::Vector3d p, q, n;
};

// Every scan's points of one part under their poses, hashed into cubes of the match distance,
// so that a point's nearest neighbour of another scan within that distance is in one of the
// 27 cubes about it.
class PartGrid {
 public:
  PartGrid(const std::vector<const PointCloud*>& clouds, const std::vector<Eigen::Isometry3d>& T_model_from_scan,
           double cell)
      : cell_(cell) {
    for (std::size_t j = 0; j < clouds.size(); ++j)
      for (std::size_t k = 0; k < clouds[j]->size(); ++k) {
        points_.push_back(T_model_from_scan[j] * clouds[j]->points[k]);
        owner_.emplace_back(static_cast<int>(j), static_cast<int>(k));
        cells_[key(cube(points_.back()))].push_back(static_cast<int>(points_.size() - 1));
      }
  }

  // The nearest point within the cell size that is not scan `i`'s: (scan, point) or (-1, -1).
  std::pair<int, int> nearest_other(const Eigen::Vector3d& x, int i) const {
    const Eigen::Array3i c = cube(x);
    double best = cell_ * cell_;
    std::pair<int, int> found{-1, -1};
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(key(c + Eigen::Array3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (int m : it->second) {
            if (owner_[m].first == i) continue;
            const double d2 = (points_[m] - x).squaredNorm();
            if (d2 <= best) best = d2, found = owner_[m];
          }
        }
    return found;
  }

 private:
  Eigen::Array3i cube(const Eigen::Vector3d& x) const { return (x / cell_).array().floor().cast<int>(); }
  static std::int64_t key(const Eigen::Array3i& c) {
    return (static_cast<std::int64_t>(c.x() & 0x1fffff) << 42) | (static_cast<std::int64_t>(c.y() & 0x1fffff) << 21) |
           static_cast<std::int64_t>(c.z() & 0x1fffff);
  }
  double cell_;
  std::vector<Eigen::Vector3d> points_;
  std::vector<std::pair<int, int>> owner_;
  std::unordered_map<std::int64_t, std::vector<int>> cells_;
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

// Exp(delta) T: the left update of the solve applied to a pose.
Eigen::Isometry3d updated(const std::array<double, 6>& delta, const Eigen::Isometry3d& T) {
  Eigen::Isometry3d update = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w(delta[0], delta[1], delta[2]);
  if (w.norm() > 0) update.linear() = rotation_about(w.normalized(), w.norm());
  update.translation() = Eigen::Vector3d(delta[3], delta[4], delta[5]);
  return update * T;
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
  const bool joint_turns = joint && turns(joint->family);
  const bool joint_slides = joint && slides(joint->family);
  const double radius = rms_radius(parts);
  int rounds = 0;
  // No match distance (points all alike): nothing to match, the poses stay as they are.
  while (rounds < options.rounds && options.match_distance > 0) {
    if (joint)
      for (int i = 0; i < n; ++i) (*T_moving)[i] = screw_motion(*joint, (*phi)[i], (*d)[i]) * (*T_base)[i];
    // Moving points are searched under their moving poses; with the joint they are kept under
    // the base poses, the residual applying the joint motion.
    const std::vector<Eigen::Isometry3d>& T_moving_kept = joint ? *T_base : *T_moving;
    std::vector<std::vector<Match>> base_matches(n), moving_matches(n);
    const PartGrid base_grid(base_clouds, *T_base, options.match_distance);
    const PartGrid moving_grid(moving_clouds, *T_moving, options.match_distance);
    segmentation::parallel_for(n, options.threads, [&](int i) {
      base_matches[i] = matches(base_clouds, i, base_grid, *T_base, *T_base);
      moving_matches[i] = matches(moving_clouds, i, moving_grid, *T_moving, T_moving_kept);
    });

    ceres::Problem problem;
    std::vector<std::array<double, 6>> delta_base(n, std::array<double, 6>{}), delta_moving = delta_base;
    double h = joint ? joint->pitch : 0.0;
    double u[3] = {0, 0, 1}, c[3] = {0, 0, 0};
    if (joint) {
      for (int k = 0; k < 3; ++k) u[k] = joint->axis[k], c[k] = joint->point[k];
    }
    for (int i = 0; i < n; ++i) {
      for (const Match& m : base_matches[i])
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<BasePair, 1, 6, 6>(new BasePair{m.p, m.q, m.n}),
                                 new ceres::CauchyLoss(options.residual_scale), delta_base[i].data(),
                                 delta_base[m.j].data());
      for (const Match& m : moving_matches[i]) {
        if (joint)
          problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<MovingPair, 1, 6, 1, 1, 6, 1, 1, 1, 3, 3>(new MovingPair{m.p, m.q, m.n}),
              new ceres::CauchyLoss(options.residual_scale), delta_base[i].data(), &(*phi)[i], &(*d)[i],
              delta_base[m.j].data(), &(*phi)[m.j], &(*d)[m.j], &h, u, c);
        else
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<BasePair, 1, 6, 6>(new BasePair{m.p, m.q, m.n}),
                                   new ceres::CauchyLoss(options.residual_scale), delta_moving[i].data(),
                                   delta_moving[m.j].data());
      }
    }
    if (problem.NumResidualBlocks() == 0) break;
    auto fix = [&](double* block) {
      if (problem.HasParameterBlock(block)) problem.SetParameterBlockConstant(block);
    };
    // The gauge: the reference's base pose, and its moving pose (free) or joint value (joint).
    fix(delta_base[reference].data());
    fix(delta_moving[reference].data());
    if (joint) {
      fix(&(*phi)[reference]);
      fix(&(*d)[reference]);
      for (int i = 0; i < n; ++i) {
        if (!joint_turns) fix(&(*phi)[i]);
        if (!joint_slides) fix(&(*d)[i]);
      }
      if (joint->family != ScrewFamily::helical) fix(&h);
      if (!joint_turns) fix(c);
      if (problem.HasParameterBlock(u)) problem.SetManifold(u, new ceres::SphereManifold<3>());
    }
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    solver.max_num_iterations = 20;
    solver.num_threads = options.threads;
    solver.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);

    double change = 0;
    for (int i = 0; i < n; ++i)
      for (const auto* delta : {&delta_base[i], &delta_moving[i]})
        change = std::max(change, Eigen::Vector3d((*delta)[0], (*delta)[1], (*delta)[2]).norm() * radius +
                                      Eigen::Vector3d((*delta)[3], (*delta)[4], (*delta)[5]).norm());
    for (int i = 0; i < n; ++i) {
      (*T_base)[i] = updated(delta_base[i], (*T_base)[i]);
      if (!joint) (*T_moving)[i] = updated(delta_moving[i], (*T_moving)[i]);
    }
    if (joint) {
      joint->axis = Eigen::Vector3d(u[0], u[1], u[2]).normalized();
      joint->point = Eigen::Vector3d(c[0], c[1], c[2]);
      joint->pitch = h;
    }
    ++rounds;
    if (change < 0.01 * options.match_distance) break;
  }
  if (joint)
    for (int i = 0; i < n; ++i) (*T_moving)[i] = screw_motion(*joint, (*phi)[i], (*d)[i]) * (*T_base)[i];
  return rounds;
}

}  // namespace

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
