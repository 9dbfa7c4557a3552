#include "deepig/nn/adam.h"

#include <cmath>

namespace deepig::nn {

// Mirrors torch.optim.Adam's single-tensor update (torch/optim/adam.py):
//   bias_correction1 = 1 - b1^t, step_size = lr / bias_correction1
//   denom = sqrt(v) / sqrt(1 - b2^t) + eps;  p -= step_size * m / denom
namespace {

template <bool kCopy>
void AdamLoop(size_t n, float b2, float one_minus_b1, float one_minus_b2, float step_size,
              float bc2_sqrt, float eps, float* m, float* v, float* params, const float* grads,
              float* params_copy) {
  for (size_t i = 0; i < n; ++i) {
    const float g = grads[i];
    m[i] += one_minus_b1 * (g - m[i]);  // torch: exp_avg.lerp_(grad, 1 - beta1)
    v[i] = b2 * v[i] + one_minus_b2 * g * g;
    const float p = params[i] + (-step_size * m[i]) / (std::sqrt(v[i]) / bc2_sqrt + eps);
    params[i] = p;
    if constexpr (kCopy) params_copy[i] = p;
  }
}

}  // namespace

void AdamState::Step(const AdamConfig& config, float* params, const float* grads,
                     float* params_copy) {
  ++step_;
  const double t = static_cast<double>(step_);
  const float b2 = static_cast<float>(config.beta2);
  const float one_minus_b1 = static_cast<float>(1.0 - config.beta1);
  const float one_minus_b2 = static_cast<float>(1.0 - config.beta2);
  const float step_size = static_cast<float>(config.lr / (1.0 - std::pow(config.beta1, t)));
  const float bc2_sqrt = static_cast<float>(std::sqrt(1.0 - std::pow(config.beta2, t)));
  const float eps = static_cast<float>(config.eps);
  const size_t n = m_.size();
  if (params_copy != nullptr) {
    AdamLoop<true>(n, b2, one_minus_b1, one_minus_b2, step_size, bc2_sqrt, eps, m_.data(),
                   v_.data(), params, grads, params_copy);
  } else {
    AdamLoop<false>(n, b2, one_minus_b1, one_minus_b2, step_size, bc2_sqrt, eps, m_.data(),
                    v_.data(), params, grads, nullptr);
  }
}

template <typename T>
double SumOfSquares(const T* v, size_t n) {
  // Eight partial sums (in double): one running sum would be a chain of n dependent
  // additions, which the compiler may not reorder or vectorise.
  constexpr size_t kLanes = 8;
  double lanes[kLanes] = {};
  size_t i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (size_t j = 0; j < kLanes; ++j) {
      lanes[j] += static_cast<double>(v[i + j]) * static_cast<double>(v[i + j]);
    }
  }
  for (; i < n; ++i) lanes[0] += static_cast<double>(v[i]) * static_cast<double>(v[i]);
  double sq = 0.0;
  for (double l : lanes) sq += l;
  return sq;
}

template <typename T>
T ClipGradNorm(T* grads, size_t n, T max_norm) {
  const double norm = std::sqrt(SumOfSquares(grads, n));
  ClipGradToNorm(grads, n, norm, max_norm);
  return static_cast<T>(norm);
}

template <typename T>
void ClipGradToNorm(T* grads, size_t n, double norm, T max_norm) {
  // torch: clip_coef = max_norm / (norm + 1e-6), applied when it is below 1.
  const double coef = static_cast<double>(max_norm) / (norm + 1e-6);
  if (coef < 1.0) {
    const T c = static_cast<T>(coef);
    for (size_t k = 0; k < n; ++k) grads[k] *= c;
  }
}

template double SumOfSquares<float>(const float*, size_t);
template double SumOfSquares<double>(const double*, size_t);
template float ClipGradNorm<float>(float*, size_t, float);
template double ClipGradNorm<double>(double*, size_t, double);
template void ClipGradToNorm<float>(float*, size_t, double, float);
template void ClipGradToNorm<double>(double*, size_t, double, double);

}  // namespace deepig::nn
