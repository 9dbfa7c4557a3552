// Learned collision avoidance (docs/training.md, "Learned avoidance"): an optional
// supervised term of the trainer's loss that teaches the network itself to keep off the
// cells another robot may step onto, so that at execution it avoids collisions alone,
// with no shield between it and the world.
//
// Which moves are safe is the rule (AvoidanceRule):
// - kReachable: the cell the move leads to is outside the collision distance
//   (World::WithinCollisionDistance) of every cell another robot can reach this step (any
//   of its four moves' cells). If every robot takes a safe move no two collide, whatever
//   the others choose; the rule needs only the others' positions, which each robot's
//   picture shows, and no ranks (unlike the shield's positions rule, shield.h), so one
//   shared network with others="alike" can represent it.
// - kMoves: the cell is outside the collision distance of the cells the other robots
//   actually move to this step: the moves that would have collided given what the
//   others did (the collision penalty's counterfactual, for every move and not only the
//   sampled one). The network cannot see the others' moves, so it learns to avoid the
//   cells they are likely to take.
// The term is
//   avoidance_coef * -log sum_{a safe} pi(a | s)
// for each robot-step with at least one safe and one unsafe move (0 otherwise): it is
// the negative log of the probability that the robot's move is safe.
#ifndef DEEPIG_A3C_AVOIDANCE_H_
#define DEEPIG_A3C_AVOIDANCE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "deepig/common/cell.h"
#include "deepig/env/config.h"

namespace deepig::a3c {

// In the order of AvoidanceRuleNames (ParseAvoidanceRule maps a name's index to its value).
enum class AvoidanceRule { kReachable, kMoves };

// "reachable", "moves": the Python names, the default first. Parse throws
// std::invalid_argument naming avoidance_rule and these for another name
// (common/choice.h).
const std::vector<std::string>& AvoidanceRuleNames();
const char* AvoidanceRuleName(AvoidanceRule rule);
AvoidanceRule ParseAvoidanceRule(const std::string& name);

// Writes safe[a] (World::kNumActions entries) for robot m among the robots at
// `positions` and returns how many of its moves are safe. `moves` (positions.size()
// actions: every robot's move this step) is needed by kMoves and ignored by kReachable
// (may be null). Throws std::out_of_range for m outside [0, positions.size()),
// std::invalid_argument for kMoves without moves.
int SafeMoves(const Config& config, const std::vector<Cell>& positions, int m, AvoidanceRule rule,
              const int* moves, uint8_t* safe);

// Adds to dz (d/dlogits through the log-softmax, [actions]) the gradient of
// coef * -log sum_{a: safe[a]} exp(lp[a]) and returns that term; lp are log pi(.|s).
// Returns 0 and adds nothing when every move or none is safe.
double AvoidanceTerm(const float* lp, const uint8_t* safe, int actions, double coef, float* dz);

// The probability pi puts on the unsafe moves: 1 - sum_{a: safe[a]} exp(lp[a]).
double UnsafeMass(const float* lp, const uint8_t* safe, int actions);

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_AVOIDANCE_H_
