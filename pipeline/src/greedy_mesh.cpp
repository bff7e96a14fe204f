// The one place PCL's greedy projection triangulation is instantiated. It is compiled here from
// PCL's headers (PCL_NO_PRECOMPILE) rather than linked from libpcl_surface, which would pull
// some 17 VTK libraries into every `jointscan` start-up (~45 ms, most of a `register` run).
#define PCL_NO_PRECOMPILE
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/gp3.h>

#include "jointscan/pipeline/mesh.hpp"

namespace jointscan::pipeline {

PointCloud greedy_projection_mesh(const PointCloud& cloud, double search_radius) {
  auto pcl_cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  pcl_cloud->reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    pcl::PointNormal p;
    p.getVector3fMap() = cloud.points[i].cast<float>();
    p.getNormalVector3fMap() = cloud.normals[i].cast<float>();
    pcl_cloud->push_back(p);
  }
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointNormal>>();
  tree->setInputCloud(pcl_cloud);
  pcl::GreedyProjectionTriangulation<pcl::PointNormal> gp3;
  gp3.setSearchRadius(search_radius);
  gp3.setMu(2.5);
  gp3.setMaximumNearestNeighbors(60);
  gp3.setMaximumSurfaceAngle(M_PI / 4);
  gp3.setMinimumAngle(M_PI / 18);
  gp3.setMaximumAngle(2 * M_PI / 3);
  gp3.setNormalConsistency(false);
  gp3.setInputCloud(pcl_cloud);
  gp3.setSearchMethod(tree);
  std::vector<pcl::Vertices> polygons;
  gp3.reconstruct(polygons);

  PointCloud mesh;
  mesh.points = cloud.points;
  mesh.colors = cloud.colors;
  for (const auto& poly : polygons)
    if (poly.vertices.size() == 3)
      mesh.faces.emplace_back(poly.vertices[0], poly.vertices[1], poly.vertices[2]);
  return mesh;
}

}  // namespace jointscan::pipeline
