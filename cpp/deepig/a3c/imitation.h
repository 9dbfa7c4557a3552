// Teacher-guided training (docs/training.md, "Learning from a teacher"): an optional
// supervised term of the trainer's loss that pulls the policy towards the move a
// baseline planner (by default the oracle, which reads the true field) takes in the
// same state. The teacher acts only in training: the trained network still acts from
// its own picture, as the paper's does. The states are the learner's own (the robots
// move by the sampled actions, as in DAgger), so the term teaches what to do where the
// learner actually goes. With several robots the teacher decides for all of them in
// robot order (plan/planner.h): robot m's label treats the teacher's own choices for
// robots 0..m-1 as taken cells, not the moves the learner sampled for them.
//
// The term is
//   imitation_coef * -log pi(a_teacher | s)
// for every robot-step: the cross-entropy between the teacher's move and the policy.
//
// A second term learns from what each move is worth to the teacher rather than from its
// one move (teacher_value_coef; the oracle and the posterior planner score their moves,
// plan/planner.h):
//   teacher_value_coef * (max_a Q(a) - sum_a pi(a | s) Q(a)),
// Q(a) being the teacher's lookahead value of move a (the oracle's on the true field,
// the posterior planner's averaged over its sampled fields). It is the
// policy's expected regret under the teacher's values, and its gradient is the
// all-action policy gradient with Q as the critic. Where the learner cannot tell two
// fields apart, the best it can do under the cross-entropy is the teacher's most
// frequent move, under this term the move of the highest average value over those
// fields (docs/training.md, "Learning from a teacher").
#ifndef DEEPIG_A3C_IMITATION_H_
#define DEEPIG_A3C_IMITATION_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "deepig/env/config.h"
#include "deepig/plan/planner.h"

namespace deepig::a3c {

// The planners that can teach (they need no GP hyperparameters): oracle (the default,
// first), posterior (boxes only), meander, smart_random, random. Python's
// deepig.train.IMITATION_TEACHERS.
const std::vector<std::string>& TeacherNames();

// Throws std::invalid_argument naming imitation_teacher for a name not in TeacherNames.
void CheckTeacherName(const std::string& name);

// A teacher for worlds of `config`, its ties broken by a stream drawn from `seed`; the
// posterior teacher draws `samples` fields per decision (the others ignore it). Throws as
// CheckTeacherName, and as plan::MakePlanner for a task or sample count it refuses.
std::unique_ptr<plan::Planner> MakeTeacher(const std::string& name, const Config& config,
                                           uint64_t seed, int samples = 64);

// Adds to dz (d/dlogits through the log-softmax, [actions]) the gradient of
// coef * -log pi(teacher | s), i.e. coef * (pi - onehot(teacher)), and returns that
// term; lp are log pi(.|s). Throws std::out_of_range for teacher outside [0, actions).
double ImitationTerm(const float* lp, int teacher, int actions, double coef, float* dz);

// Adds to dz the gradient of coef * (max_a q[a] - sum_a pi(a|s) q[a]), i.e.
// -coef * pi(b) * (q[b] - sum_a pi(a) q[a]) for each b, and returns that term (>= 0);
// lp are log pi(.|s), q the teacher's move values [actions]. Throws
// std::invalid_argument for a q that is not finite.
double TeacherValueTerm(const float* lp, const double* q, int actions, double coef, float* dz);

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_IMITATION_H_
