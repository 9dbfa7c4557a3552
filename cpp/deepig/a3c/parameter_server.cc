#include "deepig/a3c/parameter_server.h"

#include <utility>

#include "deepig/a3c/trainer_config.h"

namespace deepig::a3c {

namespace {

std::unique_ptr<GlobalNetwork> InitialNetwork(const nn::ActorCriticConfig& net,
                                              const nn::AdamConfig& adam, uint64_t seed) {
  ValidateAdam(adam);
  nn::ActorCritic<float> model(net);
  std::vector<float> init(model.num_params());
  model.Initialize(seed, init.data());
  return std::make_unique<GlobalNetwork>(model.layout(), init, adam);
}

}  // namespace

ParameterServer::ParameterServer(const nn::ActorCriticConfig& net, const nn::AdamConfig& adam,
                                 uint64_t seed, std::string metadata)
    : net_(net), metadata_(std::move(metadata)), global_(InitialNetwork(net, adam, seed)) {}

std::vector<float> ParameterServer::Params() const {
  std::vector<float> p(num_params());
  CopyParams(p.data());
  return p;
}

int64_t ParameterServer::Apply(const float* grads, int64_t agent_steps, int64_t episodes) {
  global_->ApplyGradients(grads);
  global_->env_steps().fetch_add(agent_steps, std::memory_order_relaxed);
  global_->episodes().fetch_add(episodes, std::memory_order_relaxed);
  // ApplyGradients counted this update; the count read here may include concurrent ones.
  return global_->updates().load();
}

Checkpoint ParameterServer::MakeCheckpoint() const {
  return global_->MakeCheckpoint(net_, wall_seconds_.load(), metadata_);
}

void ParameterServer::Resume(const std::string& path) {
  const Checkpoint ck = LoadCheckpoint(path);
  global_->RestoreCheckpoint(ck, net_);
  wall_seconds_.store(ck.wall_seconds);
}

}  // namespace deepig::a3c
