// Baseline decision-makers of the paper (Sec. V-B, V-C; behaviour spec, section
// Baselines): random, smart_random, meander, gp_entropy, gp_mi, oracle; and ours:
// posterior (boxes only; docs/semantics.md, Baselines).
//
// A planner reads a World (positions, measurement counts, position history, the field
// for the oracle, the config) and writes one action per robot. It keeps its own state
// (meander strips, the GP of the GP planners), synchronised from the world's position
// history: Act() notices a new episode by itself (t went back, or the start cells
// changed), so a planner can drive a World or an autoresetting VecEnv without being
// told about resets.
//
// Every planner moves only to neighbouring cells on the grid (it never asks for a move
// off the grid, except to stay put when boxed in, see below). With N > 1 robots the
// decisions are sequential in robot order: robot m treats the cells chosen by robots
// 0..m-1 this step as measured and never moves onto a cell "held" by another robot:
// the chosen targets of robots 0..m-1 and the current cells of robots m+1..N-1. Robot m
// then cannot collide with any robot (same cell after the move, eta = 0) by
// construction. With eta > 0 a cell within eta of a held cell counts as held. If every
// neighbour is held, the robot stays (a move off the grid) when it is on the border;
// an interior robot always has a free neighbour for N <= 4 robots.
#ifndef DEEPIG_PLAN_PLANNER_H_
#define DEEPIG_PLAN_PLANNER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "deepig/common/cell.h"
#include "deepig/common/rng.h"
#include "deepig/env/world.h"
#include "deepig/gp/kernel.h"

namespace deepig::plan {

// The most fields the posterior planner may draw per decision (PlannerOptions::samples).
inline constexpr int kMaxPosteriorSamples = 4096;

struct PlannerOptions {
  uint64_t seed = 0;           // tie-breaking and the random planners
  bool has_gp = false;         // gp_entropy, gp_mi: hyperparameters are required
  gp::Hyper gp;                // (learn them with gp::Fit on sample fields of the task)
  int depth = 4;               // oracle, posterior: lookahead (moves)
  double discount = 0.9;       // oracle, posterior: discount per move
  int samples = 64;            // posterior: fields drawn per decision
  double tail_discount = 0.9;  // posterior: per cell beyond the lookahead (0: none)
};

// One candidate move of the robot that is deciding.
struct Move {
  int action = 0;
  Cell target;           // where the robot ends up
  int cell = 0;          // row-major index of target
  bool on_grid = false;  // the move leads to a neighbouring cell (not off the grid)
  bool free = false;     // on_grid and the target is not held by another robot
};

class Planner {
 public:
  explicit Planner(const PlannerOptions& options) : options_(options), rng_(options.seed) {}
  virtual ~Planner() = default;
  virtual const char* name() const = 0;
  // A fresh planner with the same options (sharing read-only precomputed data).
  virtual std::unique_ptr<Planner> Clone() const = 0;

  // Reseeds the planner's random stream.
  void Seed(uint64_t seed) { rng_.Seed(seed); }
  // Starts over on the world's current episode (Act does this by itself on a new episode).
  void Reset(const World& world);
  // Writes world.num_robots() actions (0 up, 1 left, 2 down, 3 right). Throws
  // std::invalid_argument if the world's grid does not match the one the planner was
  // built for, std::logic_error before the world's first reset.
  // With `scores` (num_robots x kNumActions), also writes how much each move is worth to
  // the planner, for a planner that scores its moves (scores_moves(); else
  // std::logic_error): the oracle's lookahead value of each move, 0 for a move that is
  // not free, and 0 for every move of a robot with no free move.
  void Act(const World& world, int* actions, double* scores = nullptr);
  // Whether Act can write move scores (oracle, posterior).
  virtual bool scores_moves() const { return false; }

  const PlannerOptions& options() const { return options_; }

 protected:
  // Hooks. OnEpisode: a new episode starts (history holds t = 0). OnMeasured: a robot
  // measured `cell` (called for every real measurement in history order, and for the
  // targets chosen this step, which become real at the next step).
  virtual void OnEpisode(const World& world) { (void)world; }
  virtual void OnMeasured(int cell) { (void)cell; }
  // Picks robot m's action among moves (all 4; at least one is free). `chosen` holds
  // the cells picked by robots 0..m-1 this step. Must return a free move's action.
  virtual int Choose(const World& world, int m, const Move* moves,
                     const std::vector<int>& chosen) = 0;
  // Whether OnMeasured must be replayed for every measurement (GP planners); the
  // others only need episode starts.
  virtual bool tracks_measurements() const { return false; }

  // Uniformly random one of the indices i in [0, n) with the largest score (ties within
  // a relative 1e-12).
  int ArgmaxRandomTie(const double* score, const bool* allowed, int n);

  // The common end of a lookahead planner's Choose (oracle, posterior; docs/semantics.md's
  // baselines). score: each move's lookahead value, ok: which moves are free. Writes the
  // scores to move_scores_ when asked (0 for a move that is not free). Returns the best
  // move when one gains anything within the horizon; otherwise a move that gets closer to
  // the cell v of the largest discount^(d - 1) x cell_gain(v), d its Manhattan distance
  // from robot m (cell_gain is called only then, for every cell but robot m's); and the
  // best move again when no cell has anything to gain.
  int LookaheadMove(const World& world, int m, const Move* moves, const double* score,
                    const bool* ok, const std::function<double(int)>& cell_gain);

  PlannerOptions options_;
  Rng rng_;
  // Set by Act, during a Choose that must score its moves, to the deciding robot's
  // kNumActions scores (nullptr otherwise); a planner with scores_moves() writes them.
  double* move_scores_ = nullptr;

 private:
  void Sync(const World& world);

  int rows_ = -1, cols_ = -1;
  bool synced_ = false;
  int synced_t_ = 0;
  std::vector<Cell> first_;   // start cells of the synced episode
  std::vector<int> pending_;  // targets chosen at the last Act, not yet seen in history
  std::vector<int> chosen_;
  std::vector<Cell> held_;
  std::vector<int> ties_;
  std::vector<double> cell_score_;   // LookaheadMove's per-cell values
  std::unique_ptr<bool[]> cell_ok_;  // and which cells are candidates
  int cell_ok_size_ = 0;
};

// Names accepted by MakePlanner, in the paper's order.
const std::vector<std::string>& PlannerNames();
// Builds a planner for worlds of `config`. Throws std::invalid_argument for an unknown
// name, missing GP hyperparameters (gp_entropy, gp_mi), or bad options.
std::unique_ptr<Planner> MakePlanner(const std::string& name, const Config& config,
                                     const PlannerOptions& options);

}  // namespace deepig::plan

#endif  // DEEPIG_PLAN_PLANNER_H_
