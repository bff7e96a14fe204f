// Segmentation against independent truth: the free-space test on an analytic plane, and the
// labels of simulated scans (simulator ground truth: per-point part label, true part poses).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "jointscan/registration/local_geometry.hpp"
#include "jointscan/segmentation/background_planes.hpp"
#include "jointscan/segmentation/graph_cut.hpp"
#include "jointscan/segmentation/motion_segmentation.hpp"
#include "jointscan/segmentation/view_depth_map.hpp"
#include "jointscan/simulation/articulated_object.hpp"
#include "jointscan/simulation/scan_session.hpp"

namespace {

using namespace jointscan;
using segmentation::Visibility;

Eigen::Isometry3d iso(const RigidPose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = p.R;
  T.translation() = p.t;
  return T;
}

// A plane z = 2 sampled on a grid in front of the sensor at the origin.
std::vector<Eigen::Vector3d> plane_scan(double spacing) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = -50; i <= 50; ++i)
    for (int j = -50; j <= 50; ++j) pts.emplace_back(i * spacing, j * spacing, 2.0);
  return pts;
}

TEST(ViewDepthMap, PlaneInFrontBehindOnAndOutside) {
  const double spacing = 0.01;
  const segmentation::ViewDepthMap view(plane_scan(spacing), spacing);
  ASSERT_TRUE(view.valid());
  const double tol = 0.005;
  EXPECT_EQ(view.classify({0.1, 0.1, 1.5}, tol), Visibility::free_space);
  EXPECT_EQ(view.classify({0.1, 0.1, 2.5}, tol), Visibility::occluded);
  EXPECT_EQ(view.classify({0.1, 0.1, 2.001}, tol), Visibility::on_surface);
  EXPECT_EQ(view.classify({3.0, 0.1, 2.0}, tol), Visibility::unknown);   // outside the view
  EXPECT_EQ(view.classify({0.1, 0.1, -1.0}, tol), Visibility::unknown);  // behind the sensor
}

TEST(ViewDepthMap, ScaleFreeInMillimetres) {
  auto pts = plane_scan(0.01);
  for (auto& p : pts) p *= 1000.0;
  const segmentation::ViewDepthMap view(pts, 10.0);
  ASSERT_TRUE(view.valid());
  EXPECT_EQ(view.classify({100, 100, 1500}, 5.0), Visibility::free_space);
  EXPECT_EQ(view.classify({100, 100, 2500}, 5.0), Visibility::occluded);
}

TEST(ViewDepthMap, NoViewpointWhenPointsSurroundTheOrigin) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 200; ++i) {
    const double a = 2 * M_PI * i / 200;
    pts.emplace_back(std::cos(a), std::sin(a), 0.1 * (i % 7));
  }
  const segmentation::ViewDepthMap view(pts, 0.03);
  EXPECT_FALSE(view.valid());
  EXPECT_EQ(view.classify({0.5, 0, 0}, 0.01), Visibility::unknown);
}

// The minimum cut against exhaustive search over every labelling of small random graphs: the
// minimum energy, and the smallest label-0 set (a subset of every minimiser's), which makes the
// labels independent of the maximum-flow algorithm.
TEST(BinaryGraphCut, FindsTheMinimumEnergyOfSmallRandomGraphs) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> cost(0, 12), pick(0, 9);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 10;
    std::vector<std::array<std::int64_t, 2>> unary(n);
    std::vector<std::array<int, 3>> edges;  // a, b, w
    segmentation::BinaryGraphCut cut(n);
    for (int k = 0; k < n; ++k) {
      unary[k] = {cost(rng), cost(rng)};
      cut.add_unary(k, unary[k][0], unary[k][1]);
    }
    for (int e = 0; e < 20; ++e) {
      edges.push_back({pick(rng), pick(rng), cost(rng)});
      cut.add_edge(edges.back()[0], edges.back()[1], edges.back()[2]);
    }
    auto energy = [&](auto label_of) {
      std::int64_t E = 0;
      for (int k = 0; k < n; ++k) E += unary[k][label_of(k)];
      for (const auto& e : edges) E += label_of(e[0]) != label_of(e[1]) ? e[2] : 0;
      return E;
    };
    std::int64_t best = std::numeric_limits<std::int64_t>::max();
    for (int bits = 0; bits < (1 << n); ++bits)
      best = std::min(best, energy([&](int k) { return (bits >> k) & 1; }));
    const std::vector<std::uint8_t> label = cut.solve();
    ASSERT_EQ(label.size(), static_cast<std::size_t>(n));
    EXPECT_EQ(energy([&](int k) { return static_cast<int>(label[k]); }), best) << "trial " << trial;
    for (int bits = 0; bits < (1 << n); ++bits) {
      if (energy([&](int k) { return (bits >> k) & 1; }) != best) continue;
      for (int k = 0; k < n; ++k) {
        if (label[k] == 0) {
          EXPECT_EQ((bits >> k) & 1, 0) << "trial " << trial << " node " << k;
        }
      }
    }
  }
}

