// The learning rate over one Train() call (docs/training.md, "MR-A3C", lr_schedule):
// constant (Table I), or falling from lr to lr_final as the call's budget is spent,
// along a straight line or a half cosine. The budget's fraction is the trainer's
// (Progress::budget_fraction: the larger of the time and agent-step fractions), so a
// resumed run starts its schedule again from lr.
#ifndef DEEPIG_A3C_LR_SCHEDULE_H_
#define DEEPIG_A3C_LR_SCHEDULE_H_

#include <string>
#include <vector>

namespace deepig::a3c {

// In the order of LrScheduleNames (ParseLrSchedule maps a name's index to its value).
enum class LrSchedule { kConstant, kLinear, kCosine };

// The schedules by name, the default first: constant, linear, cosine. Python's
// deepig.train.LR_SCHEDULES.
const std::vector<std::string>& LrScheduleNames();

// The schedule of a name in LrScheduleNames; std::invalid_argument naming lr_schedule
// otherwise.
LrSchedule ParseLrSchedule(const std::string& name);

// The rate at `fraction` of the budget (clamped to [0, 1]):
//   constant: lr
//   linear:   lr + (lr_final - lr) * f
//   cosine:   lr_final + (lr - lr_final) * (1 + cos(pi f)) / 2
double ScheduledLr(LrSchedule schedule, double lr, double lr_final, double fraction);

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_LR_SCHEDULE_H_
