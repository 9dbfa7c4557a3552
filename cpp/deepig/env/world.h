// One DeepIG environment: N robots on a rows x cols grid measuring a field P
// (paper Sec. II and IV-B; behaviour spec, sections World, Field P and estimate, Reward).
//
// Step t: every robot moves simultaneously (0 up, 1 left, 2 down, 3 right; a move off
// the grid stays), then every robot measures its cell; the estimate P~ and the NRMSE
// e_t are updated; each robot gets its IG reward
//   individual: r_m = clip(e_{t-1} - e_t^(m), 0, 1), e_t^(m) = NRMSE with only robot m's
//               new measurement added to the measurements up to t-1;
//   team:       r_m = clip(e_{t-1} - e_t, 0, 1);
// plus coverage_bonus if its cell had no measurement before the step (default 0);
// times (nt - t + 1) / nt with auc_weighted_reward (default off);
// and a robot within eta of another (delta * ||x_m - x_n|| <= eta) gets
// -collision_penalty (default 1) instead.
// The episode is truncated after step nt; there is no termination.
#ifndef DEEPIG_ENV_WORLD_H_
#define DEEPIG_ENV_WORLD_H_

#include <cstdint>
#include <memory>
#include <vector>

#include "deepig/common/cell.h"
#include "deepig/common/rng.h"
#include "deepig/env/config.h"
#include "deepig/env/field_generator.h"
#include "deepig/env/mean_estimate.h"
#include "deepig/gp/grid_gp.h"
#include "deepig/render/observation_renderer.h"

namespace deepig {

class World {
 public:
  static constexpr int kNumActions = 4;

  // Validates the config (std::invalid_argument naming the field). The world is not
  // usable until Reset.
  explicit World(const Config& config);

  // Reseeds this world's random stream and starts a new episode.
  void Reset(uint64_t seed);
  // Starts a new episode, continuing the random stream.
  void Reset();
  // Starts an episode on a given field and start cells (for tests and replays).
  // Throws std::invalid_argument if the shapes are wrong, a start is off the grid, or
  // two starts share a cell.
  void ResetTo(const Grid& field, const std::vector<Cell>& starts);

  // Applies one action per robot. Throws std::invalid_argument for an action outside
  // [0, 4) and std::logic_error after truncation or before the first reset; in both
  // cases the state is unchanged.
  void Step(const int* actions);

  // The cell a robot at `from` reaches with `action` (a move off the grid stays), and
  // whether two cells are within the collision distance (delta * ||a - b|| <= eta): the
  // rules Step applies, for code that plans moves (the collision shield).
  static Cell MoveTarget(const Config& config, const Cell& from, int action);
  static bool WithinCollisionDistance(const Config& config, const Cell& a, const Cell& b);
  // Throws std::invalid_argument naming the first of num_robots actions outside [0, 4)
  // (Step's check, shared with the collision shield).
  static void CheckActions(int num_robots, const int* actions);

  // Renders every robot's observation into out (num_robots x obs_height x obs_width).
  void RenderObservations(float* out) const;

  const Config& config() const { return config_; }
  int num_robots() const { return config_.num_robots; }
  bool started() const { return started_; }
  int t() const { return t_; }
  bool truncated() const { return t_ >= config_.nt; }
  const Grid& field() const { return field_; }
  // The dataset raster this episode's field came from (generator "dataset"), else -1;
  // -1 too after ResetTo.
  int64_t field_index() const { return field_index_; }
  // dataset_order "sequential": how far Reset() (continuing the stream) moves through
  // the rasters; a VecEnv of B worlds sets B, so that its episodes take them in turn.
  void set_dataset_stride(int64_t stride) { dataset_stride_ = stride < 1 ? 1 : stride; }
  // The measurements' per-cell means and counts (what the "measurements" render draws).
  const MeanEstimate& estimate() const { return estimate_; }
  // The estimate P~ that the NRMSE and the reward use: the per-cell means (DeepIG) or
  // the GP posterior mean (MB-DeepIG, estimator = "gp").
  const std::vector<double>& estimate_values() const {
    return gp_ ? gp_->mean() : estimate_.values();
  }
  // The MB-DeepIG GP, or null for the mean estimator.
  const gp::GridGp* gp() const { return gp_.get(); }
  const std::vector<Cell>& positions() const { return positions_; }
  // Positions at t = 0..t(), robot-major within a step.
  const std::vector<Cell>& position_history() const { return history_; }
  // NRMSE at t = 0..t().
  const std::vector<double>& nrmse_history() const { return nrmse_history_; }
  double nrmse() const { return nrmse_history_.back(); }
  // AUC = sum_{t=1..t()} e_t (the paper's learning and evaluation metric).
  double auc() const { return auc_; }
  const std::vector<float>& rewards() const { return rewards_; }
  const std::vector<uint8_t>& collided() const { return collided_; }
  const std::vector<double>& measurements() const { return measurements_; }
  // Robot-steps with a collision in this episode.
  int collisions() const { return collisions_; }
  double coverage() const {
    return static_cast<double>(estimate_.num_measured()) / config_.num_cells();
  }

 private:
  void StartEpisode();
  double Measure(const Cell& c);
  double CurrentNrmse() const;
  int Index(const Cell& c) const { return c.row * config_.cols + c.col; }

  Config config_;
  RewardMode reward_mode_;
  RenderKind render_kind_;
  FieldGenerator generator_;
  ObservationRenderer renderer_;
  Rng rng_;
  // dataset_order "sequential": the raster the next Reset() takes (-1: random order).
  int64_t next_raster_ = -1;
  int64_t field_index_ = -1;
  int64_t dataset_stride_ = 1;

  bool started_ = false;
  int t_ = 0;
  Grid field_;
  MeanEstimate estimate_;
  std::unique_ptr<gp::GridGp> gp_;
  mutable std::vector<double> gp_scratch_;
  std::vector<Cell> positions_;
  std::vector<Cell> next_;
  std::vector<Cell> history_;
  std::vector<double> nrmse_history_;
  double auc_ = 0.0;
  int collisions_ = 0;
  std::vector<float> rewards_;
  std::vector<uint8_t> collided_;
  std::vector<uint8_t> new_cell_;  // scratch: robot m's cell was unmeasured before the step
  std::vector<double> measurements_;
  std::vector<int> perm_;                 // scratch for sampling distinct start cells
  mutable std::vector<float> cell_gray_;  // scratch for rendering
};

}  // namespace deepig

#endif  // DEEPIG_ENV_WORLD_H_
