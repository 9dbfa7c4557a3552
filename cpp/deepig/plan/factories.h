// Internal: one factory per planner (defined next to each planner).
#ifndef DEEPIG_PLAN_FACTORIES_H_
#define DEEPIG_PLAN_FACTORIES_H_

#include <memory>

#include "deepig/plan/planner.h"

namespace deepig::plan {

std::unique_ptr<Planner> MakeRandom(const Config& config, const PlannerOptions& options);
std::unique_ptr<Planner> MakeSmartRandom(const Config& config, const PlannerOptions& options);
std::unique_ptr<Planner> MakeMeander(const Config& config, const PlannerOptions& options);
std::unique_ptr<Planner> MakeGpEntropy(const Config& config, const PlannerOptions& options);
std::unique_ptr<Planner> MakeGpMi(const Config& config, const PlannerOptions& options);
std::unique_ptr<Planner> MakeOracle(const Config& config, const PlannerOptions& options);
std::unique_ptr<Planner> MakePosterior(const Config& config, const PlannerOptions& options);

}  // namespace deepig::plan

#endif  // DEEPIG_PLAN_FACTORIES_H_