// A small simulated session of a builtin object (object repositioned), true poses.
struct Session {
  sim::ScanSession session;
  std::vector<segmentation::ScanGeometry> geometry;
  segmentation::SegmentationScale scale;
  std::vector<Eigen::Isometry3d> T_ref_from_base, T_ref_from_moving;
};

Session make_session(const std::vector<double>& door_deg, const std::string& name = "cabinet",
                     int width = 200, int height = 150) {
  const sim::ArticulatedObject object = sim::builtin_object(name);
  sim::ScanPlan plan;
  for (double deg : door_deg) plan.joint_values.push_back(deg * M_PI / 180.0);
  plan.reposition = true;
  plan.reposition_yaw_deg = 10.0;
  plan.seed = 7;
  sim::PinholeCamera camera;
  camera.width = width;
  camera.height = height;
  const sim::SensorSetup setup = sim::default_sensor_setup(object, plan, camera);
  Session s;
  s.session = sim::simulate_session(object, setup, plan, true, true);
  std::vector<double> spacings, noises;
  for (const auto& scan : s.session.scans) {
    const auto g = registration::estimate_local_geometry(scan.cloud.points);
    s.geometry.push_back({scan.cloud.points, g.normals});
    spacings.push_back(registration::estimate_point_spacing(scan.cloud.points));
    noises.push_back(g.noise_sigma);
  }
  std::sort(spacings.begin(), spacings.end());
  std::sort(noises.begin(), noises.end());
  s.scale.point_spacing = spacings[spacings.size() / 2];
  s.scale.surface_tolerance = std::max(4.0 * noises[noises.size() / 2], 0.5 * s.scale.point_spacing);
  const auto& ref = s.session.scans[0];
  for (const auto& scan : s.session.scans) {
    s.T_ref_from_base.push_back(iso(ref.pose_base) * iso(scan.pose_base).inverse());
    s.T_ref_from_moving.push_back(iso(ref.pose_moving) * iso(scan.pose_moving).inverse());
  }
  return s;
}

// Fraction of points with a true part label (0 base, 1 moving) that carry that label.
double label_accuracy(const sim::ScanSession& session, const segmentation::ScanLabels& labels) {
  std::size_t right = 0, total = 0;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const auto& truth = session.scans[i].cloud.labels;
    for (std::size_t k = 0; k < truth.size(); ++k) {
      if (truth[k] != 0 && truth[k] != 1) continue;
      ++total;
      right += labels[i][k] == truth[k];
    }
  }
  return static_cast<double>(right) / total;
}

TEST(MotionSegmenter, LabelsSimulatedScansFromTheBaseAlignmentAndFromPartPoses) {
  Session s = make_session({0.0, 20.0, 40.0, 60.0});
  const segmentation::MotionSegmenter segmenter(s.geometry, s.scale, 2);
  const auto first = segmenter.label_from_base_alignment(s.T_ref_from_base);
  ASSERT_EQ(first.size(), s.session.scans.size());
  const double first_accuracy = label_accuracy(s.session, first);
  EXPECT_GE(first_accuracy, 0.80);  // the first pass only seeds the part tracking
  const auto refined = segmenter.label_from_part_poses(s.T_ref_from_base, s.T_ref_from_moving);
  const double refined_accuracy = label_accuracy(s.session, refined);
  EXPECT_GE(refined_accuracy, 0.97);
  std::cout << "label accuracy: base alignment " << first_accuracy << ", part poses "
            << refined_accuracy << "\n";
}

