// The MR-A3C actor-critic network (paper Sec. IV-D, Fig. 4), identical to the classic
// PyTorch A3C "ActorCritic" (ikostrikov/pytorch-a3c):
//   4 x [conv 32 filters 3x3, stride 2, padding 1, ELU] on 1 x H x W (42 x 42 -> 3 x 3)
//   -> flatten (32 * 3 * 3 = 288) -> LSTMCell(288, 256)
//   -> critic_linear Linear(256, 1) (value), actor_linear Linear(256, 4) (policy logits).
// Parameters live in one flat buffer with named views whose names, shapes and order
// are those of the PyTorch module's named_parameters(), so weights move between the two
// without translation:
//   conv1.weight (32,1,3,3) conv1.bias (32) ... conv4.weight (32,32,3,3) conv4.bias (32)
//   lstm.weight_ih (1024,288) lstm.weight_hh (1024,256) lstm.bias_ih (1024) lstm.bias_hh (1024)
//   critic_linear.weight (1,256) critic_linear.bias (1)
//   actor_linear.weight (4,256) actor_linear.bias (4)
// LSTM gate order is PyTorch's (input, forget, cell, output).
//
// The sizes above are ActorCriticConfig's defaults; the trainer makes the LSTM's (hidden)
// an option (docs/training.md, "Network size").
//
// Every layer has an explicit forward and backward (see layers.h); this class chains
// them over a batch of robots for one time step. Backward through time is the caller's
// loop over steps (a3c_loss.h computes the per-step output gradients).
#ifndef DEEPIG_NN_ACTOR_CRITIC_H_
#define DEEPIG_NN_ACTOR_CRITIC_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "deepig/common/aligned.h"

namespace deepig::nn {

struct ActorCriticConfig {
  int in_height = 42;
  int in_width = 42;
  int channels = 32;
  int conv_layers = 4;
  int hidden = 256;
  int actions = 4;
};

// A named view into the flat parameter buffer.
struct ParamSpec {
  std::string name;
  std::vector<int> shape;
  size_t offset = 0;
  size_t size = 0;
};

class ActorCriticLayout {
 public:
  explicit ActorCriticLayout(const ActorCriticConfig& config = {});
  const ActorCriticConfig& config() const { return config_; }
  const std::vector<ParamSpec>& params() const { return params_; }
  size_t num_params() const { return num_params_; }
  // Spatial size after conv layer k (k = 0 is the input): 42, 21, 11, 6, 3.
  int conv_height(int k) const { return conv_h_[static_cast<size_t>(k)]; }
  int conv_width(int k) const { return conv_w_[static_cast<size_t>(k)]; }
  int feature_size() const;  // channels * conv_height(L) * conv_width(L) = 288
  // Throws std::out_of_range for an unknown name.
  const ParamSpec& Find(const std::string& name) const;
  // A fingerprint of names and shapes: checkpoints of another architecture mismatch.
  uint64_t Signature() const;

 private:
  ActorCriticConfig config_;
  std::vector<ParamSpec> params_;
  size_t num_params_ = 0;
  std::vector<int> conv_h_, conv_w_;
};

// What the layout of the padded activation buffers depends on. Their borders must stay
// zero, so a buffer laid out for one geometry is cleared before another uses it.
struct PaddedGeometry {
  int in_height = 0, in_width = 0, channels = 0, conv_layers = 0;
  static PaddedGeometry Of(const ActorCriticConfig& c) {
    return {c.in_height, c.in_width, c.channels, c.conv_layers};
  }
  bool operator==(const PaddedGeometry& o) const {
    return in_height == o.in_height && in_width == o.in_width && channels == o.channels &&
           conv_layers == o.conv_layers;
  }
  bool operator!=(const PaddedGeometry& o) const { return !(*this == o); }
};

// Scratch that Forward keeps for Backward (activations of one step of one batch).
// Allocated once by ActorCritic::NewCache(max_batch); Forward and Backward then allocate
// nothing themselves, except what Eigen's products in the linear heads may allocate for
// their packing panels at large batches (above EIGEN_STACK_ALLOCATION_LIMIT, 128 KiB; the
// LSTM's products no longer go through Eigen). One cache per step of a rollout (BPTT
// keeps them all).
template <typename T>
struct ActorCriticCache {
  PaddedGeometry geometry;  // the network geometry its buffers are laid out for
  int max_batch = 0;
  int batch = 0;         // robots of the step stored by the last Forward
  AlignedVector<T> obs;  // [batch][H + 2][W + 2], zero border (padded NHWC, conv3x3s2.h)
  // act[k]: output of conv layer k + 1 after its ELU, padded NHWC [batch][h + 2][w + 2]
  // [channels] with a zero border. act[0] stays empty when there are several conv layers:
  // the first layer's output, the largest, is recomputed from obs by the backward.
  std::vector<AlignedVector<T>> act;
  AlignedVector<T> features;              // [batch][feature_size] (the flattened last conv output)
  AlignedVector<T> h_in, c_in;            // [batch][hidden], the step's input state
  AlignedVector<T> gates;                 // [batch][4 hidden] after the nonlinearities (i, f, g, o)
  AlignedVector<T> c_out, tanh_c, h_out;  // [batch][hidden]
};

// Weights rearranged for the kernels, made by ActorCritic::Pack from one parameter
// vector: the convolutions' (conv3x3s2.h; layer k's forward layout at
// conv_forward[conv_offsets[k]], its backward layout at conv_backward[conv_offsets[k]])
// and the LSTM's as packed GEMM operands (packed_gemm.h): W_hh for the backward of the
// state and, with lstm_panels, W_ih^T and W_hh^T for the forward. Without them the
// forward's LSTM product reads W_ih and W_hh where they lie (dot_gemm.h): as fast for up
// to about 8 robots, where the 2.2 MB of weights stream from memory either way, and
// nothing to pack (the trainer packs once per rollout); the panels win for larger batches
// (a batch of 32 twice as fast), where the product is bound by arithmetic.
template <typename T>
struct PackedWeights {
  AlignedVector<T> conv_forward, conv_backward;
  std::vector<size_t> conv_offsets;
  AlignedVector<T> lstm_ih, lstm_hh, lstm_hh_back;
  bool lstm_panels = false;  // lstm_ih and lstm_hh hold this pack's weights
};

template <typename T>
class ActorCritic {
 public:
  explicit ActorCritic(const ActorCriticConfig& config = {});
  ~ActorCritic();
  const ActorCriticLayout& layout() const { return layout_; }
  size_t num_params() const { return layout_.num_params(); }
  int hidden() const { return layout_.config().hidden; }
  int actions() const { return layout_.config().actions; }

