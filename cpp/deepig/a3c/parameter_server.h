// The parameter-server side of distributed MR-A3C (paper Fig. 5 spread over machines):
// the global network, the shared Adam and the counters, updated with gradients that
// GradientWorkers computed elsewhere (python/deepig/distributed.py runs it in a Ray
// actor). It is the trainer's GlobalNetwork with its initialisation and checkpoints:
// the same seed gives the same initial network as Trainer, and checkpoints have the
// trainer's format and checksum, so Trainer.Resume, Policy.load and ParameterServer
// read each other's files. Thread-safe: Apply, CopyParams and Save may run concurrently
// (finely locked tensor by tensor, like the trainer's worker threads).
#ifndef DEEPIG_A3C_PARAMETER_SERVER_H_
#define DEEPIG_A3C_PARAMETER_SERVER_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "deepig/a3c/checkpoint.h"
#include "deepig/a3c/global_network.h"
#include "deepig/nn/actor_critic.h"
#include "deepig/nn/adam.h"

namespace deepig::a3c {

class ParameterServer {
 public:
  // Initialises the network from `seed` (ActorCritic::Initialize, as Trainer does).
  // Throws std::invalid_argument for bad Adam options.
  ParameterServer(const nn::ActorCriticConfig& net, const nn::AdamConfig& adam, uint64_t seed,
                  std::string metadata = "");

  const nn::ActorCriticConfig& net() const { return net_; }
  size_t num_params() const { return global_->num_params(); }
  const std::string& metadata() const { return metadata_; }

  void CopyParams(float* out) const { global_->CopyParams(out); }
  std::vector<float> Params() const;

  // One shared-Adam step with grads[0..num_params) and the work it came from; returns
  // the update count including this one.
  int64_t Apply(const float* grads, int64_t agent_steps, int64_t episodes);

  int64_t updates() const { return global_->updates().load(); }
  int64_t env_steps() const { return global_->env_steps().load(); }
  int64_t episodes() const { return global_->episodes().load(); }
  // Training wall time over every run (what checkpoints store); set by the caller.
  double wall_seconds() const { return wall_seconds_.load(); }
  void set_wall_seconds(double s) { wall_seconds_.store(s); }

  Checkpoint MakeCheckpoint() const;
  // Atomic write (temporary file, fsync, rename).
  void Save(const std::string& path) const { SaveCheckpoint(path, MakeCheckpoint()); }
  // Restores network, optimiser state, counters and wall time from a checkpoint of the
  // same architecture (std::invalid_argument otherwise, or when the file is damaged).
  void Resume(const std::string& path);

 private:
  nn::ActorCriticConfig net_;
  std::string metadata_;
  std::unique_ptr<GlobalNetwork> global_;
  std::atomic<double> wall_seconds_{0.0};
};

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_PARAMETER_SERVER_H_
