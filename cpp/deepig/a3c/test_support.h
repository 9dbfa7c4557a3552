// Shared fixtures of the a3c tests (test-only, header-only): a tiny task, a 5 x 5 grid for
// the collision rules, the network of a trainer config, an untrained policy, and a
// deterministic gradient-like vector.
#ifndef DEEPIG_A3C_TEST_SUPPORT_H_
#define DEEPIG_A3C_TEST_SUPPORT_H_

#include <cstddef>
#include <cstdint>
#include <vector>

#include "deepig/a3c/policy.h"
#include "deepig/a3c/trainer_config.h"
#include "deepig/nn/actor_critic.h"

namespace deepig::a3c::testing {

// A task that trains in milliseconds: `size` x `size` cells, nt = 12, 8x8 observations,
// 2 units per thread, rollouts of tmax = 5 steps.
inline TrainerConfig TinyConfig(int robots = 2, int size = 4) {
  TrainerConfig c;
  c.env.rows = size;
  c.env.cols = size;
  c.env.num_robots = robots;
  c.env.nt = 12;  // rollouts of 5, 5 and 2 steps per episode
  c.env.obs_height = 8;
  c.env.obs_width = 8;
  c.units_per_thread = 2;
  c.tmax = 5;
  return c;
}

// A 5 x 5 grid of `robots` robots colliding within `eta` (the shield and learned-avoidance
// tests place the robots by hand).
inline Config Grid(int robots, double eta = 0.0) {
  Config c;
  c.rows = 5;
  c.cols = 5;
  c.num_robots = robots;
  c.eta = eta;
  return c;
}

// The actor-critic that trains on c's observations.
inline nn::ActorCriticConfig NetOf(const TrainerConfig& c) { return c.Net(); }

// An untrained policy on c's observations, its parameters initialised from `seed`.
inline Policy RandomPolicy(const Config& c, uint64_t seed = 7) {
  nn::ActorCriticConfig net;
  net.in_height = c.obs_height;
  net.in_width = c.obs_width;
  nn::ActorCritic<float> model(net);
  std::vector<float> params(model.num_params());
  model.Initialize(seed, params.data());
  return Policy(net, params);
}

// scale * ((37 i) mod 11 - 5): entries of both signs, no two neighbours equal.
inline std::vector<float> Ramp(size_t n, float scale) {
  std::vector<float> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = scale * static_cast<float>((i * 37) % 11) - 5 * scale;
  return v;
}

}  // namespace deepig::a3c::testing

#endif  // DEEPIG_A3C_TEST_SUPPORT_H_
