// Options of the MR-A3C trainer (paper Sec. IV-D, Table I).
#ifndef DEEPIG_A3C_TRAINER_CONFIG_H_
#define DEEPIG_A3C_TRAINER_CONFIG_H_

#include <cstdint>
#include <string>
#include <vector>

#include "deepig/common/fields.h"
#include "deepig/env/config.h"
#include "deepig/nn/a3c_loss.h"
#include "deepig/nn/actor_critic.h"
#include "deepig/nn/adam.h"
#include "deepig/plan/planner.h"

namespace deepig::a3c {

// The largest avoidance_coef accepted.
inline constexpr double kMaxAvoidanceCoef = 100.0;
// The largest imitation_coef accepted.
inline constexpr double kMaxImitationCoef = 100.0;
// The largest teacher_value_coef accepted (the teacher's move values are error
// reductions of order 0.01-0.1, so its useful range lies higher than imitation_coef's).
inline constexpr double kMaxTeacherValueCoef = 10000.0;
// The most fields the posterior teacher may draw per decision: the planner's own limit,
// which its default depth 4 admits (plan/planner.h).
inline constexpr int kMaxTeacherSamples = plan::kMaxPosteriorSamples;
// The largest LSTM size accepted (its weight_hh alone is 4 x 1024 x 1024 floats, 16 MiB).
inline constexpr int kMaxHidden = 1024;
// The most convolution filters accepted (a 3x3 layer of 256 x 256 is 590k weights; the
// 32-filter network runs register tiles, other counts GEMM kernels: nn/conv3x3s2.h).
inline constexpr int kMaxChannels = 256;

struct TrainerConfig {
  Config env;           // the task (generator, robots, grid, reward mode, ...)
  nn::A3cHyper hyper;   // gamma 0.7, GAE lambda 1, value 0.5, entropy 0.01
  nn::AdamConfig adam;  // lr 1e-4, betas (0.9, 0.999), eps 1e-8
  // The learning rate over one Train() call (lr_schedule.h, docs/training.md): constant
  // (Table I) or, linear or cosine, from adam.lr down to lr_final as the budget is spent.
  std::string lr_schedule = "constant";
  double lr_final = 0.0;
  // The LSTM's size (paper Fig. 4: 256); the only size of the network that is an option
  // (docs/training.md, "Network size"). A checkpoint records it, and a run resumes only a
  // checkpoint of its own size.
  int hidden = 256;
  // Filters of each convolution layer (paper Fig. 4: 32); like hidden, recorded in
  // checkpoints, and a run resumes only a checkpoint of its own count.
  int channels = 32;
  double max_grad_norm = 50.0;
  int tmax = 20;  // forward steps per rollout
  // Several epochs per rollout (docs/training.md): 1 is A3C (Table I); E > 1 learns E
  // times from each rollout with the clipped surrogate (nn::PpoLoss), one shared-Adam
  // update per epoch. normalize_advantage applies PpoLoss's normalisation (also at 1).
  int epochs = 1;
  double clip_ratio = 0.2;
  bool normalize_advantage = false;
  // The rank-order collision shield (shield.h, docs/semantics.md) between the sampled
  // actions and the worlds, in training and in the held-out evaluations; the loss still
  // scores the sampled actions (the shield acts as part of the environment).
  bool shield = false;
  // With the shield on, a robot whose sampled action the shield replaced is paid
  // -shield_penalty for that step (or its collision's lower reward) in the loss: the
  // would-be collision is scored while the world steps without it (docs/training.md,
  // "Training through the shield"). 0: the shield's replacements cost nothing.
  double shield_penalty = 0.0;
  // The shield's rule (ShieldRule, by its name: "intent" or "positions"; docs/semantics.md)
  // in training and in the held-out evaluations; a rule other than "intent" needs shield.
  std::string shield_rule = "intent";
  // Learned avoidance (avoidance.h, docs/training.md): each robot-step adds
  // avoidance_coef * -log P(the robot's move is safe) to the loss, which moves are safe
  // being avoidance_rule's. 0: the paper's loss. With one robot every move is safe and
  // the term is 0.
  double avoidance_coef = 0.0;
  // Which moves count as safe (AvoidanceRule by its name: "reachable" or "moves"), for
  // the term and for the unsafe_mass statistic.
  std::string avoidance_rule = "reachable";
  // Teacher-guided training (imitation.h, docs/training.md): each robot-step adds
  // imitation_coef * -log pi(teacher's move | s) to the loss, the teacher being the
  // planner imitation_teacher (TeacherNames) acting on the same world. 0: the paper's loss.
  double imitation_coef = 0.0;
  std::string imitation_teacher = "oracle";
  // The teacher's move values instead of (or beside) its move (imitation.h,
  // TeacherValueTerm): each robot-step adds teacher_value_coef * the policy's expected
  // regret under the teacher's lookahead values. Needs imitation_teacher "oracle" or
  // "posterior", the teachers that score their moves. 0: off.
  double teacher_value_coef = 0.0;
  // Fields the posterior teacher draws per decision (plan/planner.h, PlannerOptions::samples;
  // [1, 4096]): more give less noisy labels at a growing cost in teacher time. Only
  // with imitation_teacher "posterior"; the other teachers draw none.
  int teacher_samples = 64;
  int threads = 2;           // worker threads
  int units_per_thread = 8;  // basic units (environments) each thread steps together (the study's)
  uint64_t seed = 0;

  // Budget of one Train() call; 0 means no limit (at least one must be set).
  double max_seconds = 0.0;
  int64_t max_agent_steps = 0;

  // Learning curve: evaluation of the current policy on fixed held-out seeds.
  double eval_interval_seconds = 10.0;
  int eval_episodes = 20;
  uint64_t eval_seed_base = 1'000'000'007ULL;
  bool eval_greedy = true;
  std::string curve_path;  // CSV; empty: no file

  std::string checkpoint_path;  // empty: no checkpoints
  double checkpoint_interval_seconds = 300.0;
  std::string metadata;  // stored in checkpoints (JSON text by convention)

  // Every option but env and eval_seed_base under its Python name (common/fields.h):
  // the trainer's option dict and deepig.TABLE_I's defaults come from this table.
  static const std::vector<FieldSpec<TrainerConfig>>& Fields();

  // The actor-critic that trains on env's observations, with hidden and channels.
  nn::ActorCriticConfig Net() const;

  // Throws std::invalid_argument naming the offending option.
  void Validate() const;
  // The options a rollout uses (env, hyper, max_grad_norm, tmax, units_per_thread);
  // part of Validate().
  void ValidateRollout() const;
  // Their names in Fields(): what a GradientWorker accepts as keyword options.
  static const std::vector<std::string>& RolloutOptionNames();
  // The Adam options' names in Fields(): what a ParameterServer accepts.
  static const std::vector<std::string>& AdamOptionNames();
};

// Throws std::invalid_argument naming lr, beta1, beta2 or eps when out of range.
void ValidateAdam(const nn::AdamConfig& adam);

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_TRAINER_CONFIG_H_
