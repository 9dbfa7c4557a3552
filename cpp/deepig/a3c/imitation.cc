#include "deepig/a3c/imitation.h"

#include <cmath>
#include <stdexcept>

namespace deepig::a3c {

const std::vector<std::string>& TeacherNames() {
  static const std::vector<std::string> names = {"oracle", "meander", "smart_random", "random"};
  return names;
}

void CheckTeacherName(const std::string& name) {
  bool known = false;
  std::string list;
  for (const std::string& n : TeacherNames()) {
    known = known || n == name;
    list += (list.empty() ? "" : ", ") + n;
  }
  if (!known) {
    throw std::invalid_argument("invalid trainer option 'imitation_teacher': must be one of " +
                                list + "; got '" + name + "'");
  }
}

std::unique_ptr<plan::Planner> MakeTeacher(const std::string& name, const Config& config,
                                           uint64_t seed) {
  CheckTeacherName(name);
  plan::PlannerOptions options;
  options.seed = seed;
  return plan::MakePlanner(name, config, options);
}

double ImitationTerm(const float* lp, int teacher, int actions, double coef, float* dz) {
  if (teacher < 0 || teacher >= actions) {
    throw std::out_of_range("ImitationTerm: teacher action " + std::to_string(teacher) +
                            " outside [0, " + std::to_string(actions) + ")");
  }
  // d(-log pi_t)/dz_j = pi_j - 1[j = t].
  for (int a = 0; a < actions; ++a) {
    double g = std::exp(static_cast<double>(lp[a]));
    if (a == teacher) g -= 1.0;
    dz[a] += static_cast<float>(coef * g);
  }
  return -coef * static_cast<double>(lp[teacher]);
}

}  // namespace deepig::a3c
