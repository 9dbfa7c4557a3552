// Adam (Kingma & Ba) with torch.optim.Adam's update, Table I's hyperparameters, and
// statistics shared by every worker (MR-A3C's shared optimiser):
//   m = b1 m + (1 - b1) g;  v = b2 v + (1 - b2) g^2;  t += 1
//   p -= lr * (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps)
#ifndef DEEPIG_NN_ADAM_H_
#define DEEPIG_NN_ADAM_H_

#include <cstddef>
#include <cstdint>
#include <vector>

namespace deepig::nn {

struct AdamConfig {
  double lr = 1e-4;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
};

// Adam moments for a range [begin, end) of a flat parameter vector, with its own step
// count (so every parameter tensor can be updated under its own lock).
class AdamState {
 public:
  AdamState() = default;
  explicit AdamState(size_t size) : m_(size, 0.0f), v_(size, 0.0f) {}
  // Updates params[0..size) with grads[0..size); with params_copy, also writes the updated
  // parameters there (a worker's re-sync fused into the update: one pass over memory).
  void Step(const AdamConfig& config, float* params, const float* grads,
            float* params_copy = nullptr);
  int64_t step() const { return step_; }
  std::vector<float>& m() { return m_; }
  std::vector<float>& v() { return v_; }
  const std::vector<float>& m() const { return m_; }
  const std::vector<float>& v() const { return v_; }
  void set_step(int64_t s) { step_ = s; }

 private:
  std::vector<float> m_, v_;
  int64_t step_ = 0;
};

// sum_i v[i]^2 in double (eight partial sums, added in order at the end).
template <typename T>
double SumOfSquares(const T* v, size_t n);

// Scales grads in place so that their global L2 norm is at most max_norm (like
// torch.nn.utils.clip_grad_norm_, which multiplies by max_norm / (norm + 1e-6) when
// norm > max_norm); returns the norm before clipping.
template <typename T>
T ClipGradNorm(T* grads, size_t n, T max_norm);

// The scaling step of ClipGradNorm for a norm computed elsewhere (see
// ActorCritic::BackwardRollout's grad_sq_norm).
template <typename T>
void ClipGradToNorm(T* grads, size_t n, double norm, T max_norm);

}  // namespace deepig::nn

#endif  // DEEPIG_NN_ADAM_H_
