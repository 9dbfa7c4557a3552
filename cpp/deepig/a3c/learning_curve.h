// The learning curve both trainers write (docs/training.md, "Learning curve"): every row
// evaluates the current network on the fixed held-out seeds (EvalSeeds, greedy or with
// the fixed action stream kEvalActionSeed) and appends one CSV line. The local Trainer
// and the Ray parameter server (through the binding) use this one class, so the seeds,
// the columns and their formats are defined here only.
#ifndef DEEPIG_A3C_LEARNING_CURVE_H_
#define DEEPIG_A3C_LEARNING_CURVE_H_

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "deepig/a3c/shield.h"
#include "deepig/a3c/training_stats.h"
#include "deepig/env/config.h"
#include "deepig/nn/actor_critic.h"

namespace deepig::a3c {

struct CurveRow {
  double wall_seconds = 0.0;  // cumulative over resumed runs
  int64_t env_steps = 0;      // agent-steps
  int64_t updates = 0;
  double mean_auc = 0.0;
  double std_auc = 0.0;
  double collision_rate = 0.0;
  // Training since the previous row (TrainingStats; 0 in a run's first row).
  double steps_per_second = 0.0;  // agent-steps per second of wall time
  StatsSummary train;
  double lr = 0.0;  // the learning rate when the row was made (lr_schedule.h; 0: not known)
};

struct CurveOptions {
  int eval_episodes = 20;  // held-out episodes per row (0: rows without an evaluation)
  uint64_t eval_seed_base = 1'000'000'007ULL;
  bool eval_greedy = true;
  bool shield = false;  // held-out evaluations through the collision shield
  ShieldRule shield_rule = ShieldRule::kIntent;  // ... with this rule
  std::string path;                              // CSV; empty: rows are only returned
  bool training_stats = true;  // the training columns (a trainer that collects them)
};

class LearningCurve {
 public:
  // The action stream of sampled (non-greedy) held-out evaluations.
  static constexpr uint64_t kEvalActionSeed = 12345;

  // The CSV header: six evaluation columns, then, with training_stats, eleven more (the
  // training statistics and the learning rate).
  static std::string Header(bool training_stats);

  LearningCurve(const Config& env, const nn::ActorCriticConfig& net, CurveOptions options);

  // A run starts at this wall time and agent-step count: the next row's steps-per-second
  // counts from here.
  void Start(double wall_seconds, int64_t env_steps);

  // Evaluates `params` on the held-out seeds, appends the row to the CSV (when a path
  // is set; std::invalid_argument naming the file when it cannot be written) and
  // returns it. Thread-safe: rows are recorded one at a time (the Ray parameter server
  // may be asked for one from two calls at once).
  // `params` is taken by value and moved into the evaluated policy (no second copy).
  CurveRow Record(std::vector<float> params, double wall_seconds, int64_t env_steps,
                  int64_t updates, const StatsSummary& train = {}, double lr = 0.0);

  const CurveOptions& options() const { return options_; }
  const nn::ActorCriticConfig& net() const { return net_; }
  // The parameter count Record expects (the network's flat layout, counted once).
  size_t num_params() const { return num_params_; }

 private:
  void Append(const CurveRow& row) const;

  std::mutex mu_;
  Config env_;
  nn::ActorCriticConfig net_;
  size_t num_params_;
  CurveOptions options_;
  std::vector<uint64_t> seeds_;
  double last_wall_ = 0.0;
  int64_t last_steps_ = 0;
};

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_LEARNING_CURVE_H_