// The pliers' plates turn in their own planes about the rivet: there support is found under
// both hypotheses and occlusion by the other half takes it from the true one (support counts
// only where the other hypothesis would leave the tangent plane), and the pivot bosses turn
// about their own centres, with no evidence at all (the minimum cut gives them the label of
// the surface they are most connected to). Within 30 mm of the axis (boss radius 10 mm) the
// support - contra scores and region growing that were here before labelled 89.7% right
// (96.5% overall), this 92.7% (97.5%). What is left is ambiguous from the geometry alone: the rivet's top, symmetric
// about the axis and touching only the moving boss, and the bosses' common cylinder wall.
TEST(MotionSegmenter, PliersPivotTakesTheLabelOfItsPlate) {
  std::vector<double> deg;
  for (int i = 0; i < 8; ++i) deg.push_back(30.0 * i / 7.0);
  Session s = make_session(deg, "pliers", 400, 300);
  const segmentation::MotionSegmenter segmenter(s.geometry, s.scale, 2);
  const auto labels = segmenter.label_from_part_poses(s.T_ref_from_base, s.T_ref_from_moving);
  const double accuracy = label_accuracy(s.session, labels);
  // Near the pivot: points within 30 mm of the joint axis, in their true part's model frame.
  const sim::ArticulatedObject object = sim::builtin_object("pliers");
  std::size_t right = 0, total = 0;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const auto& scan = s.session.scans[i];
    for (std::size_t k = 0; k < scan.cloud.labels.size(); ++k) {
      const int truth = scan.cloud.labels[k];
      if (truth != 0 && truth != 1) continue;
      const Eigen::Vector3d p = iso(truth == 0 ? scan.pose_base : scan.pose_moving).inverse() * scan.cloud.points[k];
      const Eigen::Vector3d d = p - object.joint.point;
      if ((d - d.dot(object.joint.axis) * object.joint.axis).norm() > 30.0) continue;
      ++total;
      right += labels[i][k] == truth;
    }
  }
  const double pivot_accuracy = static_cast<double>(right) / total;
  std::cout << "pliers label accuracy from the true part poses: " << accuracy << ", within 30 mm of the axis "
            << pivot_accuracy << " (" << total << " points)\n";
  EXPECT_GE(accuracy, 0.97);
  EXPECT_GE(pivot_accuracy, 0.915);
}

TEST(MotionSegmenter, NoJointMotionGivesNoMovingPart) {
  // The object is repositioned between scans (different self-occlusion) but the door stays.
  Session s = make_session({30.0, 30.0, 30.0});
  const segmentation::MotionSegmenter segmenter(s.geometry, s.scale, 2);
  const auto labels = segmenter.label_from_base_alignment(s.T_ref_from_base);
  std::size_t moving = 0, total = 0;
  for (const auto& l : labels) {
    moving += std::count(l.begin(), l.end(), segmentation::kMoving);
    total += l.size();
  }
  EXPECT_LT(static_cast<double>(moving) / total, 0.01);
}

}  // namespace

// Background planes against the simulator's labels: the table under each builtin object
// (label 3) is found and masked, the objects' own faces are not (no table: no background).
struct BackgroundScore {
  std::size_t table = 0, table_found = 0, object = 0, object_masked = 0;
};
BackgroundScore background_score(const std::string& name, const sim::ScanPlan& scene, int seed,
                                 sim::SensorKind sensor = sim::SensorKind::laser) {
  const sim::ArticulatedObject object = sim::builtin_object(name);
  sim::ScanPlan plan = scene;
  plan.joint_values = sim::default_joint_values(object, 4);
  plan.seed = seed;
  sim::PinholeCamera camera;
  camera.width = 240;
  camera.height = 180;
  const sim::SensorSetup setup = sim::default_sensor_setup(object, plan, camera, 0.0, sensor);
  const sim::ScanSession session = sim::simulate_session(object, setup, plan, true, true);
  BackgroundScore score;
  for (const auto& scan : session.scans) {
    const auto& points = scan.cloud.points;
    const auto geometry = registration::estimate_local_geometry(points);
    const double inlier_distance =
        std::max(4.0 * geometry.noise_sigma, 0.5 * registration::estimate_point_spacing(points));
    const segmentation::Background background = segmentation::find_background_planes(points, inlier_distance);
    for (std::size_t k = 0; k < points.size(); ++k) {
      const int label = scan.cloud.labels[k];
      if (label == sim::kLabelTable) score.table++, score.table_found += background.mask[k];
      if (label == sim::kLabelBase || label == sim::kLabelMoving) score.object++, score.object_masked += background.mask[k];
    }
  }
  return score;
}

