#pragma once
// Robust kernels (M-estimators), the one home of each: the Cauchy kernel of the least-squares
// solvers (the joint models' fits, the joint-constrained refinement) and the IRLS weights of
// the robust ICP (Wheeler & Ikeuchi's 3-D template matching uses the Lorentzian, i.e. Cauchy).
//
// The scale convention, for every kernel: a residual r is measured in units of the kernel's
// scale a (in the residual's units), u = r / a.
//
// Cauchy (Lorentzian) at scale a:
//   rho(r) = a^2 log(1 + r^2 / a^2)        ~ r^2 for |r| << a, logarithmic beyond
//   w(r)   = rho'(r) / (2 r) = 1 / (1 + r^2 / a^2)      the IRLS weight: 1 at 0, 1/2 at |r| = a
// so that minimising sum rho(r_i) by iteratively reweighted least squares minimises
// sum w_i r_i^2 with w_i from the last iterate (the gradient is exact).
//
// The ICP's kernels set a = c sigma for a noise scale sigma, with the kernel's tuning constant
// c (95% efficiency under Gaussian noise), and use the weight w(u):
//   cauchy  (Lorentzian)  w = 1 / (1 + u^2)                       c = 2.3849
//   huber                 w = 1 for |u| <= 1, else 1 / |u|          c = 1.345
//   tukey   (biweight)    w = (1 - u^2)^2 for |u| < 1, else 0      c = 4.6851
//   welsch                w = exp(-u^2)                             c = 2.9846
#include <cmath>
#include <string>
#include <vector>

namespace jointscan {

// The Cauchy kernel at scale a (> 0) above, as functions of the squared residual r^2 (what
// a least-squares solver has at hand).
class CauchyKernel {
 public:
  explicit CauchyKernel(double scale) : scale_squared_(scale * scale) {}
  double weight(double r_squared) const { return 1.0 / (1.0 + r_squared / scale_squared_); }
  double loss(double r_squared) const { return scale_squared_ * std::log1p(r_squared / scale_squared_); }

 private:
  double scale_squared_;
};

enum class RobustKernel { cauchy, huber, tukey, welsch };

// The IRLS weight in [0, 1] of residual `r` for a noise scale `sigma` (> 0): w(r / (c sigma)).
double robust_weight(RobustKernel kernel, double r, double sigma);

// The tuning constant c of `kernel` (see above).
double kernel_constant(RobustKernel kernel);

// "cauchy", "huber", "tukey", "welsch" (also "lorentzian" for cauchy); throws
// std::invalid_argument for anything else.
RobustKernel parse_robust_kernel(const std::string& name);

// Robust scale of residuals: 1.4826 * median(|r|) (the MAD about zero, consistent for the
// standard deviation of zero-mean Gaussian residuals). 0 for an empty input.
double mad_scale(std::vector<double> residuals);

}  // namespace jointscan
