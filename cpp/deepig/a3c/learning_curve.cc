#include "deepig/a3c/learning_curve.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <utility>

#include "deepig/a3c/evaluator.h"
#include "deepig/a3c/policy.h"

namespace deepig::a3c {

namespace {

// Whether a CSV header (a trailing '\r' allowed) has the column `name`.
bool HasColumn(const std::string& header, const std::string& name) {
  std::string line = header;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  size_t start = 0;
  while (start <= line.size()) {
    const size_t end = std::min(line.find(',', start), line.size());
    if (line.compare(start, end - start, name) == 0) return true;
    start = end + 1;
  }
  return false;
}

}  // namespace

std::string LearningCurve::Header(bool training_stats) {
  std::string h = "wall_seconds,env_steps,updates,mean_auc,std_auc,collision_rate";
  if (training_stats) {
    h += ",steps_per_second,entropy,policy_loss,value_loss,value_error,grad_norm,mean_reward,"
         "train_collision_rate,unsafe_mass,teacher_prob,lr";
  }
  return h;
}

LearningCurve::LearningCurve(const Config& env, const nn::ActorCriticConfig& net,
                             CurveOptions options)
    : env_(env),
      net_(net),
      num_params_(nn::ActorCriticLayout(net).num_params()),
      options_(std::move(options)),
      seeds_(EvalSeeds(options_.eval_episodes, options_.eval_seed_base)) {}

void LearningCurve::Start(double wall_seconds, int64_t env_steps) {
  std::lock_guard<std::mutex> lock(mu_);
  last_wall_ = wall_seconds;
  last_steps_ = env_steps;
}

CurveRow LearningCurve::Record(std::vector<float> params, double wall_seconds, int64_t env_steps,
                               int64_t updates, const StatsSummary& train, double lr) {
  std::lock_guard<std::mutex> lock(mu_);
  CurveRow row;
  row.wall_seconds = wall_seconds;
  row.env_steps = env_steps;
  row.updates = updates;
  row.train = train;
  row.lr = lr;
  if (wall_seconds > last_wall_ && env_steps >= last_steps_) {
    row.steps_per_second =
        static_cast<double>(env_steps - last_steps_) / (wall_seconds - last_wall_);
  }
  if (!seeds_.empty()) {
    const Policy policy(net_, std::move(params));
    const EvalResult r = Evaluate(policy, env_, seeds_, options_.eval_greedy, kEvalActionSeed,
                                  options_.shield, options_.shield_rule);
    row.mean_auc = r.mean_auc;
    row.std_auc = r.std_auc;
    row.collision_rate = r.collision_rate;
  }
  last_wall_ = wall_seconds;
  last_steps_ = env_steps;
  Append(row);
  return row;
}

void LearningCurve::Append(const CurveRow& row) const {
  const std::string& path = options_.path;
  if (path.empty()) return;
  std::ifstream probe(path);
  const bool fresh = !probe.good() || probe.peek() == std::ifstream::traits_type::eof();
  // A curve that exists keeps its columns: six when it was begun without the training
  // columns (an older version, or the Ray trainer), fourteen when begun before the
  // unsafe_mass column, fifteen when begun before the teacher_prob column, sixteen when
  // begun before the lr column, all seventeen otherwise (a trainer without training
  // statistics then writes them as 0, as a run's first row has them).
  std::string header;
  if (!fresh) std::getline(probe, header);
  const bool six_columns = fresh ? !options_.training_stats : !HasColumn(header, "entropy");
  const bool unsafe_column = fresh || HasColumn(header, "unsafe_mass");
  const bool teacher_column = fresh || HasColumn(header, "teacher_prob");
  const bool lr_column = fresh || HasColumn(header, "lr");
  probe.close();
  std::ofstream out(path, std::ios::app);
  if (!out) throw std::invalid_argument("cannot write learning curve '" + path + "'");
  if (fresh) out << Header(options_.training_stats) << "\n";
  char line[512];
  std::snprintf(line, sizeof(line), "%.3f,%lld,%lld,%.6f,%.6f,%.6f", row.wall_seconds,
                static_cast<long long>(row.env_steps), static_cast<long long>(row.updates),
                row.mean_auc, row.std_auc, row.collision_rate);
  out << line;
  if (!six_columns) {
    const StatsSummary& t = row.train;
    std::snprintf(line, sizeof(line), ",%.1f,%.6f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6f",
                  row.steps_per_second, t.entropy, t.policy_loss, t.value_loss, t.value_error,
                  t.grad_norm, t.mean_reward, t.collision_rate);
    out << line;
    if (unsafe_column) {
      std::snprintf(line, sizeof(line), ",%.6f", t.unsafe_mass);
      out << line;
    }
    if (unsafe_column && teacher_column) {
      std::snprintf(line, sizeof(line), ",%.6f", t.teacher_prob);
      out << line;
    }
    if (unsafe_column && teacher_column && lr_column) {
      std::snprintf(line, sizeof(line), ",%.6g", row.lr);
      out << line;
    }
  }
  out << "\n";
}

}  // namespace deepig::a3c
