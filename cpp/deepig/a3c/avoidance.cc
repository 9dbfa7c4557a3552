#include "deepig/a3c/avoidance.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "deepig/common/choice.h"
#include "deepig/env/world.h"

namespace deepig::a3c {

const std::vector<std::string>& AvoidanceRuleNames() {
  static const std::vector<std::string> names = {"reachable", "moves"};
  return names;
}

const char* AvoidanceRuleName(AvoidanceRule rule) {
  return AvoidanceRuleNames()[static_cast<size_t>(rule)].c_str();
}

AvoidanceRule ParseAvoidanceRule(const std::string& name) {
  return static_cast<AvoidanceRule>(ChoiceIndex("avoidance_rule", name, AvoidanceRuleNames()));
}

int SafeMoves(const Config& config, const std::vector<Cell>& positions, int m, AvoidanceRule rule,
              const int* moves, uint8_t* safe) {
  const int n = static_cast<int>(positions.size());
  if (m < 0 || m >= n) {
    throw std::out_of_range("robot " + std::to_string(m) + " is not in [0, " + std::to_string(n) +
                            ")");
  }
  if (rule == AvoidanceRule::kMoves && moves == nullptr) {
    throw std::invalid_argument("the moves rule of learned avoidance needs the robots' moves");
  }
  const Cell& from = positions[static_cast<size_t>(m)];
  int count = 0;
  for (int a = 0; a < World::kNumActions; ++a) {
    const Cell target = World::MoveTarget(config, from, a);
    bool ok = true;
    for (int k = 0; k < n && ok; ++k) {
      if (k == m) continue;
      const Cell& other = positions[static_cast<size_t>(k)];
      if (rule == AvoidanceRule::kMoves) {
        ok = !World::WithinCollisionDistance(config, target,
                                             World::MoveTarget(config, other, moves[k]));
        continue;
      }
      for (int b = 0; b < World::kNumActions && ok; ++b) {
        if (World::WithinCollisionDistance(config, target, World::MoveTarget(config, other, b))) {
          ok = false;
        }
      }
    }
    safe[a] = ok ? 1 : 0;
    count += ok ? 1 : 0;
  }
  return count;
}

double AvoidanceTerm(const float* lp, const uint8_t* safe, int actions, double coef, float* dz) {
  int num_safe = 0;
  double top = -std::numeric_limits<double>::infinity();
  for (int a = 0; a < actions; ++a) {
    if (!safe[a]) continue;
    ++num_safe;
    top = std::max(top, static_cast<double>(lp[a]));
  }
  if (num_safe == 0 || num_safe == actions) return 0.0;
  // log P_safe by log-sum-exp over the safe moves, so a tiny P_safe stays finite.
  double sum = 0.0;
  for (int a = 0; a < actions; ++a) {
    if (safe[a]) sum += std::exp(static_cast<double>(lp[a]) - top);
  }
  const double log_safe = top + std::log(sum);
  // d(-log P_safe)/dz_j = p_j - 1[j safe] p_j / P_safe.
  for (int a = 0; a < actions; ++a) {
    const double l = static_cast<double>(lp[a]);
    double g = std::exp(l);
    if (safe[a]) g -= std::exp(l - log_safe);
    dz[a] += static_cast<float>(coef * g);
  }
  return -coef * log_safe;
}

double UnsafeMass(const float* lp, const uint8_t* safe, int actions) {
  double mass = 0.0;
  for (int a = 0; a < actions; ++a) {
    if (!safe[a]) mass += std::exp(static_cast<double>(lp[a]));
  }
  return mass;
}

}  // namespace deepig::a3c
