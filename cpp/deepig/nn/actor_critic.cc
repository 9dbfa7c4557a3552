#include "deepig/nn/actor_critic.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "deepig/common/rng.h"
#include "deepig/nn/adam.h"
#include "deepig/nn/conv3x3s2.h"
#include "deepig/nn/dot_gemm.h"
#include "deepig/nn/layers.h"
#include "deepig/nn/packed_gemm.h"
#include "deepig/nn/row_gemm.h"

namespace deepig::nn {

namespace {

size_t Product(const std::vector<int>& shape) {
  size_t n = 1;
  for (int d : shape) n *= static_cast<size_t>(d);
  return n;
}

template <typename V>
void Grow(V* v, size_t n) {
  if (v->size() < n) v->resize(n);
}

// Every tensor's index into ActorCriticLayout::params(), by name, in the constructor's
// order: the conv layers' weight and bias, then the LSTM's and the heads' tensors
// (ActorCriticLayout's constructor checks these against the names).
struct Heads {
  size_t lstm_w_ih, lstm_w_hh, lstm_b_ih, lstm_b_hh;
  size_t critic_w, critic_b, actor_w, actor_b;
};
struct ParamIndex {
  static size_t ConvWeight(int k) { return 2 * static_cast<size_t>(k); }
  static size_t ConvBias(int k) { return 2 * static_cast<size_t>(k) + 1; }
  static Heads After(int layers) {
    const size_t b = 2 * static_cast<size_t>(layers);
    return {b, b + 1, b + 2, b + 3, b + 4, b + 5, b + 6, b + 7};
  }
};

PaddedConvShape LayerShape(const ActorCriticLayout& layout, int k, int batch) {
  const auto& cfg = layout.config();
  PaddedConvShape s;
  s.batch = batch;
  s.in_ch = k == 0 ? 1 : cfg.channels;
  s.out_ch = cfg.channels;
  s.in_h = layout.conv_height(k);
  s.in_w = layout.conv_width(k);
  return s;
}

// Elements per row of a rollout-wide buffer of rows of n that RowGemm streams as its b
// operand: n, plus one cache line when rows would lie a multiple of 512 bytes apart (the
// hidden state's 256 floats are 1 KiB): such rows map onto a few of L1's 64 sets, and a
// block of them no longer stays in L1 (dW_hh ran 12% slower unpadded).
template <typename T>
size_t RowStride(size_t n) {
  return (n * sizeof(T)) % 512 == 0 ? n + 64 / sizeof(T) : n;
}

// Samples per pass of the conv stack (forward and backward): their activations, about
// 110 KiB per sample for 42 x 42 inputs, stay in L2 from layer to layer.
constexpr int kConvChunk = 4;

// With more than one conv layer, the first layer's output lives only in the workspace,
// one chunk at a time (Forward writes it there, BackwardRollout recomputes it).
inline bool RecomputesFirstLayer(const ActorCriticConfig& cfg) { return cfg.conv_layers > 1; }

// Sizes a cache for `batch` robots (only ever grows). A cache laid out for another
// geometry is cleared first: its padded borders would not be zero in the new layout.
template <typename T>
void SizeCache(const ActorCriticLayout& layout, int batch, ActorCriticCache<T>* cache) {
  const auto& cfg = layout.config();
  if (cache->geometry != PaddedGeometry::Of(cfg)) {
    *cache = ActorCriticCache<T>();
    cache->geometry = PaddedGeometry::Of(cfg);
  }
  const size_t b = static_cast<size_t>(batch);
  const size_t hid = static_cast<size_t>(cfg.hidden);
  cache->max_batch = std::max(cache->max_batch, batch);
  Grow(&cache->obs, LayerShape(layout, 0, batch).in_size());
  if (cache->act.size() < static_cast<size_t>(cfg.conv_layers)) {
    cache->act.resize(static_cast<size_t>(cfg.conv_layers));
  }
  // The first layer's output (the largest activation, 63% of a step's) is not kept: the
  // backward recomputes it from the observation, chunk by chunk.
  for (int k = RecomputesFirstLayer(cfg) ? 1 : 0; k < cfg.conv_layers; ++k) {
    Grow(&cache->act[static_cast<size_t>(k)], LayerShape(layout, k, batch).out_size());
  }
  Grow(&cache->features, b * layout.feature_size());
  Grow(&cache->h_in, b * hid);
  Grow(&cache->c_in, b * hid);
  Grow(&cache->gates, 4 * b * hid);
  Grow(&cache->c_out, b * hid);
  Grow(&cache->tanh_c, b * hid);
  Grow(&cache->h_out, b * hid);
}

// Scratch shared by Forward and Backward calls of one thread.
template <typename T>
struct Workspace {
  AlignedVector<T> conv_scratch;
  AlignedVector<T> conv_dweight;  // the conv layers' weight gradients, [out][tap][in] each
  AlignedVector<T> dh_cur, dc_cur, dc_prev, dh_total;  // [batch][hidden]
  // Whole-rollout buffers of BackwardRollout, [steps * batch][...].
  AlignedVector<T> dgates, dgates_t, dfeatures, features, h_in;
  AlignedVector<T> dbias;        // [4 hidden]
  AlignedVector<T> da, da_prev;  // padded activation gradients
  // One chunk's first-layer output (padded, zero border) for first_geometry.
  AlignedVector<T> first;
  PaddedGeometry first_geometry;
  PackedWeights<T> pack;       // the per-call packing when the caller passes none
  ActorCriticCache<T> acting;  // Forward's cache when the caller passes none

