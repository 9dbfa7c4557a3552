#include "deepig/a3c/lr_schedule.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "deepig/common/choice.h"

namespace deepig::a3c {

const std::vector<std::string>& LrScheduleNames() {
  static const std::vector<std::string> names = {"constant", "linear", "cosine"};
  return names;
}

LrSchedule ParseLrSchedule(const std::string& name) {
  return static_cast<LrSchedule>(ChoiceIndex("lr_schedule", name, LrScheduleNames()));
}

double ScheduledLr(LrSchedule schedule, double lr, double lr_final, double fraction) {
  const double f = std::clamp(std::isfinite(fraction) ? fraction : 1.0, 0.0, 1.0);
  switch (schedule) {
    case LrSchedule::kConstant:
      return lr;
    case LrSchedule::kLinear:
      return lr + (lr_final - lr) * f;
    case LrSchedule::kCosine:
      return lr_final + (lr - lr_final) * 0.5 * (1.0 + std::cos(M_PI * f));
  }
  return lr;
}

}  // namespace deepig::a3c
