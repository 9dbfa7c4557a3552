// The rank-order collision shield (docs/semantics.md, "Collision shield"): an optional
// layer between a policy and the world that removes the moves that would make two
// robots collide, keeping the policy's own preference among the moves that remain.
//
// Robots decide in index order. Robot m keeps the action the policy chose unless the
// cell it leads to is within the collision distance of a cell that a lower-indexed
// robot is moving to (World::WithinCollisionDistance, the test World::Step applies);
// then it takes, among the actions whose cells are clear, the most probable one
// (greedy) or a sample of pi renormalised over them. A robot with no clear action keeps
// its own. So a step collides only when some robot has no clear action (all its
// neighbours and its own cell claimed by lower-ranked robots).
#ifndef DEEPIG_A3C_SHIELD_H_
#define DEEPIG_A3C_SHIELD_H_

#include <vector>

#include "deepig/common/cell.h"
#include "deepig/common/rng.h"
#include "deepig/env/config.h"

namespace deepig::a3c {

// positions: every robot's cell (num_robots); log_probs: num_robots x num_actions;
// actions: the policy's choices, replaced in place where the shield overrides them.
// rng (required when !greedy) draws one number for each blocked robot that has a clear
// move, when !greedy. Returns how many robots' actions it replaced. Throws
// std::invalid_argument for an action outside [0, 4), another action count, or a null
// rng with !greedy.
int ShieldActions(const Config& config, const std::vector<Cell>& positions, const float* log_probs,
                  int num_actions, bool greedy, Rng* rng, int* actions);

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_SHIELD_H_
