#include "deepig/a3c/trainer_config.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "deepig/a3c/avoidance.h"
#include "deepig/a3c/imitation.h"
#include "deepig/a3c/lr_schedule.h"
#include "deepig/a3c/shield.h"
#include "deepig/env/vec_env.h"
#include "deepig/plan/box_posterior.h"

namespace deepig::a3c {

namespace {

[[noreturn]] void Fail(const std::string& field, const std::string& why) {
  throw std::invalid_argument("invalid trainer option '" + field + "': " + why);
}

// A number as %g writes it (1e-05, not std::to_string's 0.000010).
std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

void RequireInRange(const std::string& field, double v, double lo, double hi) {
  if (!std::isfinite(v) || v < lo || v > hi) {
    Fail(field, "must be in [" + Num(lo) + ", " + Num(hi) + "], got " + Num(v));
  }
}

// One thread's rollout: its environments plus, per robot-step, the observation and the
// network's stored activations (~24 floats per input pixel with 32 filters, in proportion
// to the filters) and LSTM state (~16 floats per LSTM unit: gates, cell and hidden state
// and their copies).
double RolloutBytes(const TrainerConfig& c) {
  const double plane = static_cast<double>(c.env.obs_height) * c.env.obs_width;
  const double per_step = plane * 4.0 * 24.0 * std::max(1.0, c.channels / 32.0) + 64.0 * c.hidden;
  return VecEnv::BytesNeeded(c.env, c.units_per_thread) +
         static_cast<double>(c.units_per_thread) * c.env.num_robots * (c.tmax + 1) * per_step;
}

}  // namespace

const std::vector<FieldSpec<TrainerConfig>>& TrainerConfig::Fields() {
  static const std::vector<FieldSpec<TrainerConfig>> fields = {
      DEEPIG_FIELD_AS(TrainerConfig, "gamma", hyper.gamma, "discount (Table I: 0.7)"),
      DEEPIG_FIELD_AS(TrainerConfig, "gae_lambda", hyper.gae_lambda, "GAE lambda (Table I: 1)"),
      DEEPIG_FIELD_AS(TrainerConfig, "value_coef", hyper.value_coef, "value-loss coefficient"),
      DEEPIG_FIELD_AS(TrainerConfig, "entropy_coef", hyper.entropy_coef,
                      "entropy-bonus coefficient"),
      DEEPIG_FIELD_AS(TrainerConfig, "reward_scale", hyper.reward_scale,
                      "the clipped reward is multiplied by it in the loss"),
      DEEPIG_FIELD_AS(TrainerConfig, "hidden", hidden, "LSTM size (paper: 256)"),
      DEEPIG_FIELD_AS(TrainerConfig, "channels", channels,
                      "convolution filters per layer (paper: 32)"),
      DEEPIG_FIELD_AS(TrainerConfig, "lr", adam.lr, "Adam learning rate"),
      DEEPIG_FIELD_AS(TrainerConfig, "lr_schedule", lr_schedule,
                      "the learning rate over a train() call: constant, linear or cosine"),
      DEEPIG_FIELD_AS(TrainerConfig, "lr_final", lr_final,
                      "the rate a linear or cosine schedule reaches at the budget's end"),
      DEEPIG_FIELD_AS(TrainerConfig, "beta1", adam.beta1, "Adam beta1"),
      DEEPIG_FIELD_AS(TrainerConfig, "beta2", adam.beta2, "Adam beta2"),
      DEEPIG_FIELD_AS(TrainerConfig, "eps", adam.eps, "Adam epsilon"),
      DEEPIG_FIELD_AS(TrainerConfig, "max_grad_norm", max_grad_norm, "gradient-norm clip"),
      DEEPIG_FIELD_AS(TrainerConfig, "tmax", tmax, "forward steps per rollout"),
      DEEPIG_FIELD_AS(TrainerConfig, "epochs", epochs,
                      "epochs per rollout (1: A3C; more: the clipped surrogate)"),
      DEEPIG_FIELD_AS(TrainerConfig, "clip_ratio", clip_ratio, "PPO ratio clip (epochs > 1)"),
      DEEPIG_FIELD_AS(TrainerConfig, "normalize_advantage", normalize_advantage,
                      "per-rollout advantage normalisation"),
      DEEPIG_FIELD_AS(TrainerConfig, "shield", shield,
                      "actions pass through the rank-order collision shield"),
      DEEPIG_FIELD_AS(TrainerConfig, "shield_penalty", shield_penalty,
                      "reward -shield_penalty for a sampled action the shield replaced"),
      DEEPIG_FIELD_AS(TrainerConfig, "shield_rule", shield_rule,
                      "the collision shield's rule: intent or positions"),
      DEEPIG_FIELD_AS(TrainerConfig, "avoidance_coef", avoidance_coef,
                      "weight of -log P(safe move) in the loss (learned avoidance)"),
      DEEPIG_FIELD_AS(TrainerConfig, "avoidance_rule", avoidance_rule,
                      "which moves learned avoidance counts safe: reachable or moves"),
      DEEPIG_FIELD_AS(TrainerConfig, "imitation_coef", imitation_coef,
                      "weight of -log pi(teacher's move) in the loss (teacher-guided training)"),
      DEEPIG_FIELD_AS(
          TrainerConfig, "imitation_teacher", imitation_teacher,
          "the planner imitation_coef imitates: oracle, posterior, meander, smart_random, "
          "random"),
      DEEPIG_FIELD_AS(TrainerConfig, "teacher_value_coef", teacher_value_coef,
                      "weight of the policy's regret under the teacher's move values"),
      DEEPIG_FIELD_AS(TrainerConfig, "teacher_samples", teacher_samples,
                      "fields the posterior teacher draws per decision"),
      DEEPIG_FIELD_AS(TrainerConfig, "threads", threads, "worker threads"),
      DEEPIG_FIELD_AS(TrainerConfig, "units_per_thread", units_per_thread,
                      "basic units (environments) per thread"),
      DEEPIG_FIELD_AS(TrainerConfig, "seed", seed, "network initialisation and exploration seed"),
      DEEPIG_FIELD_AS(TrainerConfig, "max_seconds", max_seconds,
                      "budget of one train() call in seconds (0: none)"),
      DEEPIG_FIELD_AS(TrainerConfig, "max_agent_steps", max_agent_steps,
                      "budget of one train() call in agent-steps (0: none)"),
      DEEPIG_FIELD_AS(TrainerConfig, "eval_interval_seconds", eval_interval_seconds,
                      "seconds between learning-curve rows"),
      DEEPIG_FIELD_AS(TrainerConfig, "eval_episodes", eval_episodes,
                      "held-out episodes per learning-curve row"),
      DEEPIG_FIELD_AS(TrainerConfig, "eval_greedy", eval_greedy,
                      "held-out evaluations act greedily"),
      DEEPIG_FIELD_AS(TrainerConfig, "curve_path", curve_path, "learning-curve CSV (empty: none)"),
      DEEPIG_FIELD_AS(TrainerConfig, "checkpoint_path", checkpoint_path,
                      "checkpoint file (empty: none)"),
      DEEPIG_FIELD_AS(TrainerConfig, "checkpoint_interval_seconds", checkpoint_interval_seconds,
                      "seconds between checkpoints"),
      DEEPIG_FIELD_AS(TrainerConfig, "metadata", metadata,
                      "text stored in checkpoints (JSON by convention)"),
  };
  return fields;
}

const std::vector<std::string>& TrainerConfig::RolloutOptionNames() {
  static const std::vector<std::string> names = {"units_per_thread",
                                                 "tmax",
                                                 "gamma",
                                                 "gae_lambda",
                                                 "value_coef",
                                                 "entropy_coef",
                                                 "max_grad_norm",
                                                 "reward_scale",
                                                 "shield",
                                                 "shield_penalty",
                                                 "shield_rule",
                                                 "avoidance_coef",
                                                 "avoidance_rule",
                                                 "imitation_coef",
                                                 "imitation_teacher",
                                                 "teacher_value_coef",
                                                 "teacher_samples",
                                                 "hidden",
                                                 "channels"};
  return names;
}

const std::vector<std::string>& TrainerConfig::AdamOptionNames() {
  static const std::vector<std::string> names = {"lr", "beta1", "beta2", "eps"};
  return names;
}

nn::ActorCriticConfig TrainerConfig::Net() const {
  nn::ActorCriticConfig net;
  net.in_height = env.obs_height;
  net.in_width = env.obs_width;
  net.hidden = hidden;
  net.channels = channels;
  return net;
}

void TrainerConfig::ValidateRollout() const {
  env.Validate();
  if (env.obs_height < 1 || env.obs_width < 1) Fail("env", "observation size must be positive");
  RequireInRange("gamma", hyper.gamma, 0.0, 1.0);
  RequireInRange("gae_lambda", hyper.gae_lambda, 0.0, 1.0);
  RequireInRange("value_coef", hyper.value_coef, 0.0, 1e6);
  RequireInRange("entropy_coef", hyper.entropy_coef, 0.0, 1e6);
  RequireInRange("reward_scale", hyper.reward_scale, 1e-6, 1e6);
  if (!(max_grad_norm > 0) || !std::isfinite(max_grad_norm)) Fail("max_grad_norm", "must be > 0");
  if (tmax < 1 || tmax > 10000) Fail("tmax", "must be in [1, 10000]");
  if (hidden < 1 || hidden > kMaxHidden) {
    Fail("hidden",
         "must be in [1, " + std::to_string(kMaxHidden) + "], got " + std::to_string(hidden));
  }
  if (channels < 1 || channels > kMaxChannels) {
    Fail("channels",
         "must be in [1, " + std::to_string(kMaxChannels) + "], got " + std::to_string(channels));
  }
  if (epochs < 1 || epochs > 100) Fail("epochs", "must be in [1, 100]");
  RequireInRange("clip_ratio", clip_ratio, 1e-6, 10.0);
  RequireInRange("shield_penalty", shield_penalty, 0.0, kMaxCollisionPenalty);
  if (shield_penalty > 0 && !shield) {
    Fail("shield_penalty", "pays for the shield's replacements, so it needs shield=True");
  }
  ParseShieldRule(shield_rule);  // throws naming shield_rule
  if (shield_rule != "intent" && !shield) {
    Fail("shield_rule",
         "is the collision shield's rule, so '" + shield_rule + "' needs shield=True");
  }
  RequireInRange("avoidance_coef", avoidance_coef, 0.0, kMaxAvoidanceCoef);
  ParseAvoidanceRule(avoidance_rule);  // throws naming avoidance_rule
  RequireInRange("imitation_coef", imitation_coef, 0.0, kMaxImitationCoef);
  CheckTeacherName(imitation_teacher);  // throws naming imitation_teacher
  // A teacher other than the default ("oracle") names the teacher of a term that is on.
  RequireInRange("teacher_value_coef", teacher_value_coef, 0.0, kMaxTeacherValueCoef);
  const bool scores = imitation_teacher == "oracle" || imitation_teacher == "posterior";
  if (imitation_teacher != "oracle" && !(imitation_coef > 0) &&
      !(scores && teacher_value_coef > 0)) {
    Fail("imitation_teacher", "is the teacher of imitation_coef or teacher_value_coef, so '" +
                                  imitation_teacher + "' needs one of them > 0");
  }
  if (teacher_value_coef > 0 && !scores) {
    Fail("teacher_value_coef",
         "learns from the teacher's move values, so it needs imitation_teacher 'oracle' or "
         "'posterior' (the teachers that score their moves)");
  }
  if (imitation_teacher == "posterior" && (imitation_coef > 0 || teacher_value_coef > 0)) {
    // The posterior teacher models the boxes generator only: refused here, by name, rather
    // than when the workers build their teachers.
    try {
      plan::BoxPosterior::CheckTask(env);
    } catch (const std::invalid_argument& e) {
      Fail("imitation_teacher", std::string("'posterior' cannot teach this task: ") + e.what());
    }
  }
  if (teacher_samples < 1 || teacher_samples > kMaxTeacherSamples) {
    Fail("teacher_samples", "must be in [1, " + std::to_string(kMaxTeacherSamples) + "], got " +
                                std::to_string(teacher_samples));
  }
  if (teacher_samples != TrainerConfig().teacher_samples && imitation_teacher != "posterior") {
    Fail("teacher_samples",
         "is the posterior teacher's, so it needs imitation_teacher 'posterior'");
  }
  if (units_per_thread < 1 || units_per_thread > 4096)
    Fail("units_per_thread", "must be in [1, 4096]");
  const double need = RolloutBytes(*this);
  if (need > VecEnv::MemoryLimit()) {
    Fail("units_per_thread", "x tmax x robots: one thread's rollout needs about " +
                                 std::to_string(need / 1e9) + " GB, more than the limit of " +
                                 std::to_string(VecEnv::MemoryLimit() / 1e9) + " GB");
  }
}

void ValidateAdam(const nn::AdamConfig& adam) {
  if (!(adam.lr > 0) || !std::isfinite(adam.lr)) Fail("lr", "must be > 0");
  RequireInRange("beta1", adam.beta1, 0.0, 0.999999);
  RequireInRange("beta2", adam.beta2, 0.0, 0.999999999);
  if (!(adam.eps > 0) || !std::isfinite(adam.eps)) Fail("eps", "must be > 0");
}

void TrainerConfig::Validate() const {
  ValidateRollout();
  ValidateAdam(adam);
  // The schedule falls from lr to lr_final; a constant one has no end to name.
  const LrSchedule schedule = ParseLrSchedule(lr_schedule);  // throws naming lr_schedule
  RequireInRange("lr_final", lr_final, 0.0, adam.lr);
  if (lr_final != 0.0 && schedule == LrSchedule::kConstant) {
    Fail("lr_final", "is where lr_schedule ends, so it needs lr_schedule linear or cosine");
  }
  if (threads < 1 || threads > 256) Fail("threads", "must be in [1, 256]");
  {
    const double per_thread = RolloutBytes(*this);
    if (per_thread * threads > VecEnv::MemoryLimit()) {
      Fail("threads", "x units_per_thread: the rollouts need about " +
                          std::to_string(per_thread * threads / 1e9) +
                          " GB, more than the limit of " +
                          std::to_string(VecEnv::MemoryLimit() / 1e9) + " GB");
    }
  }
  if (!(max_seconds >= 0) || !std::isfinite(max_seconds)) Fail("max_seconds", "must be >= 0");
  if (max_agent_steps < 0) Fail("max_agent_steps", "must be >= 0");
  if (max_seconds == 0 && max_agent_steps == 0) {
    Fail("max_seconds", "set a time budget (max_seconds) or a step budget (max_agent_steps)");
  }
  if (!(eval_interval_seconds > 0)) Fail("eval_interval_seconds", "must be > 0");
  if (eval_episodes < 0 || eval_episodes > 100000) Fail("eval_episodes", "must be in [0, 100000]");
  if (!(checkpoint_interval_seconds > 0)) Fail("checkpoint_interval_seconds", "must be > 0");
}

}  // namespace deepig::a3c
