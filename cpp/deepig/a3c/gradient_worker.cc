#include "deepig/a3c/gradient_worker.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "deepig/a3c/avoidance.h"
#include "deepig/a3c/imitation.h"
#include "deepig/a3c/policy.h"
#include "deepig/a3c/shield.h"
#include "deepig/nn/a3c_loss.h"
#include "deepig/nn/adam.h"
#include "deepig/nn/ppo_loss.h"

namespace deepig::a3c {

namespace {

// The validated config, with the loss's reward clip widened to the environment's
// collision penalty or the shield's, whichever is larger (nn::RewardMinFor).
TrainerConfig Validated(const TrainerConfig& config) {
  config.ValidateRollout();
  TrainerConfig out = config;
  out.hyper.reward_min =
      nn::RewardMinFor(std::max(config.env.collision_penalty, config.shield_penalty));
  return out;
}

}  // namespace

GradientWorker::GradientWorker(const TrainerConfig& config, int index)
    : config_(Validated(config)),
      model_(config.Net()),
      units_(config.units_per_thread),
      robots_(config.env.num_robots),
      batch_(units_ * robots_),
      hidden_(model_.hidden()),
      actions_(model_.actions()),
      plane_(static_cast<size_t>(config.env.obs_height) * config.env.obs_width),
      shield_rule_(ParseShieldRule(config_.shield_rule)),
      avoidance_rule_(ParseAvoidanceRule(config_.avoidance_rule)) {
  uint64_t s = config.seed * 0x9E3779B97F4A7C15ULL + static_cast<uint64_t>(index) + 1;
  rng_.Seed(SplitMix64(&s));
  for (int u = 0; u < units_; ++u) {
    Config c = config.env;
    uint64_t us =
        config.seed + 0x5851F42D4C957F2DULL * (static_cast<uint64_t>(index) * 65537 + u + 1);
    c.seed = SplitMix64(&us);
    worlds_.push_back(std::make_unique<World>(c));
    if (config.imitation_coef > 0 || config.teacher_value_coef > 0) {
      // The teacher's ties are broken by a stream of its own, so the worlds and the
      // sampled actions are those of a run without it.
      teachers_.push_back(
          MakeTeacher(config.imitation_teacher, c, SplitMix64(&us), config.teacher_samples));
    }
  }
  for (int t = 0; t < config.tmax; ++t) caches_.push_back(model_.NewCache(batch_));
  bootstrap_cache_ = model_.NewCache(batch_);
  for (const auto& cache : caches_) cache_ptrs_.push_back(cache.get());
  const size_t b = static_cast<size_t>(batch_), tm = static_cast<size_t>(config.tmax);
  params_.assign(model_.num_params(), 0.0f);
  grads_.assign(model_.num_params(), 0.0f);
  obs_.resize(b * plane_);
  h_.assign(b * hidden_, 0.0f);
  c_.assign(b * hidden_, 0.0f);
  h_next_.resize(b * hidden_);
  c_next_.resize(b * hidden_);
  values_.resize(tm * b);
  log_probs_.resize(tm * b * actions_);
  rewards_.resize(tm * b);
  dvalues_.resize(tm * b);
  dlogits_.resize(tm * b * actions_);
  actions_taken_.resize(tm * b);
  shielded_.resize(static_cast<size_t>(robots_));
  if (robots_ > 1) safe_.resize(tm * b * actions_);
  if (!teachers_.empty()) teacher_actions_.resize(tm * b);
  if (config.teacher_value_coef > 0) teacher_values_.resize(tm * b * actions_);
  bootstrap_.resize(b);
  step_logp_.resize(b * actions_);
  if (config.epochs > 1 || config.normalize_advantage) {
    if (config.epochs > 1) obs_steps_.resize(tm * b * plane_);
    h0_.resize(b * hidden_);
    c0_.resize(b * hidden_);
    old_log_probs_.resize(tm * b * actions_);
    returns_.resize(tm * b);
    advantages_.resize(tm * b);
  }
  ResetEpisodes();
}

void GradientWorker::SetParams(const float* params) {
  std::copy_n(params, params_.size(), params_.data());
}

void GradientWorker::ResetEpisodes() {
  for (auto& w : worlds_) w->Reset();
  std::fill(h_.begin(), h_.end(), 0.0f);
  std::fill(c_.begin(), c_.end(), 0.0f);
}

RolloutResult GradientWorker::Rollout() {
  const size_t b = static_cast<size_t>(batch_);
  int steps = 0, collisions = 0;
  bool done = false;
  // Up to kDotLstmMaxBatch robots the LSTM's forward runs on the weights in place, with
  // nothing packed for it (PackedWeights).
  model_.Pack(params_.data(), &pack_,
              /*lstm_panels=*/batch_ > nn::ActorCritic<float>::kDotLstmMaxBatch);
  const bool keep_obs = !obs_steps_.empty();
  if (!h0_.empty()) {
    std::copy(h_.begin(), h_.end(), h0_.begin());
    std::copy(c_.begin(), c_.end(), c0_.begin());
  }
  for (int t = 0; t < config_.tmax; ++t) {
    float* obs_t = keep_obs ? obs_steps_.data() + t * b * plane_ : obs_.data();
    for (int u = 0; u < units_; ++u) {
      worlds_[u]->RenderObservations(obs_t + static_cast<size_t>(u) * robots_ * plane_);
    }
    float* value_t = values_.data() + t * b;
    float* logp_t = log_probs_.data() + t * b * actions_;
    model_.Forward(params_.data(), batch_, obs_t, h_.data(), c_.data(), value_t, logp_t,
                   h_next_.data(), c_next_.data(), caches_[t].get(), &pack_);
    int* act_t = actions_taken_.data() + t * b;
    for (size_t k = 0; k < b; ++k) {
      act_t[k] = ChooseAction(logp_t + k * actions_, actions_, /*greedy=*/false, &rng_);
    }
    float* rew_t = rewards_.data() + t * b;
    for (int u = 0; u < units_; ++u) {
      World& w = *worlds_[u];
      const int* unit_actions = act_t + u * robots_;
      if (config_.shield) {
        // The world executes the shielded moves; the loss keeps the sampled ones.
        std::copy(unit_actions, unit_actions + robots_, shielded_.begin());
        ShieldActions(w.config(), w.positions(),
                      logp_t + static_cast<size_t>(u) * robots_ * actions_, actions_,
                      /*greedy=*/false, &rng_, shielded_.data(), shield_rule_);
        unit_actions = shielded_.data();
      }
      if (!teachers_.empty()) {
        // The teacher's moves from the state the robots see, before they move.
        const size_t at = t * b + static_cast<size_t>(u) * robots_;
        teachers_[u]->Act(
            w, teacher_actions_.data() + at,
            teacher_values_.empty() ? nullptr : teacher_values_.data() + at * actions_);
      }
      if (!safe_.empty()) {
        // Which moves are safe, from where the robots are before they move (and, by the
        // moves rule, where the others go).
        uint8_t* safe = safe_.data() + (t * b + static_cast<size_t>(u) * robots_) * actions_;
        for (int m = 0; m < robots_; ++m) {
          SafeMoves(w.config(), w.positions(), m, avoidance_rule_, unit_actions,
                    safe + m * actions_);
        }
      }
      w.Step(unit_actions);
      float* unit_rewards = rew_t + u * robots_;
      std::copy(w.rewards().begin(), w.rewards().end(), unit_rewards);
      if (config_.shield_penalty > 0) {
        // The robots the shield made give way pay for the collision they would have had.
        const float pay = -static_cast<float>(config_.shield_penalty);
        for (int m = 0; m < robots_; ++m) {
          if (shielded_[m] != act_t[u * robots_ + m]) {
            unit_rewards[m] = std::min(unit_rewards[m], pay);
          }
        }
      }
      for (uint8_t hit : w.collided()) collisions += hit ? 1 : 0;
    }
    h_.swap(h_next_);
    c_.swap(c_next_);
    ++steps;
    // Every unit of a worker starts together, so all truncate together.
    if (worlds_[0]->truncated()) {
      done = true;
      break;
    }
  }
  if (done) {
    std::fill(bootstrap_.begin(), bootstrap_.end(), 0.0f);
  } else {
    for (int u = 0; u < units_; ++u) {
      worlds_[u]->RenderObservations(obs_.data() + static_cast<size_t>(u) * robots_ * plane_);
    }
    model_.Forward(params_.data(), batch_, obs_.data(), h_.data(), c_.data(), bootstrap_.data(),
                   step_logp_.data(), h_next_.data(), c_next_.data(), bootstrap_cache_.get(),
                   &pack_);
  }
  RolloutResult result;
  last_steps_ = steps;
  result.collisions = collisions;
  if (h0_.empty()) {
    result.loss =
        nn::A3cLoss<float>(steps, batch_, actions_, values_.data(), log_probs_.data(),
                           actions_taken_.data(), rewards_.data(), bootstrap_.data(), config_.hyper,
                           dvalues_.data(), dlogits_.data(), &result.stats);
    Backward(&result);
  } else {
    // The targets come once from the values of the parameters that collected the rollout.
    nn::A3cTargets<float>(steps, batch_, values_.data(), rewards_.data(), bootstrap_.data(),
                          config_.hyper, returns_.data(), advantages_.data());
    std::copy_n(log_probs_.data(), static_cast<size_t>(steps) * b * actions_,
                old_log_probs_.data());
    PpoGradient(&result);
  }
  result.agent_steps = steps * batch_;
  if (done) {
    result.episodes = units_;
    ResetEpisodes();
  }
  return result;
}

void GradientWorker::AddAvoidance(RolloutResult* result) {
  const size_t n = static_cast<size_t>(last_steps_) * batch_;
  double total = 0.0, unsafe = 0.0;
  for (size_t k = 0; k < n; ++k) {
    const size_t off = k * actions_;
    unsafe += UnsafeMass(log_probs_.data() + off, safe_.data() + off, actions_);
    if (config_.avoidance_coef > 0) {
      total += AvoidanceTerm(log_probs_.data() + off, safe_.data() + off, actions_,
                             config_.avoidance_coef, dlogits_.data() + off);
    }
  }
  result->unsafe_mass = unsafe;
  result->avoidance = total;
  result->loss += total;
}

void GradientWorker::AddImitation(RolloutResult* result) {
  const size_t n = static_cast<size_t>(last_steps_) * batch_;
  double total = 0.0, prob = 0.0;
  for (size_t k = 0; k < n; ++k) {
    const size_t off = k * actions_;
    const int teacher = teacher_actions_[k];
    if (config_.imitation_coef > 0) {
      // ImitationTerm checks the teacher's action before it is read here.
      total += ImitationTerm(log_probs_.data() + off, teacher, actions_, config_.imitation_coef,
                             dlogits_.data() + off);
    } else if (teacher < 0 || teacher >= actions_) {
      throw std::out_of_range("teacher action " + std::to_string(teacher) + " is not a move");
    }
    if (!teacher_values_.empty()) {
      total += TeacherValueTerm(log_probs_.data() + off, teacher_values_.data() + off, actions_,
                                config_.teacher_value_coef, dlogits_.data() + off);
    }
    prob += std::exp(static_cast<double>(log_probs_[off + teacher]));
  }
  result->imitation = total;
  result->teacher_prob = prob;
  result->loss += total;
}

void GradientWorker::Backward(RolloutResult* result) {
  if (!safe_.empty()) AddAvoidance(result);
  if (!teachers_.empty()) AddImitation(result);
  double sq_norm = 0.0;
  model_.BackwardRollout(params_.data(), cache_ptrs_.data(), last_steps_, dvalues_.data(),
                         dlogits_.data(), nullptr, nullptr, grads_.data(), nullptr, nullptr, &pack_,
                         /*accumulate=*/false, &sq_norm);
  const double norm = std::sqrt(sq_norm);
  nn::ClipGradToNorm<float>(grads_.data(), grads_.size(), norm,
                            static_cast<float>(config_.max_grad_norm));
  result->grad_norm = norm;
}

void GradientWorker::PpoGradient(RolloutResult* result) {
  nn::PpoHyper ppo;
  ppo.clip = config_.clip_ratio;
  ppo.normalize = config_.normalize_advantage;
  result->loss = nn::PpoLoss<float>(
      last_steps_, batch_, actions_, values_.data(), log_probs_.data(), old_log_probs_.data(),
      actions_taken_.data(), returns_.data(), advantages_.data(), rewards_.data(), config_.hyper,
      ppo, dvalues_.data(), dlogits_.data(), &result->stats);
  Backward(result);
}

RolloutResult GradientWorker::Reepoch() {
  if (obs_steps_.empty() || last_steps_ == 0) {
    throw std::logic_error("Reepoch needs epochs > 1 and a rollout first");
  }
  const size_t b = static_cast<size_t>(batch_);
  model_.Pack(params_.data(), &pack_,
              /*lstm_panels=*/batch_ > nn::ActorCritic<float>::kDotLstmMaxBatch);
  // The forward of the stored rollout from its first state, with the current parameters.
  std::copy(h0_.begin(), h0_.end(), h_next_.begin());
  std::copy(c0_.begin(), c0_.end(), c_next_.begin());
  for (int t = 0; t < last_steps_; ++t) {
    model_.Forward(params_.data(), batch_, obs_steps_.data() + t * b * plane_, h_next_.data(),
                   c_next_.data(), values_.data() + t * b, log_probs_.data() + t * b * actions_,
                   h_next_.data(), c_next_.data(), caches_[t].get(), &pack_);
  }
  RolloutResult result;
  PpoGradient(&result);
  return result;
}

}  // namespace deepig::a3c
