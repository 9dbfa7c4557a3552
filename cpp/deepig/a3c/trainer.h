// MR-A3C (paper Sec. IV-D, Fig. 5): a global network and shared Adam, updated
// asynchronously by worker threads that each step several basic units; a LearningCurve
// that measures the current policy on fixed held-out seeds every few seconds and
// appends a row; periodic atomic checkpoints; resumable.
#ifndef DEEPIG_A3C_TRAINER_H_
#define DEEPIG_A3C_TRAINER_H_

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "deepig/a3c/checkpoint.h"
#include "deepig/a3c/evaluator.h"
#include "deepig/a3c/global_network.h"
#include "deepig/a3c/learning_curve.h"
#include "deepig/a3c/trainer_config.h"
#include "deepig/a3c/training_stats.h"

namespace deepig::a3c {

struct Progress {
  double elapsed_seconds = 0.0;  // in this Train() call
  double budget_fraction = 0.0;  // 0..1 of the budget used
  int64_t env_steps = 0;
  int64_t updates = 0;
  int64_t episodes = 0;
  double steps_per_second = 0.0;  // in this call
  double lr = 0.0;                // the learning rate now (lr_schedule.h)
  bool has_eval = false;
  CurveRow last_eval;
};

class Trainer {
 public:
  // Validates the config and initialises the network from config.seed.
  explicit Trainer(const TrainerConfig& config);
  ~Trainer();

  // Restores network, optimiser state and counters from a checkpoint of the same
  // architecture (std::invalid_argument otherwise).
  void Resume(const std::string& checkpoint_path);

  // Trains until the budget is spent or `tick` returns false. `tick` is called from
  // the calling thread about every 0.2 s (may be empty). Saves a final checkpoint
  // (when checkpoint_path is set) and a final learning-curve row; returns the curve
  // rows written during this call.
  std::vector<CurveRow> Train(const std::function<bool(const Progress&)>& tick);

  std::vector<float> params() const;
  Checkpoint MakeCheckpoint() const;
  void Save(const std::string& path) const { SaveCheckpoint(path, MakeCheckpoint()); }
  const TrainerConfig& config() const { return config_; }
  const nn::ActorCriticConfig& net() const { return net_; }
  int64_t updates() const { return global_->updates().load(); }
  int64_t env_steps() const { return global_->env_steps().load(); }
  double wall_seconds() const { return wall_offset_; }

 private:
  CurveRow EvaluateNow(double wall);

  TrainerConfig config_;
  nn::ActorCriticConfig net_;
  std::unique_ptr<GlobalNetwork> global_;
  std::unique_ptr<LearningCurve> curve_;
  double wall_offset_ = 0.0;  // wall seconds of earlier runs (resumed)
  TrainingStats stats_;
};

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_TRAINER_H_
