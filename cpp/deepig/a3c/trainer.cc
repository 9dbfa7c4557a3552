#include "deepig/a3c/trainer.h"

#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>

#include "deepig/a3c/lr_schedule.h"
#include "deepig/a3c/rollout_worker.h"
#include "deepig/a3c/shield.h"

namespace deepig::a3c {

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

Trainer::Trainer(const TrainerConfig& config) : config_(config) {
  config_.Validate();
  net_ = config_.Net();
  nn::ActorCritic<float> model(net_);
  std::vector<float> init(model.num_params());
  model.Initialize(config_.seed, init.data());
  global_ = std::make_unique<GlobalNetwork>(model.layout(), init, config_.adam);
  CurveOptions curve;
  curve.eval_episodes = config_.eval_episodes;
  curve.eval_seed_base = config_.eval_seed_base;
  curve.eval_greedy = config_.eval_greedy;
  curve.shield = config_.shield;
  curve.shield_rule = ParseShieldRule(config_.shield_rule);
  curve.path = config_.curve_path;
  curve_ = std::make_unique<LearningCurve>(config_.env, net_, curve);
}

Trainer::~Trainer() = default;

void Trainer::Resume(const std::string& path) {
  const Checkpoint ck = LoadCheckpoint(path);
  global_->RestoreCheckpoint(ck, net_);
  wall_offset_ = ck.wall_seconds;
}

std::vector<float> Trainer::params() const {
  std::vector<float> p(global_->num_params());
  global_->CopyParams(p.data());
  return p;
}

Checkpoint Trainer::MakeCheckpoint() const {
  return global_->MakeCheckpoint(net_, wall_offset_, config_.metadata);
}

CurveRow Trainer::EvaluateNow(double wall) {
  return curve_->Record(params(), wall, global_->env_steps().load(), global_->updates().load(),
                        stats_.Drain(), global_->lr());
}

std::vector<CurveRow> Trainer::Train(const std::function<bool(const Progress&)>& tick) {
  std::vector<CurveRow> rows;
  const auto start = Clock::now();
  const int64_t steps_at_start = global_->env_steps().load();
  // Every call runs its schedule from adam.lr (a resumed run's included).
  const LrSchedule schedule = ParseLrSchedule(config_.lr_schedule);
  global_->set_lr(ScheduledLr(schedule, config_.adam.lr, config_.lr_final, 0.0));
  stats_.Drain();
  curve_->Start(wall_offset_, steps_at_start);
  rows.push_back(EvaluateNow(wall_offset_));

  std::atomic<bool> stop{false};
  std::vector<std::unique_ptr<RolloutWorker>> workers;
  for (int i = 0; i < config_.threads; ++i) {
    workers.push_back(std::make_unique<RolloutWorker>(config_, global_.get(), i, &stats_));
  }
  std::vector<std::thread> threads;
  std::exception_ptr worker_error;
  std::mutex error_mu;
  for (auto& w : workers) {
    threads.emplace_back([&stop, &w, &worker_error, &error_mu] {
      try {
        w->Run(&stop);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mu);
        if (!worker_error) worker_error = std::current_exception();
        stop.store(true);
      }
    });
  }

  // The interval counts from the end of the last evaluation (the start row's included,
  // which on a loaded machine can take longer than the interval), and a periodic row is
  // only made once the network has changed since the last one: otherwise two rows of the
  // same network would repeat the same held-out AUC (docs/training.md, "Training logs").
  auto last_eval = Clock::now(), last_checkpoint = start;
  int64_t updates_at_eval = global_->updates().load();
  bool user_stop = false;
  std::exception_ptr main_error;
  try {
    while (!stop.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      const auto now = Clock::now();
      const double elapsed = Seconds(start, now);
      const int64_t steps = global_->env_steps().load() - steps_at_start;
      double fraction = 0.0;
      if (config_.max_seconds > 0) fraction = std::max(fraction, elapsed / config_.max_seconds);
      if (config_.max_agent_steps > 0) {
        fraction = std::max(
            fraction, static_cast<double>(steps) / static_cast<double>(config_.max_agent_steps));
      }
      if (fraction >= 1.0) break;
      global_->set_lr(ScheduledLr(schedule, config_.adam.lr, config_.lr_final, fraction));
      if (Seconds(last_eval, now) >= config_.eval_interval_seconds &&
          global_->updates().load() != updates_at_eval) {
        updates_at_eval = global_->updates().load();
        rows.push_back(EvaluateNow(wall_offset_ + elapsed));
        last_eval = Clock::now();
      }
      if (!config_.checkpoint_path.empty() &&
          Seconds(last_checkpoint, now) >= config_.checkpoint_interval_seconds) {
        const double saved_offset = wall_offset_;
        wall_offset_ += elapsed;
        Save(config_.checkpoint_path);
        wall_offset_ = saved_offset;
        last_checkpoint = Clock::now();
      }
      if (tick) {
        Progress p;
        p.elapsed_seconds = elapsed;
        p.budget_fraction = std::min(fraction, 1.0);
        p.env_steps = global_->env_steps().load();
        p.updates = global_->updates().load();
        p.episodes = global_->episodes().load();
        p.steps_per_second = elapsed > 0 ? static_cast<double>(steps) / elapsed : 0.0;
        p.lr = global_->lr();
        p.has_eval = true;
        p.last_eval = rows.back();
        if (!tick(p)) {
          user_stop = true;
          break;
        }
      }
    }
  } catch (...) {
    main_error = std::current_exception();
  }
  stop.store(true);
  for (auto& t : threads) t.join();
  wall_offset_ += Seconds(start, Clock::now());
  if (worker_error) std::rethrow_exception(worker_error);
  if (main_error) std::rethrow_exception(main_error);
  rows.push_back(EvaluateNow(wall_offset_));
  if (!config_.checkpoint_path.empty()) Save(config_.checkpoint_path);
  (void)user_stop;
  return rows;
}

}  // namespace deepig::a3c
