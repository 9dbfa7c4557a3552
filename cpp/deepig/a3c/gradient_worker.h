// The compute half of an MR-A3C worker (paper Fig. 5): K basic units (one environment
// with its N robots each; every robot keeps its own LSTM state and produces its own A3C
// loss) stepped in lockstep with one batched forward of all K x N robots per step, and a
// local copy of the actor-critic. One Rollout() runs tmax steps (or up to the episodes'
// end) with the local parameters, backpropagates the sum of the robots' losses through
// time and clips the gradient's global L2 norm to max_grad_norm; it applies nothing.
//
// RolloutWorker (the trainer's threads) pulls the local parameters from the
// GlobalNetwork, calls Rollout() and applies grads() with the shared Adam; the
// distributed trainer (python/deepig/distributed.py) does the same across processes, with
// a ParameterServer in another process. Both therefore compute the same loss, BPTT and
// clipping. Not thread-safe: one thread drives one worker.
#ifndef DEEPIG_A3C_GRADIENT_WORKER_H_
#define DEEPIG_A3C_GRADIENT_WORKER_H_

#include <memory>
#include <vector>

#include "deepig/a3c/avoidance.h"
#include "deepig/a3c/shield.h"
#include "deepig/a3c/trainer_config.h"
#include "deepig/common/rng.h"
#include "deepig/env/world.h"
#include "deepig/nn/a3c_loss.h"
#include "deepig/nn/actor_critic.h"
#include "deepig/plan/planner.h"

namespace deepig::a3c {

struct RolloutResult {
  int agent_steps = 0;     // steps x units x robots
  int episodes = 0;        // episodes that ended in this rollout (all units end together)
  double loss = 0.0;       // the summed A3C loss of every robot
  double grad_norm = 0.0;  // global L2 norm of the gradient before clipping
  int collisions = 0;      // robot-steps with a collision
  nn::A3cStats stats;      // the loss's terms summed over the rollout's robot-steps
  double avoidance = 0.0;  // the avoidance term summed (part of loss; avoidance.h)
  // pi's probability on unsafe moves (avoidance.h), summed over the robot-steps (0 with
  // one robot): how much the policy risks a collision.
  double unsafe_mass = 0.0;
  // With imitation_coef or teacher_value_coef > 0 (imitation.h): the teacher's terms
  // summed (part of loss), and pi's probability on the teacher's move summed over the
  // robot-steps (0 without a teacher).
  double imitation = 0.0;
  double teacher_prob = 0.0;
};

class GradientWorker {
 public:
  // The rollout options of `config` are validated (TrainerConfig::ValidateRollout);
  // `index` picks the worker's random streams (its environments' seeds and its action
  // sampling), exactly as the trainer's thread of that index. The local parameters start
  // at zero: set them before the first rollout.
  GradientWorker(const TrainerConfig& config, int index);

  const nn::ActorCriticLayout& layout() const { return model_.layout(); }
  size_t num_params() const { return model_.num_params(); }
  int units() const { return units_; }
  int robots() const { return robots_; }

  // The local copy the next rollout uses (num_params values).
  float* mutable_params() { return params_.data(); }
  const std::vector<float>& params() const { return params_; }
  void SetParams(const float* params);

  // One rollout and its clipped gradient (left in grads()). At an episode's end every
  // unit is reset (new fields, zero LSTM state) for the next rollout; otherwise the
  // LSTM state carries over (detached).
  RolloutResult Rollout();
  // With epochs > 1: the clipped gradient of the last rollout's PPO loss at the current
  // local parameters (re-running its forward from the rollout's first LSTM state), in
  // grads(); the result's agent_steps and episodes are 0 (counted by Rollout).
  RolloutResult Reepoch();
  int epochs() const { return config_.epochs; }
  const std::vector<float>& grads() const { return grads_; }

 private:
  void ResetEpisodes();
  // The PPO loss of the stored rollout for the log-probabilities and values in
  // log_probs_ / values_, backward, clipping; fills the result's loss, stats, grad_norm.
  void PpoGradient(RolloutResult* result);
  // The result's unsafe_mass and, with avoidance_coef > 0, the avoidance term's gradient
  // (avoidance.h) for the stored rollout's safe moves and log_probs_ added to dlogits_,
  // and the term to the result's loss.
  void AddAvoidance(RolloutResult* result);
  // With a teacher, the gradient of its terms (imitation.h: imitation_coef's on the stored
  // rollout's teacher moves, teacher_value_coef's on their values) for log_probs_ added to
  // dlogits_, the terms to the loss.
  void AddImitation(RolloutResult* result);
  void Backward(RolloutResult* result);

  TrainerConfig config_;
  nn::ActorCritic<float> model_;
  Rng rng_;
  int units_, robots_, batch_, hidden_, actions_;
  size_t plane_;
  std::vector<std::unique_ptr<World>> worlds_;
  std::vector<std::unique_ptr<nn::ActorCriticCache<float>>> caches_;  // one per step
  std::unique_ptr<nn::ActorCriticCache<float>> bootstrap_cache_;
  std::vector<float> params_, grads_;
  nn::PackedWeights<float> pack_;  // params_ packed for the kernels, per rollout
  std::vector<float> obs_, h_, c_, h_next_, c_next_;
  std::vector<float> values_, log_probs_, rewards_, bootstrap_, dvalues_, dlogits_;
  std::vector<float> step_logp_;
  // Several epochs: the rollout's observations [tmax][batch][H x W] (obs_ is one step's
  // slice), first LSTM state, behaviour log-probabilities, returns and advantages.
  std::vector<float> obs_steps_, h0_, c0_, old_log_probs_, returns_, advantages_;
  int last_steps_ = 0;
  std::vector<const nn::ActorCriticCache<float>*> cache_ptrs_;
  std::vector<int> actions_taken_;
  std::vector<uint8_t> safe_;                     // [tmax][batch][actions] with several robots
  std::vector<int> shielded_;                     // one unit's actions after the collision shield
  ShieldRule shield_rule_ = ShieldRule::kIntent;  // config_.shield_rule, parsed once
  AvoidanceRule avoidance_rule_ = AvoidanceRule::kReachable;  // config_.avoidance_rule
  // With imitation_coef or teacher_value_coef > 0: one teacher per unit and its moves
  // [tmax][batch]; with teacher_value_coef > 0 also their values [tmax][batch][actions].
  std::vector<std::unique_ptr<plan::Planner>> teachers_;
  std::vector<int> teacher_actions_;
  std::vector<double> teacher_values_;
};

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_GRADIENT_WORKER_H_
