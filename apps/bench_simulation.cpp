// Speed of the simulated range sensor: one 640x480 scan of a 100k-triangle mesh (target: at
// most 2 s on 2 cores), and the BVH build it needs. Run: build/apps/bench_simulation
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>

#include "jointscan/simulation/range_sensor.hpp"

namespace {

using namespace jointscan;
using namespace jointscan::sim;

// A bumpy sphere of 99,904 triangles (a plain sphere would flatter the BVH).
TriangleMesh bumpy_sphere() {
  TriangleMesh mesh = make_sphere(Eigen::Vector3d::Zero(), 1.0, 224, 224);
  for (auto& v : mesh.vertices) {
    const double polar = std::acos(std::clamp(v.z(), -1.0, 1.0)), azimuth = std::atan2(v.y(), v.x());
    v *= 1.0 + 0.08 * std::sin(9.0 * polar) * std::sin(11.0 * azimuth);
  }
  return mesh;
}

void BM_BuildBvh100k(benchmark::State& state) {
  const TriangleMesh mesh = bumpy_sphere();
  const std::vector<int> labels(mesh.triangles.size(), 0);
  for (auto _ : state) {
    RayCaster caster(mesh, labels);
    benchmark::DoNotOptimize(caster);
  }
  state.counters["triangles"] = static_cast<double>(mesh.triangles.size());
}
BENCHMARK(BM_BuildBvh100k)->Unit(benchmark::kMillisecond)->UseRealTime();

// BVH build + casting + error model, as one scan of a session does.
void BM_Scan640x480Of100kTriangles(benchmark::State& state) {
  const TriangleMesh mesh = bumpy_sphere();
  const std::vector<int> labels(mesh.triangles.size(), 0);
  RangeSensor sensor;
  sensor.threads = static_cast<int>(state.range(0));
  sensor.min_range = 0.1;
  sensor.max_range = 10.0;
  sensor.errors.sigma = 1e-3;
  sensor.errors.reference_range = 3.0;
  sensor.errors.dropout = 0.01;
  sensor.errors.outlier_fraction = 0.002;
  sensor.errors.outlier_spread = 0.1;
  sensor.errors.mixed_pixel_fraction = 0.5;
  RigidPose T_world_from_sensor;  // looking along +z at the sphere from 3 radii
  T_world_from_sensor.t = Eigen::Vector3d(0, 0, -3.0);
  std::mt19937_64 rng(1);
  std::size_t points = 0;
  for (auto _ : state) {
    const RayCaster caster(mesh, labels);
    const PointCloud cloud = scan_scene(caster, T_world_from_sensor, sensor, rng, true);
    points = cloud.size();
  }
  state.counters["points"] = static_cast<double>(points);
  state.counters["triangles"] = static_cast<double>(mesh.triangles.size());
}
BENCHMARK(BM_Scan640x480Of100kTriangles)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
