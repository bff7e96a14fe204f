#pragma once
// Cramer-Rao bounds of a revolute joint observed through a pose sequence.
//
// Full SE(3) model (se3_residual.hpp: Gaussian rotation noise sigma_r per axis in B's frame,
// Gaussian translation noise sigma_t per coordinate): parameters la, lb (2 + 2 on the sphere),
// ca perpendicular to la (2), cb (3) and one joint angle per pose, model pose
// R_i = Rot(lb, phi_i) S(la, lb), t_i = cb - R_i ca. The Fisher information F = J^T J of the
// whitened residuals is computed by central differences, the joint angles are eliminated by
// the Schur complement and the inverse gives the bound on the covariance of the rest.
// Centers are bounded as the paper's protocol measures them: distance of the estimated center
// from the true axis line, with the along-axis freedom fixed as in paper_estimator.hpp (cb the
// axis point nearest the mean origin of A in B), i.e. the perpendicular 2-D displacement.
#include <vector>

#include "jointscan/estimation/revolute_joint.hpp"
#include "jointscan/estimation/se3_residual.hpp"

namespace jointscan {

// Lower bounds on the RMS errors of an unbiased estimator: axes in degrees, centers in input
// units (distance to the true axis line).
struct RevoluteBound {
  double axis_a_deg = 0, axis_b_deg = 0, center_a = 0, center_b = 0;
};

RevoluteBound revolute_crlb_se3(const RevoluteJoint& truth, const std::vector<double>& angles_rad,
                                const NoiseLevel& noise);

// The rotation-only bound (docs/estimator.md#error-bound) for the observed joint angles:
// E|d la|^2 >= 2 sigma_r^2 / (N (1 - Rbar^2)), Rbar = |mean_i exp(i phi_i)| (both axes; degrees).
double revolute_axis_crlb_rotation_only_deg(const std::vector<double>& angles_rad,
                                            double sigma_rotation_rad);

}  // namespace jointscan
