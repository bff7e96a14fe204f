#include "jointscan/core/robust_kernel.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace jointscan {

double kernel_constant(RobustKernel kernel) {
  switch (kernel) {
    case RobustKernel::cauchy: return 2.3849;
    case RobustKernel::huber: return 1.345;
    case RobustKernel::tukey: return 4.6851;
    case RobustKernel::welsch: return 2.9846;
  }
  return 1.0;
}

double robust_weight(RobustKernel kernel, double r, double sigma) {
  const double scale = kernel_constant(kernel) * sigma;
  const double u = r / scale;
  const double u2 = u * u;
  switch (kernel) {
    case RobustKernel::cauchy: return CauchyKernel(scale).weight(r * r);
    case RobustKernel::huber: return std::abs(u) <= 1.0 ? 1.0 : 1.0 / std::abs(u);
    case RobustKernel::tukey: return u2 < 1.0 ? (1.0 - u2) * (1.0 - u2) : 0.0;
    case RobustKernel::welsch: return std::exp(-u2);
  }
  return 0.0;
}

RobustKernel parse_robust_kernel(const std::string& name) {
  if (name == "cauchy" || name == "lorentzian") return RobustKernel::cauchy;
  if (name == "huber") return RobustKernel::huber;
  if (name == "tukey") return RobustKernel::tukey;
  if (name == "welsch") return RobustKernel::welsch;
  throw std::invalid_argument("unknown robust kernel '" + name +
                              "' (cauchy, huber, tukey, welsch)");
}

double mad_scale(std::vector<double> residuals) {
  if (residuals.empty()) return 0.0;
  for (double& r : residuals) r = std::abs(r);
  auto mid = residuals.begin() + residuals.size() / 2;
  std::nth_element(residuals.begin(), mid, residuals.end());
  return 1.4826 * *mid;
}

}  // namespace jointscan
