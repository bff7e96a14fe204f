#pragma once
// Each scan placed as one articulated object: its base pose and its joint value searched
// together against the other scans' points of both parts, the moving part following the base
// through the joint. Internal to the pipeline library (process.hpp, stage 6).
//
// Registered one part at a time, a scan can settle where a face of one part lies on a parallel
// face of the other part, or of the part's other side. A door closed flush in its frame
// registers with its outer face on the frame behind it (the base slid by the door's thickness);
// a door seen from outside registers onto its inside as the other scans saw it. Each such
// placement explains the scan's points, one part at a time, as well as the truth does. It
// does not explain them with both parts at once under the joint: the door cannot slide onto its
// other face, and a base slid off its place puts the door where the other scans saw through.
// So a placement (base pose B, joint value phi) is scored as
//   score(B, phi) = fraction of the scan's points p with B p on the base model or M(phi) B p on
//                   the moving part's model (M(phi) the joint motion, screw_motion of
//                   joint_refinement.hpp)
//                 - kSeenThroughWeight * (fraction of each model that the placement puts where
//                   the scan saw through it to something behind: ViewDepthMap free space),
// the models being the other scans' points of each part under their poses (leave-one-out).
// Hypotheses: the joint values within kJointSpanDeg of the current one, for the current base
// pose and for shifts of it along each principal direction of the scan's normals (a slide runs
// along a direction the surfaces fix weakly, and those are among them).
#include <Eigen/Geometry>
#include <vector>

#include "jointscan/pipeline/joint_refinement.hpp"
#include "jointscan/segmentation/motion_segmentation.hpp"
#include "scan_points.hpp"

namespace jointscan::pipeline {

// Places the scans under a revolute `joint` (reference frame; other families leave the poses as
// they are). First the moving part of each scan marked `off_joint` (one the joint
// does not explain) is put where the joint takes it from its base, at its current joint value;
// then up to `sweeps` sweeps over all scans move each scan to its best-scoring placement where
// that beats the best one with its current base pose by kMinGain, each scan scored against the
// others' latest poses. A scan marked `lost` (its moving part not found by the tracking: its
// moving pose may say nothing) has its joint value searched, in the first sweep, over the range
// the other scans span and kJointSpanDeg beyond; its best placement there replaces the current
// one where it scores kMinGain more.
// The results are moved back into the frame of scan `reference` (both its poses the identity).
// Returns how many placements changed.
int place_under_joint(const std::vector<Scan>& scans, const segmentation::ScanLabels& labels, int reference,
                      const ScrewJoint& joint, const std::vector<char>& off_joint, const std::vector<char>& lost,
                      double match_distance,
                      int threads, int sweeps, std::vector<Eigen::Isometry3d>* T_ref_from_base,
                      std::vector<Eigen::Isometry3d>* T_ref_from_moving);

}  // namespace jointscan::pipeline
