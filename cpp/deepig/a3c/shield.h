// The rank-order collision shield (docs/semantics.md, "Collision shield"): an optional
// layer between a policy and the world that removes the moves that would make two
// robots collide, keeping the policy's own preference among the moves that remain.
//
// Robots decide in index order. Robot m keeps the action the policy chose unless the
// cell it leads to is within the collision distance (World::WithinCollisionDistance,
// the test World::Step applies) of a cell claimed by a lower-indexed robot; then it
// takes, among the actions whose cells are clear, the most probable one (greedy) or a
// sample of pi renormalised over them. What a lower-indexed robot claims is the rule:
// - kIntent: the cell it is moving to this step (robot m must know the moves the
//   lower-indexed robots chose: one message per robot and step);
// - kPositions: every cell it can reach this step (its four moves' cells), so robot m
//   needs only where each lower-indexed robot is, not where it is going: decentralised,
//   at the price of giving way more often.
// A robot with no clear action keeps its own, except under kPositions with greedy
// actions and an rng: it then samples its action from pi (a robot on a lower-indexed
// robot's cell never has a clear action under that rule, and the two would otherwise
// repeat the same greedy move). So a step collides only when some robot has no clear
// action.
#ifndef DEEPIG_A3C_SHIELD_H_
#define DEEPIG_A3C_SHIELD_H_

#include <string>
#include <vector>

#include "deepig/common/cell.h"
#include "deepig/common/rng.h"
#include "deepig/env/config.h"

namespace deepig::a3c {

// In the order of ShieldRuleNames (ParseShieldRule maps a name's index to its value).
enum class ShieldRule { kIntent, kPositions };

// "intent", "positions": the Python names, the default first. Parse throws
// std::invalid_argument naming shield_rule and these for another name (common/choice.h).
const std::vector<std::string>& ShieldRuleNames();
const char* ShieldRuleName(ShieldRule rule);
ShieldRule ParseShieldRule(const std::string& name);

// positions: every robot's cell (num_robots); log_probs: num_robots x num_actions;
// actions: the policy's choices, replaced in place where the shield overrides them.
// rng (required when !greedy) draws one number for each blocked robot that has a clear
// move, when !greedy, and (kPositions, greedy) for each robot with no clear move. Returns how many
// robots' actions it replaced. Throws std::invalid_argument for an action outside [0, 4), another
// action count, or a null rng with !greedy.
int ShieldActions(const Config& config, const std::vector<Cell>& positions, const float* log_probs,
                  int num_actions, bool greedy, Rng* rng, int* actions,
                  ShieldRule rule = ShieldRule::kIntent);

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_SHIELD_H_
