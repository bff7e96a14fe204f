#pragma once
// report.html: one self-contained page (three.js and the data inlined, nothing fetched) that
// shows a process result: both part meshes, the axis, a slider moving the joint through the
// observed range, each scan's points (toggled per scan, in the base part's frame, so that a
// scan's moving points meet the moving mesh at that scan's joint value) and a table per scan
// (joint value, fit RMS in noise sigmas, points per part, its warnings). Without a joint it
// says why and shows the scans. Large inputs are thinned to keep the file small: meshes by
// vertex clustering, scans by a regular stride (docs/report-html.md).
#include <string>
#include <utility>
#include <vector>

#include "jointscan/io/point_cloud.hpp"
#include "jointscan/pipeline/report.hpp"

namespace jointscan::pipeline {

// At most this many vertices (and twice as many faces) per part mesh, and scan points over all
// scans, in report.html: with three.js that bounds the file at about 12 MB for any input.
constexpr std::size_t kHtmlMeshVertices = 60000;
constexpr std::size_t kHtmlScanPoints = 300000;

// `labelled_scans`: each scan's points in its own frame with per-point part labels, by file
// name (labels/<scan>.ply); `base_mesh`, `moving_mesh` in the reference frame.
std::string report_html(const Report& report, const PointCloud& base_mesh, const PointCloud& moving_mesh,
                        const std::vector<std::pair<std::string, PointCloud>>& labelled_scans);

}  // namespace jointscan::pipeline