  // For batches of `batch` robots and rollouts of `steps` steps.
  void Size(const ActorCriticLayout& layout, int batch, int steps = 1) {
    const auto& cfg = layout.config();
    const size_t b = static_cast<size_t>(batch);
    const size_t rows = b * static_cast<size_t>(steps);
    const size_t hid = static_cast<size_t>(cfg.hidden);
    size_t scratch = 0, act_size = 0;
    for (int k = 0; k < cfg.conv_layers; ++k) {
      const PaddedConvShape s = LayerShape(layout, k, std::min(batch, kConvChunk));
      scratch = std::max(scratch, s.backward_scratch_size());
      act_size = std::max({act_size, s.in_size(), s.out_size()});
    }
    Grow(&conv_scratch, scratch);
    for (auto* v : {&dh_cur, &dc_cur, &dc_prev, &dh_total}) Grow(v, b * hid);
    Grow(&dgates, 4 * rows * hid);
    Grow(&dgates_t, 4 * rows * hid);
    Grow(&dfeatures, rows * layout.feature_size());
    Grow(&features, rows * layout.feature_size());
    Grow(&h_in, rows * RowStride<T>(hid));
    Grow(&dbias, 4 * hid);
    Grow(&da, act_size);
    Grow(&da_prev, act_size);
    if (first_geometry != PaddedGeometry::Of(cfg)) {
      first.assign(first.size(), T(0));  // the border lies elsewhere in another geometry
      first_geometry = PaddedGeometry::Of(cfg);
    }
    Grow(&first, LayerShape(layout, 0, std::min(batch, kConvChunk)).out_size());
  }
};

template <typename T>
Workspace<T>& ThreadWorkspace() {
  thread_local Workspace<T> ws;
  return ws;
}

uint64_t Fnv1a(uint64_t h, const std::string& s) {
  for (unsigned char ch : s) {
    h ^= ch;
    h *= 0x100000001B3ULL;
  }
  return h;
}

}  // namespace

// -----------------------------------------------------------------------------------------
ActorCriticLayout::ActorCriticLayout(const ActorCriticConfig& config) : config_(config) {
  const auto& c = config_;
  if (c.in_height < 1 || c.in_width < 1 || c.channels < 1 || c.conv_layers < 1 || c.hidden < 1 ||
      c.actions < 1) {
    throw std::invalid_argument(
        "ActorCriticConfig: in_height, in_width, channels, conv_layers, hidden and actions "
        "must all be positive");
  }
  conv_h_.push_back(c.in_height);
  conv_w_.push_back(c.in_width);
  for (int k = 0; k < c.conv_layers; ++k) {
    // 3x3, stride 2, padding 1: out = (in - 1) / 2 + 1.
    conv_h_.push_back((conv_h_.back() - 1) / 2 + 1);
    conv_w_.push_back((conv_w_.back() - 1) / 2 + 1);
  }
  auto add = [this](const std::string& name, std::vector<int> shape) {
    ParamSpec p;
    p.name = name;
    p.size = Product(shape);
    p.shape = std::move(shape);
    p.offset = num_params_;
    num_params_ += p.size;
    params_.push_back(std::move(p));
  };
  for (int k = 0; k < c.conv_layers; ++k) {
    const std::string name = "conv" + std::to_string(k + 1);
    add(name + ".weight", {c.channels, k == 0 ? 1 : c.channels, 3, 3});
    add(name + ".bias", {c.channels});
  }
  add("lstm.weight_ih", {4 * c.hidden, feature_size()});
  add("lstm.weight_hh", {4 * c.hidden, c.hidden});
  add("lstm.bias_ih", {4 * c.hidden});
  add("lstm.bias_hh", {4 * c.hidden});
  add("critic_linear.weight", {1, c.hidden});
  add("critic_linear.bias", {1});
  add("actor_linear.weight", {c.actions, c.hidden});
  add("actor_linear.bias", {c.actions});
  // The kernels address tensors through ParamIndex: its names and this order agree.
  const Heads h = ParamIndex::After(c.conv_layers);
  const std::pair<size_t, const char*> named[] = {{h.lstm_w_ih, "lstm.weight_ih"},
                                                  {h.lstm_w_hh, "lstm.weight_hh"},
                                                  {h.lstm_b_ih, "lstm.bias_ih"},
                                                  {h.lstm_b_hh, "lstm.bias_hh"},
                                                  {h.critic_w, "critic_linear.weight"},
                                                  {h.critic_b, "critic_linear.bias"},
                                                  {h.actor_w, "actor_linear.weight"},
                                                  {h.actor_b, "actor_linear.bias"},
                                                  {ParamIndex::ConvWeight(0), "conv1.weight"},
                                                  {ParamIndex::ConvBias(0), "conv1.bias"}};
  for (const auto& [index, name] : named) {
    if (params_[index].name != name) throw std::logic_error("ParamIndex disagrees with the layout");
  }
}

int ActorCriticLayout::feature_size() const {
  return config_.channels * conv_height(config_.conv_layers) * conv_width(config_.conv_layers);
}

const ParamSpec& ActorCriticLayout::Find(const std::string& name) const {
  for (const auto& p : params_) {
    if (p.name == name) return p;
  }
  throw std::out_of_range("ActorCriticLayout: no parameter named '" + name + "'");
}

uint64_t ActorCriticLayout::Signature() const {
  uint64_t h = 0xCBF29CE484222325ULL;
  for (const auto& p : params_) {
    std::string s = p.name + "(";
    for (int d : p.shape) s += std::to_string(d) + ",";
    s += ");";
    h = Fnv1a(h, s);
  }
  return h;
}

// -----------------------------------------------------------------------------------------
template <typename T>
ActorCritic<T>::ActorCritic(const ActorCriticConfig& config) : layout_(config) {}

template <typename T>
ActorCritic<T>::~ActorCritic() = default;

template <typename T>
void ActorCritic<T>::Initialize(uint64_t seed, T* params) const {
  const auto& cfg = layout_.config();
  Rng master(seed);
  for (const auto& p : layout_.params()) {
    Rng rng(master.NextU64());  // one stream per tensor
    T* w = params + p.offset;
    const bool is_bias = p.shape.size() == 1;
    if (is_bias) {
      std::fill(w, w + p.size, T(0));
    } else if (p.name.rfind("conv", 0) == 0) {
      // ikostrikov weights_init: fan_in = in * kh * kw, fan_out = out * kh * kw.
      const double fan_in = static_cast<double>(p.shape[1]) * p.shape[2] * p.shape[3];
      const double fan_out = static_cast<double>(p.shape[0]) * p.shape[2] * p.shape[3];
      const double bound = std::sqrt(6.0 / (fan_in + fan_out));
      for (size_t i = 0; i < p.size; ++i) w[i] = static_cast<T>(rng.Uniform(-bound, bound));
    } else if (p.name.rfind("lstm.", 0) == 0) {
      // PyTorch's LSTMCell default, which weights_init leaves in place.
      const double bound = 1.0 / std::sqrt(static_cast<double>(cfg.hidden));
      for (size_t i = 0; i < p.size; ++i) w[i] = static_cast<T>(rng.Uniform(-bound, bound));
    } else {
      // normalized_columns_initializer: N(0, 1) rows scaled to norm `std`.
      const double norm_target = p.name.rfind("actor_linear", 0) == 0 ? 0.01 : 1.0;
      const size_t rows = static_cast<size_t>(p.shape[0]);
      const size_t cols = static_cast<size_t>(p.shape[1]);
      std::vector<double> row(cols);
      for (size_t r = 0; r < rows; ++r) {
        double sq = 0.0;
        for (size_t j = 0; j < cols; ++j) {
          row[j] = rng.Normal();
          sq += row[j] * row[j];
        }
        const double scale = norm_target / std::sqrt(sq);
        for (size_t j = 0; j < cols; ++j) w[r * cols + j] = static_cast<T>(row[j] * scale);
      }
    }
  }
}

template <typename T>
std::unique_ptr<ActorCriticCache<T>> ActorCritic<T>::NewCache(int max_batch) const {
  if (max_batch < 1) throw std::invalid_argument("ActorCritic::NewCache: max_batch must be >= 1");
  auto cache = std::make_unique<ActorCriticCache<T>>();
  SizeCache(layout_, max_batch, cache.get());
  return cache;
}

template <typename T>
void ActorCritic<T>::Pack(const T* params, PackedWeights<T>* pack, bool lstm_panels) const {
  const auto& cfg = layout_.config();
  const auto& specs = layout_.params();
  pack->conv_offsets.assign(static_cast<size_t>(cfg.conv_layers) + 1, 0);
  for (int k = 0; k < cfg.conv_layers; ++k) {
    pack->conv_offsets[static_cast<size_t>(k) + 1] =
        pack->conv_offsets[static_cast<size_t>(k)] + LayerShape(layout_, k, 1).weight_size();
  }
  Grow(&pack->conv_forward, pack->conv_offsets.back());
  Grow(&pack->conv_backward, pack->conv_offsets.back());
  for (int k = 0; k < cfg.conv_layers; ++k) {
    const size_t o = pack->conv_offsets[static_cast<size_t>(k)];
    PackConv3x3S2Weights(LayerShape(layout_, k, 1),
                         params + specs[ParamIndex::ConvWeight(k)].offset,
                         pack->conv_forward.data() + o, pack->conv_backward.data() + o);
  }
  const int layers = cfg.conv_layers, hid = cfg.hidden, g4 = 4 * cfg.hidden;
  const T* w_hh = params + specs[ParamIndex::After(layers).lstm_w_hh].offset;
  const PackedShape hh_back{g4, hid};
  Grow(&pack->lstm_hh_back, hh_back.size());
  PackB(hh_back, w_hh, static_cast<size_t>(hid), /*transpose=*/false, pack->lstm_hh_back.data());
  pack->lstm_panels = lstm_panels;
  if (lstm_panels) {
    const int feat = layout_.feature_size();
    const T* w_ih = params + specs[ParamIndex::After(layers).lstm_w_ih].offset;
    const PackedShape ih{feat, g4}, hh{hid, g4};
    Grow(&pack->lstm_ih, ih.size());
    Grow(&pack->lstm_hh, hh.size());
    PackB(ih, w_ih, static_cast<size_t>(feat), /*transpose=*/true, pack->lstm_ih.data());
    PackB(hh, w_hh, static_cast<size_t>(hid), /*transpose=*/true, pack->lstm_hh.data());
  }
}

template <typename T>
void ActorCritic<T>::Forward(const T* params, int batch, const T* obs, const T* h, const T* c,
                             T* value, T* log_probs, T* h_out, T* c_out, ActorCriticCache<T>* cache,
                             const PackedWeights<T>* pack) const {
  const auto& cfg = layout_.config();
  const auto& specs = layout_.params();
  Workspace<T>& ws = ThreadWorkspace<T>();
  ws.Size(layout_, batch);
  if (cache == nullptr) {
    cache = &ws.acting;
    SizeCache(layout_, batch, cache);
  } else if (cache->geometry != PaddedGeometry::Of(cfg)) {
    throw std::invalid_argument(
        "ActorCritic::Forward: the cache was made by a network of another "
        "geometry (NewCache of this network makes one)");
  } else if (batch > cache->max_batch) {
    throw std::invalid_argument("ActorCritic::Forward: batch " + std::to_string(batch) +
                                " exceeds the cache's max_batch " +
                                std::to_string(cache->max_batch));
  }
  if (pack == nullptr) {
    Pack(params, &ws.pack);
    pack = &ws.pack;
  }
  cache->batch = batch;

  // The observations into the interior of the padded first-layer input (its border
  // stays zero: nothing writes it).
  const int ih = cfg.in_height, iw = cfg.in_width;
  for (int b = 0; b < batch; ++b) {
    for (int y = 0; y < ih; ++y) {
      const T* src = obs + (static_cast<size_t>(b) * ih + y) * iw;
      std::copy(src, src + iw,
                cache->obs.data() + (static_cast<size_t>(b) * (ih + 2) + y + 1) * (iw + 2) + 1);
    }
  }

  // The conv stack a few samples at a time, all layers of a chunk before the next chunk:
  // a chunk's activations stay in L2 from one layer to the next.
  const int layers = cfg.conv_layers;
  for (int b0 = 0; b0 < batch; b0 += kConvChunk) {
    const int nb = std::min(kConvChunk, batch - b0);
    const T* conv_in = cache->obs.data() + b0 * LayerShape(layout_, 0, 1).in_size();
    for (int k = 0; k < layers; ++k) {
      const PaddedConvShape s = LayerShape(layout_, k, nb);
      T* out = k == 0 && RecomputesFirstLayer(cfg) ? ws.first.data()
                                                   : cache->act[static_cast<size_t>(k)].data() +
                                                         b0 * LayerShape(layout_, k, 1).out_size();
      Conv3x3S2EluForward(s, conv_in,
                          pack->conv_forward.data() + pack->conv_offsets[static_cast<size_t>(k)],
                          params + specs[ParamIndex::ConvBias(k)].offset, out);
      conv_in = out;
    }
  }
  const T* conv_in = cache->act[static_cast<size_t>(layers) - 1].data();
  // Flatten the interior of the padded [B][h + 2][w + 2][C] into [B][C * h * w]
  // (PyTorch's view(-1, C * h * w) of NCHW).
  const int ch = cfg.channels;
  const int fh = layout_.conv_height(layers), fw = layout_.conv_width(layers);
  const size_t feat = layout_.feature_size();
  for (int b = 0; b < batch; ++b) {
    T* f = cache->features.data() + b * feat;
    for (int y = 0; y < fh; ++y) {
      for (int x = 0; x < fw; ++x) {
        const T* px =
            conv_in + ((static_cast<size_t>(b) * (fh + 2) + y + 1) * (fw + 2) + x + 1) * ch;
        for (int ci = 0; ci < ch; ++ci) f[(static_cast<size_t>(ci) * fh + y) * fw + x] = px[ci];
      }
    }
  }

  const int hid = cfg.hidden;
  const size_t state = static_cast<size_t>(batch) * hid;
  std::copy(h, h + state, cache->h_in.begin());
  std::copy(c, c + state, cache->c_in.begin());
  // z = x W_ih^T + h W_hh^T, on the packed panels or on the weights where they lie
  // (PackedWeights), then the cell's pointwise part.
  const int g4 = 4 * hid;
  if (pack->lstm_panels) {
    PackedGemm(PackedShape{static_cast<int>(feat), g4}, batch, cache->features.data(), feat,
               pack->lstm_ih.data(), cache->gates.data(), static_cast<size_t>(g4), false);
    PackedGemm(PackedShape{hid, g4}, batch, cache->h_in.data(), static_cast<size_t>(hid),
               pack->lstm_hh.data(), cache->gates.data(), static_cast<size_t>(g4), true);
  } else {
    DotGemm<T>(
        batch, g4,
        {cache->features.data(), feat, params + specs[ParamIndex::After(layers).lstm_w_ih].offset,
         feat, static_cast<int>(feat)},
        {cache->h_in.data(), static_cast<size_t>(hid),
         params + specs[ParamIndex::After(layers).lstm_w_hh].offset, static_cast<size_t>(hid), hid},
        cache->gates.data(), static_cast<size_t>(g4), false);
  }
  LstmCellPointwiseForward(
      batch, hid, cache->c_in.data(), params + specs[ParamIndex::After(layers).lstm_b_ih].offset,
      params + specs[ParamIndex::After(layers).lstm_b_hh].offset, cache->gates.data(),
      cache->h_out.data(), cache->c_out.data(), cache->tanh_c.data());
  std::copy(cache->h_out.begin(), cache->h_out.begin() + state, h_out);
  std::copy(cache->c_out.begin(), cache->c_out.begin() + state, c_out);

  LinearForward(batch, hid, 1, cache->h_out.data(),
                params + specs[ParamIndex::After(layers).critic_w].offset,
                params + specs[ParamIndex::After(layers).critic_b].offset, value);
  LinearForward(batch, hid, cfg.actions, cache->h_out.data(),
                params + specs[ParamIndex::After(layers).actor_w].offset,
                params + specs[ParamIndex::After(layers).actor_b].offset, log_probs);
  LogSoftmaxForward(batch, cfg.actions, log_probs, log_probs);
}

template <typename T>
void ActorCritic<T>::Backward(const T* params, const ActorCriticCache<T>& cache, const T* dvalue,
                              const T* dlogits, const T* dh_out, const T* dc_out, T* grads, T* dh,
                              T* dc, const PackedWeights<T>* pack) const {
  const ActorCriticCache<T>* one = &cache;
  BackwardRollout(params, &one, 1, dvalue, dlogits, dh_out, dc_out, grads, dh, dc, pack);
}

template <typename T>
void ActorCritic<T>::BackwardRollout(const T* params, const ActorCriticCache<T>* const* caches,
                                     int steps, const T* dvalue, const T* dlogits, const T* dh_out,
                                     const T* dc_out, T* grads, T* dh, T* dc,
                                     const PackedWeights<T>* pack, bool accumulate,
                                     double* grad_sq_norm) const {
  if (steps < 1) {
    if (!accumulate) std::fill(grads, grads + layout_.num_params(), T(0));
    if (grad_sq_norm != nullptr) *grad_sq_norm = SumOfSquares(grads, layout_.num_params());
    return;
  }
  const auto& cfg = layout_.config();
  const auto& specs = layout_.params();
  const int batch = caches[0]->batch;
  for (int t = 1; t < steps; ++t) {
    if (caches[t]->batch != batch) {
      throw std::invalid_argument("ActorCritic::BackwardRollout: every step needs the same batch");
    }
  }
  const int layers = cfg.conv_layers;
  const int hid = cfg.hidden, g4 = 4 * hid, na = cfg.actions;
  const size_t state = static_cast<size_t>(batch) * hid;
  const int rows = steps * batch;
  Workspace<T>& ws = ThreadWorkspace<T>();
  ws.Size(layout_, batch, steps);
  if (pack == nullptr) {
    Pack(params, &ws.pack);
    pack = &ws.pack;
  }
  auto p = [&](size_t i) { return params + specs[i].offset; };
  auto g = [&](size_t i) { return grads + specs[i].offset; };
  const int feat = layout_.feature_size();
  const size_t ld_h = RowStride<T>(static_cast<size_t>(hid));  // ws.h_in's rows
  // The LSTM's two weight matrices (96% of the parameters, adjacent) are written by their
  // products below; the rest of grads lies before and after them.
  T* const lstm_w_begin = g(ParamIndex::After(layers).lstm_w_ih);
  T* const lstm_w_end =
      g(ParamIndex::After(layers).lstm_w_hh) + specs[ParamIndex::After(layers).lstm_w_hh].size;
  T* const grads_end = grads + layout_.num_params();
  if (!accumulate) {
    // The rest is accumulated into, so it starts from zero.
    std::fill(grads, lstm_w_begin, T(0));
    std::fill(lstm_w_end, grads_end, T(0));
  }

  // Backward through time: heads and the LSTM's pointwise part step by step, the state
  // gradient dh = dz W_hh carried from step to step; dz of every step kept for the
  // products below.
  T* dh_cur = ws.dh_cur.data();
  T* dc_cur = ws.dc_cur.data();
  if (dh_out != nullptr) {
    std::copy(dh_out, dh_out + state, dh_cur);
  } else {
    std::fill(dh_cur, dh_cur + state, T(0));
  }
  if (dc_out != nullptr) {
    std::copy(dc_out, dc_out + state, dc_cur);
  } else {
    std::fill(dc_cur, dc_cur + state, T(0));
  }
  for (int t = steps - 1; t >= 0; --t) {
    const ActorCriticCache<T>& cache = *caches[t];
    T* dh_total = ws.dh_total.data();
    std::copy(dh_cur, dh_cur + state, dh_total);
    const T* dv = dvalue + static_cast<size_t>(t) * batch;
    const T* dl = dlogits + static_cast<size_t>(t) * batch * na;
    LinearBackward(batch, hid, 1, cache.h_out.data(), p(ParamIndex::After(layers).critic_w), dv,
                   g(ParamIndex::After(layers).critic_w), g(ParamIndex::After(layers).critic_b),
                   dh_total);
    LinearBackward(batch, hid, na, cache.h_out.data(), p(ParamIndex::After(layers).actor_w), dl,
                   g(ParamIndex::After(layers).actor_w), g(ParamIndex::After(layers).actor_b),
                   dh_total);
    T* dz = ws.dgates.data() + static_cast<size_t>(t) * batch * g4;
    T* dc_prev = ws.dc_prev.data();
    std::fill(dc_prev, dc_prev + state, T(0));
    LstmCellPointwiseBackward(batch, hid, cache.c_in.data(), cache.gates.data(),
                              cache.tanh_c.data(), dh_total, dc_cur, dc_prev, dz);
    PackedGemm(PackedShape{g4, hid}, batch, dz, static_cast<size_t>(g4), pack->lstm_hh_back.data(),
               dh_cur, static_cast<size_t>(hid), false);
    std::swap(ws.dc_cur, ws.dc_prev);
    dc_cur = ws.dc_cur.data();
    std::copy(cache.features.begin(), cache.features.begin() + static_cast<size_t>(batch) * feat,
              ws.features.begin() + static_cast<size_t>(t) * batch * feat);
    for (int b = 0; b < batch; ++b) {
      const auto row = cache.h_in.begin() + static_cast<size_t>(b) * hid;
      std::copy(row, row + hid, ws.h_in.begin() + (static_cast<size_t>(t) * batch + b) * ld_h);
    }
  }
  if (dh != nullptr) std::copy(dh_cur, dh_cur + state, dh);
  if (dc != nullptr) std::copy(dc_cur, dc_cur + state, dc);

  // The LSTM's parameter gradients and the features' gradient, each one product over all
  // steps x robots: dW_ih = dz^T features, dW_hh = dz^T h_in (on dz transposed once),
  // dfeatures = dz W_ih.
  T* dz_t = ws.dgates_t.data();
  TransposeMatrix(rows, g4, ws.dgates.data(), static_cast<size_t>(g4), dz_t,
                  static_cast<size_t>(rows));
  // (Nothing else writes these two: their squares are taken as the products store them.)
  double lstm_sq = 0.0;
  double* sq = grad_sq_norm != nullptr ? &lstm_sq : nullptr;
  RowGemm(g4, feat, rows, dz_t, static_cast<size_t>(rows), ws.features.data(),
          static_cast<size_t>(feat), g(ParamIndex::After(layers).lstm_w_ih),
          static_cast<size_t>(feat), accumulate, sq);
  RowGemm(g4, hid, rows, dz_t, static_cast<size_t>(rows), ws.h_in.data(), ld_h,
          g(ParamIndex::After(layers).lstm_w_hh), static_cast<size_t>(hid), accumulate, sq);
  // Both LSTM biases get the column sums of dz.
  T* dbias = ws.dbias.data();
  std::fill(dbias, dbias + g4, T(0));
  AddColumnSums(rows, g4, ws.dgates.data(), dbias);
  T* db_ih = g(ParamIndex::After(layers).lstm_b_ih);
  T* db_hh = g(ParamIndex::After(layers).lstm_b_hh);
  for (int j = 0; j < g4; ++j) {
    db_ih[j] += dbias[j];
    db_hh[j] += dbias[j];
  }
  RowGemm(rows, feat, g4, ws.dgates.data(), static_cast<size_t>(g4),
          p(ParamIndex::After(layers).lstm_w_ih), static_cast<size_t>(feat), ws.dfeatures.data(),
          static_cast<size_t>(feat), false);

  // The conv stack of each step (no recurrence: any order), its weight gradients summed
  // over the rollout in the kernels' layout and converted once at the end.
  Grow(&ws.conv_dweight, pack->conv_offsets.back());
  std::fill(ws.conv_dweight.begin(), ws.conv_dweight.begin() + pack->conv_offsets.back(), T(0));
  const int ch = cfg.channels;
  const int fh = layout_.conv_height(layers), fw = layout_.conv_width(layers);
  for (int t = 0; t < steps; ++t) {
    const ActorCriticCache<T>& cache = *caches[t];
    for (int b0 = 0; b0 < batch; b0 += kConvChunk) {  // chunks of samples, as in Forward
      const int nb = std::min(kConvChunk, batch - b0);
      // Un-flatten [B][C * h * w] into the interior of the padded last activation's
      // gradient.
      T* da = ws.da.data();
      for (int b = 0; b < nb; ++b) {
        const T* f = ws.dfeatures.data() + (static_cast<size_t>(t) * batch + b0 + b) * feat;
        for (int y = 0; y < fh; ++y) {
          for (int x = 0; x < fw; ++x) {
            T* px = da + ((static_cast<size_t>(b) * (fh + 2) + y + 1) * (fw + 2) + x + 1) * ch;
            for (int ci = 0; ci < ch; ++ci) {
              px[ci] = f[(static_cast<size_t>(ci) * fh + y) * fw + x];
            }
          }
        }
      }
      // The first layer's output again (Forward did not keep it), bit for bit the same.
      const T* obs = cache.obs.data() + b0 * LayerShape(layout_, 0, 1).in_size();
      if (RecomputesFirstLayer(cfg)) {
        Conv3x3S2EluForward(LayerShape(layout_, 0, nb), obs, pack->conv_forward.data(),
                            p(ParamIndex::ConvBias(0)), ws.first.data());
      }
      // Layer k's output for this chunk.
      auto act = [&](int k) -> const T* {
        if (k == 0 && RecomputesFirstLayer(cfg)) return ws.first.data();
        return cache.act[static_cast<size_t>(k)].data() + b0 * LayerShape(layout_, k, 1).out_size();
      };
      // Last layer first; da holds dL/d(output of layer k) in its interior.
      T* da_prev = ws.da_prev.data();
      for (int k = layers - 1; k >= 0; --k) {
        const PaddedConvShape s = LayerShape(layout_, k, nb);
        const T* in = k == 0 ? obs : act(k - 1);
        const T* out = act(k);
        T* din = k > 0 ? da_prev : nullptr;  // overwritten: no zeroing
        const size_t wo = pack->conv_offsets[static_cast<size_t>(k)];
        Conv3x3S2EluBackward(s, in, out, da, pack->conv_backward.data() + wo,
                             ws.conv_dweight.data() + wo, g(ParamIndex::ConvBias(k)), din,
                             ws.conv_scratch.data());
        std::swap(da, da_prev);
      }
    }
  }
  for (int k = 0; k < layers; ++k) {
    AddConv3x3S2WeightGrad(LayerShape(layout_, k, 1),
                           ws.conv_dweight.data() + pack->conv_offsets[static_cast<size_t>(k)],
                           g(ParamIndex::ConvWeight(k)));
  }
  if (grad_sq_norm != nullptr) {
    *grad_sq_norm = lstm_sq + SumOfSquares(grads, static_cast<size_t>(lstm_w_begin - grads)) +
                    SumOfSquares(lstm_w_end, static_cast<size_t>(grads_end - lstm_w_end));
  }
}

template class ActorCritic<float>;
template class ActorCritic<double>;

}  // namespace deepig::nn
