#include "deepig/a3c/shield.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "deepig/env/world.h"

namespace deepig::a3c {

namespace {

bool Clear(const Config& config, const Cell& target, const std::vector<Cell>& claimed) {
  for (const Cell& c : claimed) {
    if (World::WithinCollisionDistance(config, target, c)) return false;
  }
  return true;
}

}  // namespace

const char* ShieldRuleName(ShieldRule rule) {
  return rule == ShieldRule::kPositions ? "positions" : "intent";
}

ShieldRule ParseShieldRule(const std::string& name) {
  if (name == "intent") return ShieldRule::kIntent;
  if (name == "positions") return ShieldRule::kPositions;
  throw std::invalid_argument("shield_rule must be 'intent' or 'positions', got '" + name + "'");
}

int ShieldActions(const Config& config, const std::vector<Cell>& positions, const float* log_probs,
                  int num_actions, bool greedy, Rng* rng, int* actions, ShieldRule rule) {
  if (num_actions != World::kNumActions) {
    throw std::invalid_argument("the collision shield needs a policy with " +
                                std::to_string(World::kNumActions) + " actions, not " +
                                std::to_string(num_actions));
  }
  const int n = static_cast<int>(positions.size());
  World::CheckActions(n, actions);
  if (!greedy && rng == nullptr) {
    throw std::invalid_argument("the collision shield needs a random stream for sampled actions");
  }
  std::vector<Cell> claimed;
  claimed.reserve(positions.size() * World::kNumActions);
  int replaced = 0;
  bool clear[World::kNumActions];
  for (int m = 0; m < n; ++m) {
    const Cell& from = positions[static_cast<size_t>(m)];
    int chosen = actions[m];
    if (!Clear(config, World::MoveTarget(config, from, chosen), claimed)) {
      const float* lp = log_probs + static_cast<size_t>(m) * num_actions;
      double mass = 0.0;
      int best = -1;
      for (int a = 0; a < num_actions; ++a) {
        clear[a] = Clear(config, World::MoveTarget(config, from, a), claimed);
        if (!clear[a]) continue;
        mass += std::exp(static_cast<double>(lp[a]));
        if (best < 0 || lp[a] > lp[best]) best = a;
      }
      if (best >= 0) {
        chosen = best;
        if (!greedy && mass > 0.0) {
          // A sample of pi restricted to the clear actions.
          const double u = rng->Uniform() * mass;
          double cumulative = 0.0;
          for (int a = 0; a < num_actions; ++a) {
            if (!clear[a]) continue;
            chosen = a;
            cumulative += std::exp(static_cast<double>(lp[a]));
            if (u < cumulative) break;
          }
        }
        if (chosen != actions[m]) {
          actions[m] = chosen;
          ++replaced;
        }
      }
    }
    if (rule == ShieldRule::kIntent) {
      claimed.push_back(World::MoveTarget(config, from, actions[m]));
    } else {
      for (int a = 0; a < World::kNumActions; ++a) {
        claimed.push_back(World::MoveTarget(config, from, a));
      }
    }
  }
  return replaced;
}

}  // namespace deepig::a3c
