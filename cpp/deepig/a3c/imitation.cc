#include "deepig/a3c/imitation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "deepig/common/choice.h"

namespace deepig::a3c {

const std::vector<std::string>& TeacherNames() {
  static const std::vector<std::string> names = {"oracle", "posterior", "meander", "smart_random",
                                                 "random"};
  return names;
}

void CheckTeacherName(const std::string& name) {
  ChoiceIndex("imitation_teacher", name, TeacherNames());
}

std::unique_ptr<plan::Planner> MakeTeacher(const std::string& name, const Config& config,
                                           uint64_t seed, int samples) {
  CheckTeacherName(name);
  plan::PlannerOptions options;
  options.seed = seed;
  options.samples = samples;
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

double TeacherValueTerm(const float* lp, const double* q, int actions, double coef, float* dz) {
  // pi from the float log-probabilities, renormalised (their sum is 1 only to ~1e-7), so
  // that moves of equal value give exactly no gradient.
  double expected = 0.0, mass = 0.0, best = -std::numeric_limits<double>::infinity();
  for (int a = 0; a < actions; ++a) {
    if (!std::isfinite(q[a])) {
      throw std::invalid_argument("the teacher's value of move " + std::to_string(a) +
                                  " is not finite");
    }
    const double p = std::exp(static_cast<double>(lp[a]));
    mass += p;
    expected += p * q[a];
    best = std::max(best, q[a]);
  }
  expected /= mass;
  for (int a = 0; a < actions; ++a) {
    const double p = std::exp(static_cast<double>(lp[a])) / mass;
    dz[a] += static_cast<float>(-coef * p * (q[a] - expected));
  }
  return coef * (best - expected);
}

}  // namespace deepig::a3c
