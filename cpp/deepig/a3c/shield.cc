#include "deepig/a3c/shield.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "deepig/common/choice.h"
#include "deepig/env/world.h"

namespace deepig::a3c {

namespace {

bool Clear(const Config& config, const Cell& target, const std::vector<Cell>& claimed) {
  for (const Cell& c : claimed) {
    if (World::WithinCollisionDistance(config, target, c)) return false;
  }
  return true;
}

// A sample of pi restricted to the actions a with allowed[a] (mass: their total
// probability, > 0).
int SampleAllowed(const float* lp, const bool* allowed, double mass, Rng* rng) {
  const double u = rng->Uniform() * mass;
  double cumulative = 0.0;
  int chosen = -1;
  for (int a = 0; a < World::kNumActions; ++a) {
    if (!allowed[a]) continue;
    chosen = a;
    cumulative += std::exp(static_cast<double>(lp[a]));
    if (u < cumulative) break;
  }
  return chosen;
}

}  // namespace

const std::vector<std::string>& ShieldRuleNames() {
  static const std::vector<std::string> names = {"intent", "positions"};
  return names;
}

const char* ShieldRuleName(ShieldRule rule) {
  return ShieldRuleNames()[static_cast<size_t>(rule)].c_str();
}

ShieldRule ParseShieldRule(const std::string& name) {
  return static_cast<ShieldRule>(ChoiceIndex("shield_rule", name, ShieldRuleNames()));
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
        if (!greedy && mass > 0.0) chosen = SampleAllowed(lp, clear, mass, rng);
      } else if (rule == ShieldRule::kPositions && greedy && rng != nullptr) {
        // No clear move. A robot on the cell of a lower-indexed one never has one under
        // this rule (it can reach only what the other can), and with the same picture both
        // would take the same greedy move again and again: a greedy robot samples its move
        // from pi instead, so that the two separate (docs/semantics.md).
        const bool all[World::kNumActions] = {true, true, true, true};
        double total = 0.0;
        for (int a = 0; a < num_actions; ++a) total += std::exp(static_cast<double>(lp[a]));
        if (total > 0.0) chosen = SampleAllowed(lp, all, total, rng);
      }
      if (chosen != actions[m]) {
        actions[m] = chosen;
        ++replaced;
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
