#include "deepig/a3c/global_network.h"

#include <algorithm>
#include <stdexcept>

namespace deepig::a3c {

GlobalNetwork::GlobalNetwork(const nn::ActorCriticLayout& layout, const std::vector<float>& initial,
                             const nn::AdamConfig& adam)
    : layout_(layout), adam_(adam), lr_(adam.lr), params_(initial) {
  if (initial.size() != layout.num_params()) {
    throw std::invalid_argument("initial parameters do not match the network layout");
  }
  for (const auto& spec : layout_.params()) {
    adam_states_.emplace_back(spec.size);
    locks_.push_back(std::make_unique<std::mutex>());
  }
}

void GlobalNetwork::CopyParams(float* out) const {
  const auto& specs = layout_.params();
  for (size_t k = 0; k < specs.size(); ++k) {
    std::lock_guard<std::mutex> lock(*locks_[k]);
    std::copy_n(params_.data() + specs[k].offset, specs[k].size, out + specs[k].offset);
  }
}

void GlobalNetwork::ApplyGradients(const float* grads, float* params_out) {
  const auto& specs = layout_.params();
  nn::AdamConfig adam = adam_;
  adam.lr = lr_.load(std::memory_order_relaxed);
  for (size_t k = 0; k < specs.size(); ++k) {
    std::lock_guard<std::mutex> lock(*locks_[k]);
    const size_t off = specs[k].offset;
    adam_states_[k].Step(adam, params_.data() + off, grads + off,
                         params_out != nullptr ? params_out + off : nullptr);
  }
  updates_.fetch_add(1, std::memory_order_relaxed);
}

GlobalNetwork::State GlobalNetwork::Snapshot() const {
  State s;
  const size_t n = num_params();
  s.params.resize(n);
  s.m.resize(n);
  s.v.resize(n);
  const auto& specs = layout_.params();
  for (size_t k = 0; k < specs.size(); ++k) {
    std::lock_guard<std::mutex> lock(*locks_[k]);
    const size_t off = specs[k].offset, len = specs[k].size;
    std::copy_n(params_.data() + off, len, s.params.data() + off);
    std::copy_n(adam_states_[k].m().data(), len, s.m.data() + off);
    std::copy_n(adam_states_[k].v().data(), len, s.v.data() + off);
    s.steps.push_back(adam_states_[k].step());
  }
  return s;
}

void GlobalNetwork::Restore(const State& s) {
  const auto& specs = layout_.params();
  if (s.params.size() != num_params() || s.m.size() != num_params() || s.v.size() != num_params() ||
      s.steps.size() != specs.size()) {
    throw std::invalid_argument("optimiser state does not match the network layout");
  }
  for (size_t k = 0; k < specs.size(); ++k) {
    std::lock_guard<std::mutex> lock(*locks_[k]);
    const size_t off = specs[k].offset, len = specs[k].size;
    std::copy_n(s.params.data() + off, len, params_.data() + off);
    std::copy_n(s.m.data() + off, len, adam_states_[k].m().data());
    std::copy_n(s.v.data() + off, len, adam_states_[k].v().data());
    adam_states_[k].set_step(s.steps[k]);
  }
}

Checkpoint GlobalNetwork::MakeCheckpoint(const nn::ActorCriticConfig& net, double wall_seconds,
                                         const std::string& metadata) const {
  const State s = Snapshot();
  Checkpoint ck;
  ck.net = net;
  ck.params = s.params;
  ck.has_optimizer = true;
  ck.adam_m = s.m;
  ck.adam_v = s.v;
  ck.adam_steps = s.steps;
  ck.updates = updates_.load();
  ck.env_steps = env_steps_.load();
  ck.episodes = episodes_.load();
  ck.wall_seconds = wall_seconds;
  ck.metadata = metadata;
  return ck;
}

void GlobalNetwork::RestoreCheckpoint(const Checkpoint& ck, const nn::ActorCriticConfig& net) {
  RequireNetwork(ck, net);
  State s;
  s.params = ck.params;
  if (ck.has_optimizer) {
    s.m = ck.adam_m;
    s.v = ck.adam_v;
    s.steps = ck.adam_steps;
  } else {
    s.m.assign(ck.params.size(), 0.0f);
    s.v.assign(ck.params.size(), 0.0f);
    s.steps.assign(layout_.params().size(), 0);
  }
  Restore(s);
  updates_.store(ck.updates);
  env_steps_.store(ck.env_steps);
  episodes_.store(ck.episodes);
}

}  // namespace deepig::a3c
