// The segmentation's k-nearest-neighbour graph (every point's 9 nearest, itself included) on
// the scans of testdata/pliers: core's k-d tree against PCL's KdTreeFLANN, which it replaced
// (time to build the tree and query every point, and whether the neighbour lists agree).
// Run: build/apps/bench_neighbours [SCAN_FOLDER] (default testdata/pliers).
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "jointscan/core/kd_tree.hpp"
#include "jointscan/io/ply.hpp"

namespace {

constexpr int kNeighbours = 9;

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace jointscan;
  const std::string folder = argc > 1 ? argv[1] : JOINTSCAN_SOURCE_DIR "/testdata/pliers";
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(folder))
    if (entry.path().extension() == ".ply") files.push_back(entry.path().string());
  std::sort(files.begin(), files.end());
  double core_s = 0, pcl_s = 0;
  std::size_t points = 0, lists = 0, same = 0;
  for (const std::string& file : files) {
    const PointCloud cloud = read_ply(file);
    const int n = static_cast<int>(cloud.size()), k = std::min(kNeighbours, n);
    if (k == 0) continue;
    points += n;
    auto start = std::chrono::steady_clock::now();
    std::vector<int> core_index;
    std::vector<float> core_d2;
    KdTree(cloud.points).knn(cloud.points, k, &core_index, &core_d2, 1);
    core_s += seconds_since(start);

    start = std::chrono::steady_clock::now();
    pcl::PointCloud<pcl::PointXYZ>::Ptr pcl_cloud(new pcl::PointCloud<pcl::PointXYZ>);
    for (const auto& p : cloud.points) pcl_cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(pcl_cloud);
    std::vector<int> index(k), pcl_index(static_cast<std::size_t>(n) * k);
    std::vector<float> d2(k);
    for (int i = 0; i < n; ++i) {
      tree.nearestKSearch((*pcl_cloud)[i], k, index, d2);
      std::copy(index.begin(), index.end(), pcl_index.begin() + static_cast<std::size_t>(i) * k);
    }
    pcl_s += seconds_since(start);
    for (int i = 0; i < n; ++i, ++lists) {
      std::vector<int> a(core_index.begin() + i * k, core_index.begin() + (i + 1) * k);
      std::vector<int> b(pcl_index.begin() + i * k, pcl_index.begin() + (i + 1) * k);
      std::sort(a.begin(), a.end());
      std::sort(b.begin(), b.end());
      same += a == b;
    }
  }
  std::cout << files.size() << " scans, " << points << " points, " << kNeighbours << " nearest each\n"
            << "core KdTree:        " << 1e3 * core_s << " ms\n"
            << "pcl::KdTreeFLANN:   " << 1e3 * pcl_s << " ms\n"
            << "same neighbour sets: " << same << " of " << lists << "\n";
  return 0;
}
