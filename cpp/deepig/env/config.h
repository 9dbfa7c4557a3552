// Configuration of one DeepIG environment (paper Sec. II, V-A; behaviour spec
// docs/semantics.md). Every default below is the behaviour spec's default.
#ifndef DEEPIG_ENV_CONFIG_H_
#define DEEPIG_ENV_CONFIG_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "deepig/common/fields.h"

namespace deepig {

// Row-major so that a grid maps onto a numpy (rows, cols) array without transposing.
using Grid = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

enum class GeneratorKind { kBoxes, kGaussian, kGp, kDataset };
enum class RewardMode { kIndividual, kTeam };
enum class EstimatorKind { kMean, kGp };
enum class RenderKind { kMeasurements, kEstimate };
enum class ViewKind { kGlobal, kEgocentric };
enum class OthersKind { kAlike, kRanked };
enum class DatasetOrder { kRandom, kSequential };

// Limits of Config::Validate besides the per-field ranges (docs/semantics.md).
inline constexpr int kMaxSteps = 1'000'000;               // nt
inline constexpr int64_t kMaxHistory = int64_t{1} << 24;  // (nt + 1) x num_robots
inline constexpr int kMaxShapes = 1000;                   // boxes_max, bumps_max
inline constexpr double kMaxRasterValue = 1e300;          // |dataset values|
inline constexpr double kMaxCollisionPenalty = 100.0;     // collision_penalty

struct Config {
  // World.
  int rows = 10;
  int cols = 10;
  double delta = 1.0;  // cell size (m); only used by the collision distance
  int num_robots = 1;
  int nt = 140;      // steps per episode; truncation after step nt
  double eta = 0.0;  // collision iff delta * ||x_m - x_n|| <= eta

  // Field and estimate.
  double phi = -0.5;                // initial estimate of every cell
  double noise_std = 0.0;           // measurement noise (same units as the field)
  double amplitude = 4.0;           // A: generated fields take values in [0, A]
  std::string generator = "boxes";  // boxes | gaussian | gp | dataset
  std::string estimator = "mean";   // mean (DeepIG) | gp (MB-DeepIG: GP posterior mean)
  // MB-DeepIG's GP hyperparameters (cells, field units); all > 0 when estimator = "gp"
  // (deepig.make_config fits them on fresh sample fields of the task when left at 0).
  double est_lengthscale = 0.0;
  double est_sigma_f = 0.0;
  double est_sigma_n = 0.0;

  // Generator parameters, stated for a 10x10 grid; with scale_with_grid they scale
  // linearly with the grid's side (per axis for boxes, with the mean side otherwise).
  bool scale_with_grid = true;
  int boxes_min = 2;
  int boxes_max = 5;
  double box_side_min = 1.0;  // cells
  double box_side_max = 4.0;
  double box_height_min = 0.2;  // fraction of A
  double box_height_max = 1.0;
  int bumps_min = 1;
  int bumps_max = 4;
  double bump_sigma_min = 1.0;  // cells
  double bump_sigma_max = 3.0;
  double bump_weight_min = 0.3;
  double bump_weight_max = 1.0;
  double gp_lengthscale = 2.0;  // cells
  // dataset: one or more rasters; each episode takes a random window of
  // (rows * dataset_block) x (cols * dataset_block) cells, block-averages it to the grid
  // and min-max scales it to [0, A].
  std::shared_ptr<const std::vector<Grid>> dataset;
  int dataset_block = 1;
  // Which raster an episode takes (docs/datasets.md): random (uniform, with
  // replacement) | sequential (an episode reset with seed s takes raster s mod n, an
  // episode that continues the stream takes the raster after the previous one's; in a
  // VecEnv of B worlds, the raster B after it, so the batch takes them in turn).
  std::string dataset_order = "random";

  // Reward and observation.
  std::string reward_mode = "individual";  // individual | team
  // Added to a robot's reward when the cell it measures had no measurement before this
  // step (0 in the paper; a shaping option of the learning study, docs/semantics.md).
  // A collision's -collision_penalty still replaces the whole reward.
  double coverage_bonus = 0.0;
  // Multiplies a robot's non-collision reward at step t (1..nt) by (nt - t + 1) / nt, so
  // that with gamma = 1 the return of an episode is e_0 - AUC / nt: the IG reward paid
  // as the AUC counts it, early information worth more than late (a learning-study
  // option, docs/semantics.md). A collision's penalty is not weighted.
  bool auc_weighted_reward = false;
  // A colliding robot's reward for that step is -collision_penalty, whatever else it
  // earned (1 in the paper's simulation; a learning-study option, docs/semantics.md,
  // "Collision penalty").
  double collision_penalty = 1.0;
  std::string render = "measurements";  // measurements | estimate
  // global: the paper's picture of the whole grid; egocentric: the same cells on a
  // (2 rows - 1) x (2 cols - 1) canvas centred on the observing robot, cells beyond the
  // grid black (docs/semantics.md, "Observation"). Needs obs_height >= 2 rows - 1 (and width).
  std::string view = "global";
  // How the other robots are drawn (docs/semantics.md, "Observation"). alike: every other
  // robot a vertical bar (the paper); ranked: a robot with a lower index than the observer
  // as before, one with a higher index with its bar at the right of its cell, so that two
  // robots on one cell see different pictures and a shared policy can give way by index.
  std::string others = "alike";
  int obs_height = 42;
  int obs_width = 42;

  uint64_t seed = 0;

  // Throws std::invalid_argument naming the offending field.
  void Validate() const;

  // Every field but `dataset` (common/fields.h): the Python properties of deepig.Config
  // and deepig.CONFIG_FIELDS come from this table.
  static const std::vector<FieldSpec<Config>>& Fields();

  GeneratorKind generator_kind() const;
  RewardMode reward_mode_kind() const;
  EstimatorKind estimator_kind() const;
  RenderKind render_kind() const;
  ViewKind view_kind() const;
  OthersKind others_kind() const;
  DatasetOrder dataset_order_kind() const;
  int num_cells() const { return rows * cols; }
};

}  // namespace deepig

#endif  // DEEPIG_ENV_CONFIG_H_