  // The reference initialisation: conv/linear weights U(+-sqrt(6 / (fan_in + fan_out)))
  // with PyTorch's fan definitions for that init (conv: fan_in = in*3*3, fan_out =
  // out*3*3), biases 0; actor_linear rows normal then scaled to norm 0.01,
  // critic_linear rows to norm 1.0; LSTM weights U(+-1/sqrt(hidden)) (PyTorch's default),
  // LSTM biases 0. Deterministic in `seed`.
  void Initialize(uint64_t seed, T* params) const;

  // Allocates a cache for batches of up to max_batch robots.
  std::unique_ptr<ActorCriticCache<T>> NewCache(int max_batch) const;

  // One step for `batch` robots (row-major): obs batch x H x W, h and c batch x hidden.
  // Writes value[batch], log_probs[batch x actions] (log-softmax of the logits),
  // h_out, c_out [batch x hidden] (h_out, c_out may alias h, c). With a cache (batch <=
  // its max_batch, else std::invalid_argument), stores what Backward needs; with
  // cache == nullptr (acting), uses per-thread scratch that grows once to the largest
  // batch seen. Does not allocate otherwise; thread-safe for distinct caches.
  // `pack` holds Pack(params) (callers that run many steps with one parameter vector
  // pack once); nullptr packs per call.
  void Forward(const T* params, int batch, const T* obs, const T* h, const T* c, T* value,
               T* log_probs, T* h_out, T* c_out, ActorCriticCache<T>* cache,
               const PackedWeights<T>* pack = nullptr) const;

  // Backward of the step stored in `cache`: given dL/dvalue [batch], dL/dlogits
  // [batch x actions] and the gradients flowing into this step's outputs dh_out, dc_out
  // [batch x hidden] (zero for the last step of a rollout), adds dL/dparams into
  // grads and writes dL/dh, dL/dc of this step's inputs (for the previous step).
  // dh_out / dc_out may be nullptr (zero) and may alias dh / dc, so one pair of buffers
  // can carry the state gradient backwards through time. dh, dc may be nullptr (not
  // needed at t = 0). Uses per-thread scratch (grown once, like Forward's).
  void Backward(const T* params, const ActorCriticCache<T>& cache, const T* dvalue,
                const T* dlogits, const T* dh_out, const T* dc_out, T* grads, T* dh, T* dc,
                const PackedWeights<T>* pack = nullptr) const;

  // Backward through time over a whole rollout, the same as calling Backward for steps
  // t = steps - 1 .. 0 with the state gradient carried from each call into the next, but
  // with the parameter gradients of the LSTM and the input gradients of the LSTM's
  // features each computed as one product over all steps. caches[t] holds step t's
  // Forward (step t + 1's input state being step t's output state), all of one batch;
  // dvalue [steps][batch], dlogits [steps][batch][actions]; dh_out, dc_out: the gradient
  // into the last step's output state (nullptr: zero); dh, dc (nullptr: not needed)
  // receive the gradient with respect to the first step's input state. With accumulate
  // (the default) dL/dparams is added into grads, as Backward does; without, grads is
  // overwritten (no need to zero it first). With grad_sq_norm, *grad_sq_norm receives the
  // squared L2 norm of all of grads after the call (for clipping without another pass over
  // the 2.2 MB: the LSTM weights' part comes from the products that write it).
  void BackwardRollout(const T* params, const ActorCriticCache<T>* const* caches, int steps,
                       const T* dvalue, const T* dlogits, const T* dh_out, const T* dc_out,
                       T* grads, T* dh, T* dc, const PackedWeights<T>* pack = nullptr,
                       bool accumulate = true, double* grad_sq_norm = nullptr) const;

  // Rearranges the weights of `params` for Forward / Backward; lstm_panels chooses the
  // forward's LSTM product (PackedWeights).
  void Pack(const T* params, PackedWeights<T>* pack, bool lstm_panels = true) const;

  // The largest batch for which Pack's callers should leave out the LSTM panels.
  static constexpr int kDotLstmMaxBatch = 8;

 private:
  ActorCriticLayout layout_;
};

extern template class ActorCritic<float>;
extern template class ActorCritic<double>;

}  // namespace deepig::nn

#endif  // DEEPIG_NN_ACTOR_CRITIC_H_
