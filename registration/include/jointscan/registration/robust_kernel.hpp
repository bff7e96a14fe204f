#pragma once
// M-estimator weights for iteratively reweighted least squares (Wheeler & Ikeuchi's 3-D
// template matching uses the Lorentzian, i.e. Cauchy, kernel).
//
// For a residual r and scale sigma, u = r / (c * sigma) with the kernel's tuning constant c
// (chosen for 95% efficiency under Gaussian noise), the IRLS weight w(u) = psi(u) / u:
//   cauchy  (Lorentzian)  w = 1 / (1 + u^2)                       c = 2.3849
//   huber                 w = 1 for |u| <= 1, else 1 / |u|          c = 1.345
//   tukey   (biweight)    w = (1 - u^2)^2 for |u| < 1, else 0      c = 4.6851
//   welsch                w = exp(-u^2)                             c = 2.9846
#include <string>
#include <vector>

namespace jointscan::registration {

enum class RobustKernel { cauchy, huber, tukey, welsch };

// The IRLS weight in [0, 1] of residual `r` at scale `sigma` (> 0).
double robust_weight(RobustKernel kernel, double r, double sigma);

// The tuning constant c of `kernel` (see above).
double kernel_constant(RobustKernel kernel);

// "cauchy", "huber", "tukey", "welsch" (also "lorentzian" for cauchy); throws
// std::invalid_argument for anything else.
RobustKernel parse_robust_kernel(const std::string& name);

// Robust scale of residuals: 1.4826 * median(|r|) (the MAD about zero, consistent for the
// standard deviation of zero-mean Gaussian residuals). 0 for an empty input.
double mad_scale(std::vector<double> residuals);

}  // namespace jointscan::registration