// The scores of the three builtin objects x seeds 1 and 2 in `scene`, each and summed.
struct BackgroundScores {
  std::vector<std::pair<std::string, BackgroundScore>> each;
  BackgroundScore total;
};
BackgroundScores background_scores(const sim::ScanPlan& scene, sim::SensorKind sensor) {
  BackgroundScores scores;
  for (const std::string name : {"pliers", "laptop", "cabinet"})
    for (int seed : {1, 2}) {
      const BackgroundScore s = background_score(name, scene, seed, sensor);
      scores.each.emplace_back(name + " seed " + std::to_string(seed), s);
      BackgroundScore& t = scores.total;
      t.table += s.table, t.table_found += s.table_found, t.object += s.object, t.object_masked += s.object_masked;
    }
  return scores;
}

TEST(BackgroundPlanes, TableUnderEachObjectFoundAndTheObjectKept) {
  for (const std::string name : {"pliers", "laptop", "cabinet"}) {
    sim::ScanPlan on_table;
    on_table.table = on_table.reposition = true;
    const BackgroundScore s = background_score(name, on_table, 3);
    ASSERT_GT(s.table, 0u) << name;
    EXPECT_GT(s.table_found, 0.95 * s.table) << name << ": " << s.table_found << " of " << s.table;
    // Only the object's points within the inlier distance of the table (its bottom rim).
    EXPECT_LT(s.object_masked, 0.02 * s.object) << name << ": " << s.object_masked << " of " << s.object;
  }
}

TEST(BackgroundPlanes, NoneOnAnIsolatedObject) {
  // The laptop's base under its screen and the cabinet's faces are planes too, with the rest of
  // the object in front of them or behind them; neither surrounds the object's shadow. (The
  // laptop's base surrounds the shadow of its own edges: seed 1, not repositioned, took it for a
  // table while its screen was left out of its test as a plane too.)
  for (const std::string name : {"pliers", "laptop", "cabinet"})
    for (int seed : {1, 2, 5})
      for (bool reposition : {false, true}) {
        sim::ScanPlan isolated;
        isolated.reposition = reposition;
        const BackgroundScore s = background_score(name, isolated, seed);
        EXPECT_EQ(s.object_masked, 0u) << name << " seed " << seed << (reposition ? " repositioned" : "") << ": "
                                       << s.object_masked << " of " << s.object;
      }
  // Under depth-camera noise, over the three objects and two seeds: at most 0.5% of the object
  // (0 under structured light, 0.4% under ToF; before the plane's noise tail and the size of the
  // object in front were allowed for, 3.4% under ToF: faces of the pliers and the laptop).
  for (const sim::SensorKind sensor : {sim::SensorKind::structured_light, sim::SensorKind::tof}) {
    const BackgroundScore total = background_scores(sim::ScanPlan{}, sensor).total;
    EXPECT_LT(total.object_masked, 0.005 * total.object) << sim::sensor_kind_name(sensor) << ": "
                                                         << total.object_masked << " of " << total.object;
  }
}

// A hand-held camera carried around the object in a room (floor and two walls): under each
// sensor's noise, over the three objects and two seeds, at least 90% of the room's points are
// found as background and at most 2% of the object's are taken for it (before the footprint
// test, a wall the object casts no shadow on failed and took the floor with it: 0 to 50% found).
// The room's points missed are those of a wall the camera sees from behind once carried past
// its end, which the object is not in front of.
TEST(BackgroundPlanes, FloorAndWallsSeenByAHandHeldCamera) {
  sim::ScanPlan room;
  room.floor = room.walls = room.handheld = true;
  for (const sim::SensorKind sensor :
       {sim::SensorKind::laser, sim::SensorKind::structured_light, sim::SensorKind::tof}) {
    const BackgroundScores scores = background_scores(room, sensor);
    for (const auto& [set, s] : scores.each) ASSERT_GT(s.table, 0u) << set;
    const BackgroundScore& total = scores.total;
    const std::string kind = sim::sensor_kind_name(sensor);
    EXPECT_GT(total.table_found, 0.9 * total.table) << kind << ": " << total.table_found << " of " << total.table;
    EXPECT_LT(total.object_masked, 0.02 * total.object) << kind << ": " << total.object_masked << " of " << total.object;
  }
}
