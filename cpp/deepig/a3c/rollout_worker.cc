#include "deepig/a3c/rollout_worker.h"

namespace deepig::a3c {

RolloutWorker::RolloutWorker(const TrainerConfig& config, GlobalNetwork* global, int index,
                             TrainingStats* stats)
    : global_(global), worker_(config, index), stats_(stats) {}

int RolloutWorker::RunRollout() {
  // The first rollout syncs by a copy; later ones were synced by the previous update.
  if (!synced_) global_->CopyParams(worker_.mutable_params());
  const RolloutResult r = worker_.Rollout();
  last_loss_ = r.loss;
  if (stats_) stats_->Add(r);
  global_->ApplyGradients(worker_.grads().data(), worker_.mutable_params());
  synced_ = true;
  // Several epochs: learn again from the same rollout at the parameters just synced.
  for (int e = 1; e < worker_.epochs(); ++e) {
    worker_.Reepoch();
    global_->ApplyGradients(worker_.grads().data(), worker_.mutable_params());
  }
  global_->env_steps().fetch_add(r.agent_steps, std::memory_order_relaxed);
  if (r.episodes > 0) global_->episodes().fetch_add(r.episodes, std::memory_order_relaxed);
  return r.agent_steps;
}

void RolloutWorker::Run(const std::atomic<bool>* stop) {
  while (!stop->load(std::memory_order_acquire)) RunRollout();
}

}  // namespace deepig::a3c
