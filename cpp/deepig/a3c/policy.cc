#include "deepig/a3c/policy.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace deepig::a3c {

int ChooseAction(const float* log_probs, int actions, bool greedy, Rng* rng) {
  if (greedy) return static_cast<int>(std::max_element(log_probs, log_probs + actions) - log_probs);
  const double u = rng->Uniform();
  double cumulative = 0.0;
  for (int a = 0; a < actions - 1; ++a) {
    cumulative += std::exp(static_cast<double>(log_probs[a]));
    if (u < cumulative) return a;
  }
  return actions - 1;
}

Policy::Policy(const nn::ActorCriticConfig& net, std::vector<float> params)
    : model_(net), params_(std::move(params)) {
  if (params_.size() != model_.num_params()) {
    throw std::invalid_argument("policy parameters (" + std::to_string(params_.size()) +
                                ") do not match the network (" +
                                std::to_string(model_.num_params()) + ")");
  }
  model_.Pack(params_.data(), &pack_);
}

void Policy::Act(int batch, const float* obs, float* h, float* c, bool greedy, Rng* rng,
                 int* actions, float* value, float* log_probs) const {
  if (batch <= 0) return;
  std::lock_guard<std::mutex> lock(mu_);
  const int hid = model_.hidden(), na = model_.actions();
  if (batch > capacity_) {
    capacity_ = batch;
    cache_ = model_.NewCache(batch);
    value_.resize(static_cast<size_t>(batch));
    log_probs_.resize(static_cast<size_t>(batch) * na);
    h_out_.resize(static_cast<size_t>(batch) * hid);
    c_out_.resize(static_cast<size_t>(batch) * hid);
  }
  model_.Forward(params_.data(), batch, obs, h, c, value_.data(), log_probs_.data(), h_out_.data(),
                 c_out_.data(), cache_.get(), &pack_);
  const size_t state = static_cast<size_t>(batch) * hid;
  std::copy_n(h_out_.data(), state, h);
  std::copy_n(c_out_.data(), state, c);
  for (int b = 0; b < batch; ++b) {
    actions[b] = ChooseAction(log_probs_.data() + static_cast<size_t>(b) * na, na, greedy, rng);
  }
  if (value) std::copy_n(value_.data(), batch, value);
  if (log_probs) std::copy_n(log_probs_.data(), static_cast<size_t>(batch) * na, log_probs);
}

}  // namespace deepig::a3c
