// The one place PCL's UniformSampling is instantiated, from its headers (as greedy_mesh.cpp's
// triangulation: no libpcl_filters at start-up).
#define PCL_NO_PRECOMPILE
#include "working_sample.hpp"

#include <pcl/filters/uniform_sampling.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "jointscan/registration/local_geometry.hpp"
#include "jointscan/registration/prepared_target.hpp"
#include "background.hpp"
#include "part_alignment.hpp"

namespace jointscan::pipeline {

std::vector<std::int32_t> working_sample(const std::vector<Eigen::Vector3d>& points, double spacing,
                                         std::size_t max_points) {
  std::vector<std::int32_t> all(points.size());
  std::iota(all.begin(), all.end(), 0);
  if (points.size() <= max_points || !(spacing > 0)) return all;
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->reserve(points.size());
  for (const auto& p : points) cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  double side = spacing * std::sqrt(static_cast<double>(points.size()) / max_points);
  std::vector<std::int32_t> kept;
  for (int attempt = 0; attempt < 4; ++attempt) {
    pcl::UniformSampling<pcl::PointXYZ> sampling(true);  // true: it lists the points it removes
    sampling.setInputCloud(cloud);
    sampling.setRadiusSearch(side);
    pcl::PointCloud<pcl::PointXYZ> sampled;
    sampling.filter(sampled);
    std::vector<char> removed(points.size(), 0);
    for (const auto i : *sampling.getRemovedIndices()) removed[i] = 1;
    kept.clear();
    for (std::size_t i = 0; i < points.size(); ++i)
      if (!removed[i]) kept.push_back(static_cast<std::int32_t>(i));
    if (kept.size() <= 1.2 * max_points) break;
    side *= std::sqrt(static_cast<double>(kept.size()) / max_points);
  }
  return kept;
}

std::vector<std::int32_t> nearest_points(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<Eigen::Vector3d>& queries, int threads) {
  PointCloud cloud;
  cloud.points = points;
  const registration::PreparedTarget target(std::move(cloud));
  std::vector<int> index;
  std::vector<double> d2;
  target.nearest(queries, &index, &d2, threads);
  return {index.begin(), index.end()};
}

void find_background(double noise, FullScan* full) {
  full->background = background_mask(full->cloud.points, noise, full->spacing);
  // background_stays_with_base compares even subsamples of kRegistrationPoints.
  full->background_sample = subsample(part_points(full->cloud, full->background), kRegistrationPoints);
}

Scan working_scan(const Scan& scan, FullScan* full, std::size_t max_points) {
  const std::vector<Eigen::Vector3d>& points = full->cloud.points;
  std::vector<std::int32_t> object;
  std::vector<Eigen::Vector3d> object_points;
  for (std::size_t k = 0; k < points.size(); ++k)
    if (!full->background[k]) {
      object.push_back(static_cast<std::int32_t>(k));
      object_points.push_back(points[k]);
    }
  const std::vector<std::int32_t> sample = working_sample(object_points, full->spacing, max_points);
  Scan w;
  w.file = scan.file;
  w.noise = scan.noise;
  full->working.clear();
  for (const std::int32_t j : sample) {
    full->working.push_back(object[j]);
    w.cloud.points.push_back(object_points[j]);
  }
  std::vector<Eigen::Vector3d> queries = w.cloud.points;
  PointCloud& background = full->background_sample;
  queries.insert(queries.end(), background.points.begin(), background.points.end());
  const registration::LocalGeometry geometry =
      registration::estimate_local_geometry(points, queries, 12, Eigen::Vector3d::Zero(), 1);
  w.cloud.normals.assign(geometry.normals.begin(), geometry.normals.begin() + w.cloud.size());
  background.normals.assign(geometry.normals.begin() + w.cloud.size(), geometry.normals.end());
  w.spacing = sample.size() == object.size() ? full->spacing : registration::estimate_point_spacing(w.cloud.points);
  return w;
}

std::vector<std::int32_t> full_labels(const FullScan& full, const Scan& scan, const std::vector<std::int32_t>& labels,
                                      std::int32_t background_label, int threads) {
  const std::vector<Eigen::Vector3d>& points = full.cloud.points;
  std::vector<std::int32_t> out(points.size(), background_label);
  if (full.working.size() + count_set(full.background) == points.size()) {  // every object point works
    for (std::size_t j = 0; j < full.working.size(); ++j) out[full.working[j]] = labels[j];
    return out;
  }
  std::vector<std::size_t> object;
  std::vector<Eigen::Vector3d> queries;
  for (std::size_t k = 0; k < points.size(); ++k)
    if (!full.background[k]) {
      object.push_back(k);
      queries.push_back(points[k]);
    }
  const std::vector<std::int32_t> nearest = nearest_points(scan.cloud.points, queries, threads);
  for (std::size_t q = 0; q < object.size(); ++q) out[object[q]] = labels[nearest[q]];
  return out;
}

}  // namespace jointscan::pipeline
