#include "jointscan/registration/prepared_target.hpp"

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <memory>
#include <utility>

#include "jointscan/core/errors.hpp"
#include "geometry_on_tree.hpp"

namespace jointscan::registration {

namespace {
// States of a point's cached surface: not fitted, being stored by one thread, stored.
constexpr std::uint8_t kNotFitted = 0, kStoring = 1, kStored = 2;
}  // namespace

struct PreparedTarget::Impl {
  Impl(std::vector<Eigen::Vector3d> target_points, std::vector<Eigen::Vector3d> file_normals,
       const TargetOptions& o)
      : points(std::move(target_points)),
        tree(points),
        k(std::clamp<int>(o.normal_neighbours, 3, static_cast<int>(points.size()))),
        viewpoint(o.viewpoint),
        use_file_normals(!file_normals.empty()),
        normals(std::move(file_normals)),
        // Left uninitialised: a fit writes a point's normal before its state says stored,
        // so no pass zeroes the array and pages without a fitted point are never touched.
        fitted_normals(use_file_normals ? nullptr : new Eigen::Vector3d[points.size()]),
        boundary(points.size(), 0),
        state(new std::atomic<std::uint8_t>[points.size()]) {
    for (std::size_t j = 0; j < points.size(); ++j) state[j].store(kNotFitted, std::memory_order_relaxed);
  }

  // Fits point j's surface (if no thread has stored it yet) and returns it. Fits are
  // deterministic, so a thread that loses the race to store returns the same values.
  Surface surface_at(int j, PlaneFitter* fitter) {
    Eigen::Vector3d* normal = use_file_normals ? &normals[j] : &fitted_normals[j];
    if (state[j].load(std::memory_order_acquire) == kStored) return {*normal, boundary[j] != 0};
    const PlaneFit f = fitter->fit(points[j]);
    const Surface s{use_file_normals ? *normal : f.normal, f.boundary};
    std::uint8_t expected = kNotFitted;
    if (state[j].compare_exchange_strong(expected, kStoring, std::memory_order_acq_rel)) {
      if (!use_file_normals) *normal = s.normal;
      boundary[j] = s.boundary;
      state[j].store(kStored, std::memory_order_release);
    }
    return s;
  }

  std::vector<Eigen::Vector3d> points;
  KdTree tree;
  int k;
  Eigen::Vector3d viewpoint;
  bool use_file_normals;
  std::vector<Eigen::Vector3d> normals;                // the file's (use_file_normals)
  std::unique_ptr<Eigen::Vector3d[]> fitted_normals;  // else, valid where stored
  std::vector<char> boundary;
  std::unique_ptr<std::atomic<std::uint8_t>[]> state;
  double spacing = 0;
  double noise = 0;
};

namespace {
void check_size(const PointCloud& target) {
  if (target.size() < 10)
    throw InputError("the target has " + std::to_string(target.size()) +
                     " points; registration needs at least 10");
}
}  // namespace

PreparedTarget::PreparedTarget(const PointCloud& target, const TargetOptions& options) {
  check_size(target);
  const bool file_normals = options.use_file_normals && target.has_normals();
  impl_ = std::make_unique<Impl>(target.points,
                                 file_normals ? target.normals : std::vector<Eigen::Vector3d>(),
                                 options);
  estimate_scales(options);
}

PreparedTarget::PreparedTarget(PointCloud&& target, const TargetOptions& options) {
  check_size(target);
  const bool file_normals = options.use_file_normals && target.has_normals();
  impl_ = std::make_unique<Impl>(std::move(target.points),
                                 file_normals ? std::move(target.normals)
                                              : std::vector<Eigen::Vector3d>(),
                                 options);
  estimate_scales(options);
}

void PreparedTarget::estimate_scales(const TargetOptions& options) {
  impl_->noise =
      estimate_noise_sigma(impl_->points, impl_->tree, impl_->k, 2000, std::max(1, options.threads));
  impl_->spacing = estimate_point_spacing(impl_->points, impl_->tree, 2000);
}

PreparedTarget::~PreparedTarget() = default;
PreparedTarget::PreparedTarget(PreparedTarget&&) noexcept = default;
PreparedTarget& PreparedTarget::operator=(PreparedTarget&&) noexcept = default;

const std::vector<Eigen::Vector3d>& PreparedTarget::points() const { return impl_->points; }
double PreparedTarget::point_spacing() const { return impl_->spacing; }
double PreparedTarget::noise_sigma() const { return impl_->noise; }

void PreparedTarget::surfaces_at(const std::vector<int>& indices, std::vector<Surface>* surfaces,
                                 int threads) const {
  surfaces->resize(indices.size());
  parallel_for_blocks(Blocks(static_cast<int>(indices.size())), threads, [&](int begin, int end, int) {
    PlaneFitter fitter(impl_->points, impl_->tree, impl_->k, impl_->viewpoint);
    for (int i = begin; i < end; ++i)
      (*surfaces)[i] = indices[i] >= 0 ? impl_->surface_at(indices[i], &fitter) : Surface{};
  });
}

void PreparedTarget::nearest(const std::vector<Eigen::Vector3d>& queries,
                             std::vector<int>* index, std::vector<double>* squared_distance,
                             int threads) const {
  std::vector<float> d2;
  impl_->tree.knn(queries, 1, index, &d2, threads);
  squared_distance->assign(d2.begin(), d2.end());
}

void PreparedTarget::nearest_within(const std::vector<Eigen::Vector3d>& queries,
                                    double max_distance, std::vector<int>* index,
                                    std::vector<double>* squared_distance, int threads) const {
  std::vector<float> d2;
  impl_->tree.nearest_within(queries, max_distance, index, &d2, threads);
  squared_distance->assign(d2.begin(), d2.end());
}

}  // namespace jointscan::registration
