#pragma once
// Eigen values as JSON arrays, the one way every command writes them (report.json,
// ground_truth.json, `estimate --json`): a vector as [x, y, z], a transform as four rows of a
// row-major 4x4 homogeneous matrix.
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "jointscan/core/rotation.hpp"

namespace jointscan {

inline nlohmann::json json_vector(const Eigen::Vector3d& v) {
  return nlohmann::json::array({v.x(), v.y(), v.z()});
}

inline nlohmann::json json_matrix(const Eigen::Matrix4d& T) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r)
    rows.push_back(nlohmann::json::array({T(r, 0), T(r, 1), T(r, 2), T(r, 3)}));
  return rows;
}

inline nlohmann::json json_matrix(const RigidPose& pose) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = pose.R;
  T.topRightCorner<3, 1>() = pose.t;
  return json_matrix(T);
}

// The inverse of json_matrix: four rows of four numbers (throws nlohmann::json::exception if not).
inline Eigen::Matrix4d matrix_from_json(const nlohmann::json& rows) {
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = rows.at(r).at(c).get<double>();
  return T;
}

}  // namespace jointscan
