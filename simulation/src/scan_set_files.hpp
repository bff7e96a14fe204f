#pragma once
// The parts of a scan set's output shared by the simulator and the semi-real sets made from
// real scans (internal to the simulation library).
#include <cstdint>
#include <nlohmann/json.hpp>

#include "jointscan/simulation/scan_session.hpp"

namespace jointscan::sim {

// Sets session.axis_dir_ref and axis_point_ref from the reference scan (scan 0): the axis
// point nearest the centroid of its moving-part points (or of the moving mesh without any).
void set_reference_axis(ScanSession& session, const ArticulatedObject& object);

// ground_truth.json's object, joint, labels and per-scan entries (no sensor or plan).
nlohmann::json scan_set_ground_truth(const ScanSession& session, const ArticulatedObject& object);

// Writes the scans (when scanned), poses.txt (noise drawn from `seed`) and `gt` as
// ground_truth.json into output.dir, each file completely or not at all.
void write_scan_set(const ScanSession& session, const nlohmann::json& gt, std::uint64_t seed,
                    const SessionOutput& output);

}  // namespace jointscan::sim
