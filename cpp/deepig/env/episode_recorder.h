// Per-episode metrics of Monte Carlo evaluations (paper Figs. 6-9): the NRMSE curve,
// the AUC, collisions, coverage, the steps until every cell was measured and,
// optionally, the GP posterior entropy after every step (Fig. 7c). Planners and
// learned policies are evaluated through the same recorder, so their numbers are
// computed the same way.
#ifndef DEEPIG_ENV_EPISODE_RECORDER_H_
#define DEEPIG_ENV_EPISODE_RECORDER_H_

#include <cstdint>
#include <memory>
#include <vector>

#include "deepig/env/world.h"
#include "deepig/gp/grid_gp.h"
#include "deepig/gp/kernel.h"

namespace deepig {

// The results of num_episodes episodes of nt steps each.
struct EpisodeBatch {
  int num_episodes = 0;
  int nt = 0;
  std::vector<double> nrmse;        // num_episodes x (nt + 1): e_t for t = 0..nt
  std::vector<double> auc;          // num_episodes: sum_{t=1..nt} e_t
  std::vector<int32_t> collisions;  // num_episodes: robot-steps with a collision
  std::vector<double> coverage;     // num_episodes: measured fraction at the end
  // num_episodes: the first t at which every cell had been measured, -1 if never.
  std::vector<int32_t> cover_step;
  std::vector<double> entropy;  // num_episodes x (nt + 1), only with an entropy GP

  // Sizes every array for b episodes of nt steps (entropy only when with_entropy).
  void Allocate(int b, int steps, bool with_entropy);
};

// Records one episode at a time into row `i` of an EpisodeBatch. Not thread-safe: use
// one recorder per thread.
class EpisodeRecorder {
 public:
  // entropy_gp: when non-null, the recorder conditions a GP with these
  // hyperparameters on every measurement and records its posterior entropy
  // (GridGp::Entropy) at t = 0..nt. Throws std::invalid_argument for bad
  // hyperparameters.
  EpisodeRecorder(const Config& config, const gp::Hyper* entropy_gp);

  // Call right after world.Reset(...): records t = 0.
  void Begin(const World& world);
  // Call after every world.Step(...).
  void Step(const World& world);
  // Writes the finished episode into row i of out (allocated for config.nt steps).
  void Finish(const World& world, int i, EpisodeBatch* out) const;

 private:
  void Record(const World& world);

  int nt_;
  std::unique_ptr<gp::GridGp> gp_;
  std::vector<double> entropy_;
  int cover_step_ = -1;
};

}  // namespace deepig

#endif  // DEEPIG_ENV_EPISODE_RECORDER_H_
