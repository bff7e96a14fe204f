#include "jointscan/registration/prepared_target.hpp"

#include "jointscan/errors.hpp"
#include "geometry_on_tree.hpp"

namespace jointscan::registration {

struct PreparedTarget::Impl {
  explicit Impl(const std::vector<Eigen::Vector3d>& p) : points(p), tree(p) {}
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> normals;
  std::vector<char> boundary;
  double spacing = 0;
  double noise = 0;
  KdTree tree;
};

PreparedTarget::PreparedTarget(const PointCloud& target, const TargetOptions& options) {
  if (target.size() < 10)
    throw InputError("the target has " + std::to_string(target.size()) +
                     " points; registration needs at least 10");
  impl_ = std::make_unique<Impl>(target.points);
  LocalGeometry g = estimate_local_geometry(target.points, impl_->tree,
                                            options.normal_neighbours, options.viewpoint,
                                            options.threads);
  impl_->normals = options.use_file_normals && target.has_normals() ? target.normals
                                                                    : std::move(g.normals);
  impl_->noise = g.noise_sigma;
  impl_->boundary = std::move(g.boundary);
  impl_->spacing = estimate_point_spacing(target.points, impl_->tree);
}

PreparedTarget::~PreparedTarget() = default;
PreparedTarget::PreparedTarget(PreparedTarget&&) noexcept = default;
PreparedTarget& PreparedTarget::operator=(PreparedTarget&&) noexcept = default;

const std::vector<Eigen::Vector3d>& PreparedTarget::points() const { return impl_->points; }
const std::vector<Eigen::Vector3d>& PreparedTarget::normals() const { return impl_->normals; }
const std::vector<char>& PreparedTarget::boundary() const { return impl_->boundary; }
double PreparedTarget::point_spacing() const { return impl_->spacing; }
double PreparedTarget::noise_sigma() const { return impl_->noise; }

void PreparedTarget::nearest(const std::vector<Eigen::Vector3d>& queries,
                             std::vector<int>* index, std::vector<double>* squared_distance,
                             int threads) const {
  std::vector<float> d2;
  impl_->tree.knn(queries, 1, index, &d2, threads);
  squared_distance->assign(d2.begin(), d2.end());
}

}  // namespace jointscan::registration
