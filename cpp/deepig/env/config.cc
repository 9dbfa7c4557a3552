#include "deepig/env/config.h"

#include <cmath>
#include <cstdint>
#include <sstream>
#include <stdexcept>

#include "deepig/gp/grid_gp.h"

namespace deepig {

namespace {

[[noreturn]] void Fail(const std::string& field, const std::string& why) {
  throw std::invalid_argument("invalid config field '" + field + "': " + why);
}

template <typename T>
std::string Str(T v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

void RequireFinite(const std::string& field, double v) {
  if (!std::isfinite(v)) Fail(field, "must be finite, got " + Str(v));
}

void RequirePositive(const std::string& field, double v) {
  RequireFinite(field, v);
  if (!(v > 0)) Fail(field, "must be > 0, got " + Str(v));
}

void RequireNonNegative(const std::string& field, double v) {
  RequireFinite(field, v);
  if (v < 0) Fail(field, "must be >= 0, got " + Str(v));
}

// |v| <= hi (and finite): the documented magnitude limit of a real field.
void RequireAtMost(const std::string& field, double v, double hi) {
  RequireFinite(field, v);
  if (std::abs(v) > hi)
    Fail(field, "must be in [-" + Str(hi) + ", " + Str(hi) + "], got " + Str(v));
}

void RequireIn(const std::string& field, double v, double lo, double hi) {
  RequireFinite(field, v);
  if (!(v >= lo && v <= hi)) {
    Fail(field, "must be in [" + Str(lo) + ", " + Str(hi) + "], got " + Str(v));
  }
}

void RequireIntIn(const std::string& field, int64_t v, int64_t lo, int64_t hi) {
  if (v < lo || v > hi) {
    Fail(field, "must be in [" + Str(lo) + ", " + Str(hi) + "], got " + Str(v));
  }
}

template <typename T>
void RequireOrdered(const std::string& lo_name, T lo, const std::string& hi_name, T hi) {
  if (lo > hi) Fail(lo_name, "must be <= " + hi_name + " (" + Str(lo) + " > " + Str(hi) + ")");
}

}  // namespace

const std::vector<FieldSpec<Config>>& Config::Fields() {
  static const std::vector<FieldSpec<Config>> fields = {
      DEEPIG_FIELD(Config, rows, "grid rows"),
      DEEPIG_FIELD(Config, cols, "grid columns"),
      DEEPIG_FIELD(Config, delta, "cell size (m); only the collision distance uses it"),
      DEEPIG_FIELD(Config, num_robots, "robots N"),
      DEEPIG_FIELD(Config, nt, "steps per episode (truncation after step nt)"),
      DEEPIG_FIELD(Config, eta, "collision iff delta * ||x_m - x_n|| <= eta"),
      DEEPIG_FIELD(Config, phi, "initial estimate of every cell"),
      DEEPIG_FIELD(Config, noise_std, "measurement noise (field units)"),
      DEEPIG_FIELD(Config, amplitude, "A: generated fields take values in [0, A]"),
      DEEPIG_FIELD(Config, generator, "boxes | gaussian | gp | dataset"),
      DEEPIG_FIELD(Config, estimator, "mean (DeepIG) | gp (MB-DeepIG)"),
      DEEPIG_FIELD(Config, est_lengthscale,
                   "MB-DeepIG GP lengthscale (cells; 0: fitted by make_config)"),
      DEEPIG_FIELD(Config, est_sigma_f, "MB-DeepIG GP signal std (0: fitted by make_config)"),
      DEEPIG_FIELD(Config, est_sigma_n, "MB-DeepIG GP noise std (0: fitted by make_config)"),
      DEEPIG_FIELD(Config, scale_with_grid,
                   "generator sizes are for 10x10 and scale with the grid's side"),
      DEEPIG_FIELD(Config, boxes_min, "fewest boxes"),
      DEEPIG_FIELD(Config, boxes_max, "most boxes"),
      DEEPIG_FIELD(Config, box_side_min, "shortest box side (cells)"),
      DEEPIG_FIELD(Config, box_side_max, "longest box side (cells)"),
      DEEPIG_FIELD(Config, box_height_min, "lowest box height (fraction of A)"),
      DEEPIG_FIELD(Config, box_height_max, "highest box height (fraction of A)"),
      DEEPIG_FIELD(Config, bumps_min, "fewest Gaussian bumps"),
      DEEPIG_FIELD(Config, bumps_max, "most Gaussian bumps"),
      DEEPIG_FIELD(Config, bump_sigma_min, "narrowest bump (cells)"),
      DEEPIG_FIELD(Config, bump_sigma_max, "widest bump (cells)"),
      DEEPIG_FIELD(Config, bump_weight_min, "lightest bump weight"),
      DEEPIG_FIELD(Config, bump_weight_max, "heaviest bump weight"),
      DEEPIG_FIELD(Config, gp_lengthscale, "lengthscale of generator gp (cells)"),
      DEEPIG_FIELD(Config, dataset_block, "raster cells per grid cell (block average)"),
      DEEPIG_FIELD(Config, dataset_order, "random | sequential: which raster an episode takes"),
      DEEPIG_FIELD(Config, reward_mode, "individual | team"),
      DEEPIG_FIELD(Config, coverage_bonus,
                   "reward added for measuring a cell no robot has measured"),
      DEEPIG_FIELD(Config, auc_weighted_reward,
                   "weight step t's reward by (nt - t + 1) / nt, the AUC's weighting"),
      DEEPIG_FIELD(Config, collision_penalty, "a colliding robot's reward is -collision_penalty"),
      DEEPIG_FIELD(Config, render, "measurements | estimate"),
      DEEPIG_FIELD(Config, view, "global | egocentric"),
      DEEPIG_FIELD(Config, others, "alike | ranked: how the other robots are drawn"),
      DEEPIG_FIELD(Config, obs_height, "observation height (pixels)"),
      DEEPIG_FIELD(Config, obs_width, "observation width (pixels)"),
      DEEPIG_FIELD(Config, seed, "seed of the environment's random stream"),
  };
  return fields;
}

GeneratorKind Config::generator_kind() const {
  if (generator == "boxes") return GeneratorKind::kBoxes;
  if (generator == "gaussian") return GeneratorKind::kGaussian;
  if (generator == "gp") return GeneratorKind::kGp;
  if (generator == "dataset") return GeneratorKind::kDataset;
  Fail("generator",
       "unknown generator '" + generator + "' (expected boxes, gaussian, gp or dataset)");
}

RewardMode Config::reward_mode_kind() const {
  if (reward_mode == "individual") return RewardMode::kIndividual;
  if (reward_mode == "team") return RewardMode::kTeam;
  Fail("reward_mode", "unknown reward mode '" + reward_mode + "' (expected individual or team)");
}

EstimatorKind Config::estimator_kind() const {
  if (estimator == "mean") return EstimatorKind::kMean;
  if (estimator == "gp") return EstimatorKind::kGp;
  Fail("estimator", "unknown estimator '" + estimator + "' (expected mean or gp)");
}

RenderKind Config::render_kind() const {
  if (render == "measurements") return RenderKind::kMeasurements;
  if (render == "estimate") return RenderKind::kEstimate;
  Fail("render", "unknown render mode '" + render + "' (expected measurements or estimate)");
}

ViewKind Config::view_kind() const {
  if (view == "global") return ViewKind::kGlobal;
  if (view == "egocentric") return ViewKind::kEgocentric;
  Fail("view", "unknown view '" + view + "' (expected global or egocentric)");
}

OthersKind Config::others_kind() const {
  if (others == "alike") return OthersKind::kAlike;
  if (others == "ranked") return OthersKind::kRanked;
  Fail("others", "unknown others mode '" + others + "' (expected alike or ranked)");
}

DatasetOrder Config::dataset_order_kind() const {
  if (dataset_order == "random") return DatasetOrder::kRandom;
  if (dataset_order == "sequential") return DatasetOrder::kSequential;
  Fail("dataset_order",
       "unknown dataset order '" + dataset_order + "' (expected random or sequential)");
}

void Config::Validate() const {
  // The limits of docs/semantics.md, "Valid ranges": inside them every quantity the
  // environment computes stays finite and every buffer stays below a few GiB.
  constexpr int kMaxSide = 4096;
  constexpr double kMaxValue = 1e6;  // amplitude, |phi|, noise_std, delta, eta, sizes
  RequireIntIn("rows", rows, 1, kMaxSide);
  RequireIntIn("cols", cols, 1, kMaxSide);
  RequireIn("delta", delta, 1e-9, kMaxValue);
  if (num_robots < 1) Fail("num_robots", "must be >= 1, got " + Str(num_robots));
  if (num_robots > num_cells()) {
    Fail("num_robots", Str(num_robots) + " robots do not fit on distinct cells of a " + Str(rows) +
                           "x" + Str(cols) + " grid");
  }
  RequireIntIn("nt", nt, 1, kMaxSteps);
  // Position and NRMSE histories hold (nt + 1) x robots entries per world.
  if ((int64_t{nt} + 1) * num_robots > kMaxHistory) {
    Fail("nt", "(nt + 1) x num_robots must be <= " + Str(kMaxHistory) + ", got " +
                   Str((int64_t{nt} + 1) * num_robots));
  }
  RequireIn("eta", eta, 0.0, kMaxValue);
  RequireAtMost("phi", phi, kMaxValue);
  RequireIn("noise_std", noise_std, 0.0, kMaxValue);
  RequireIn("amplitude", amplitude, 1e-9, kMaxValue);

  const GeneratorKind kind = generator_kind();
  RequireIntIn("boxes_min", boxes_min, 1, kMaxShapes);
  RequireIntIn("boxes_max", boxes_max, 1, kMaxShapes);
  RequireOrdered("boxes_min", boxes_min, "boxes_max", boxes_max);
  RequirePositive("box_side_min", box_side_min);
  RequireIn("box_side_max", box_side_max, 0.0, kMaxValue);
  RequireOrdered("box_side_min", box_side_min, "box_side_max", box_side_max);
  RequireNonNegative("box_height_min", box_height_min);
  RequireIn("box_height_max", box_height_max, 0.0, kMaxValue);
  RequireOrdered("box_height_min", box_height_min, "box_height_max", box_height_max);
  if (box_height_max > 1.0) Fail("box_height_max", "is a fraction of A and must be <= 1");
  RequireIntIn("bumps_min", bumps_min, 1, kMaxShapes);
  RequireIntIn("bumps_max", bumps_max, 1, kMaxShapes);
  RequireOrdered("bumps_min", bumps_min, "bumps_max", bumps_max);
  RequirePositive("bump_sigma_min", bump_sigma_min);
  RequireIn("bump_sigma_max", bump_sigma_max, 0.0, kMaxValue);
  RequireOrdered("bump_sigma_min", bump_sigma_min, "bump_sigma_max", bump_sigma_max);
  RequirePositive("bump_weight_min", bump_weight_min);
  RequireIn("bump_weight_max", bump_weight_max, 0.0, kMaxValue);
  RequireOrdered("bump_weight_min", bump_weight_min, "bump_weight_max", bump_weight_max);
  RequireIn("gp_lengthscale", gp_lengthscale, gp::kMinLengthscale, gp::kMaxLengthscale);
  if (kind == GeneratorKind::kGp && (rows > 1024 || cols > 1024)) {
    Fail("generator", "gp fields are limited to grids of at most 1024 cells per side");
  }
  RequireIntIn("dataset_block", dataset_block, 1, kMaxSide);
  dataset_order_kind();
  if (kind == GeneratorKind::kDataset) {
    if (!dataset || dataset->empty())
      Fail("dataset", "generator 'dataset' needs at least one raster");
    const long need_r = static_cast<long>(rows) * dataset_block;
    const long need_c = static_cast<long>(cols) * dataset_block;
    for (size_t i = 0; i < dataset->size(); ++i) {
      const Grid& g = (*dataset)[i];
      if (g.rows() < need_r || g.cols() < need_c) {
        Fail("dataset", "raster " + Str(i) + " is " + Str(g.rows()) + "x" + Str(g.cols()) +
                            ", smaller than the " + Str(need_r) + "x" + Str(need_c) +
                            " window that the grid (x dataset_block) needs");
      }
      if (!g.allFinite()) Fail("dataset", "raster " + Str(i) + " contains NaN or inf");
      if (g.cwiseAbs().maxCoeff() > kMaxRasterValue) {
        Fail("dataset", "raster " + Str(i) + " has values beyond +-" + Str(kMaxRasterValue));
      }
    }
  }

  reward_mode_kind();
  if (estimator_kind() == EstimatorKind::kGp) {
    RequireIn("est_lengthscale", est_lengthscale, gp::kMinLengthscale, gp::kMaxLengthscale);
    RequireIn("est_sigma_f", est_sigma_f, gp::kMinSigma, gp::kMaxSigma);
    RequireIn("est_sigma_n", est_sigma_n, gp::kMinSigma, gp::kMaxSigma);
    if (num_cells() > 4096)
      Fail("estimator", "the gp estimator supports grids of up to 4096 cells");
    // The world's GP holds (nt + 1) x robots measurements x cells doubles.
    const int64_t measurements = (int64_t{nt} + 1) * num_robots;
    if (measurements * measurements > gp::kMaxGpStorage) {  // the Cholesky factor
      Fail("nt", "with the gp estimator (nt + 1) x num_robots must be <= 16384, got " +
                     Str(measurements));
    }
    if ((int64_t{nt} + 1) * num_robots * num_cells() > gp::kMaxGpStorage) {
      Fail("nt", "with the gp estimator (nt + 1) x num_robots x cells must be <= " +
                     Str(gp::kMaxGpStorage) + ", got " +
                     Str((int64_t{nt} + 1) * num_robots * num_cells()));
    }
  }
  render_kind();
  others_kind();
  if (!std::isfinite(coverage_bonus) || coverage_bonus < 0 || coverage_bonus > 1) {
    Fail("coverage_bonus", "must be in [0, 1], got " + Str(coverage_bonus));
  }
  if (!std::isfinite(collision_penalty) || collision_penalty < 0 ||
      collision_penalty > kMaxCollisionPenalty) {
    Fail("collision_penalty",
         "must be in [0, " + Str(kMaxCollisionPenalty) + "], got " + Str(collision_penalty));
  }
  if (obs_height < rows) {
    Fail("obs_height", "must be >= rows (" + Str(obs_height) + " < " + Str(rows) + ")");
  }
  if (obs_width < cols)
    Fail("obs_width", "must be >= cols (" + Str(obs_width) + " < " + Str(cols) + ")");
  if (view_kind() == ViewKind::kEgocentric) {
    if (obs_height < 2 * rows - 1) {
      Fail("obs_height", "must be >= 2 rows - 1 with view 'egocentric' (" + Str(obs_height) +
                             " < " + Str(2 * rows - 1) + ")");
    }
    if (obs_width < 2 * cols - 1) {
      Fail("obs_width", "must be >= 2 cols - 1 with view 'egocentric' (" + Str(obs_width) + " < " +
                            Str(2 * cols - 1) + ")");
    }
  }
  if (obs_height > 4096) Fail("obs_height", "must be <= 4096");
  if (obs_width > 4096) Fail("obs_width", "must be <= 4096");
}

}  // namespace deepig
