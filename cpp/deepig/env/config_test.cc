#include "deepig/env/config.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>

namespace deepig {
namespace {

// Expects Validate() to throw std::invalid_argument whose message names `field`.
void ExpectRejected(const std::function<void(Config&)>& edit, const std::string& field) {
  Config c;
  edit(c);
  try {
    c.Validate();
    FAIL() << "config with bad " << field << " was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'" + field + "'"), std::string::npos) << e.what();
  }
}

TEST(ConfigTest, DefaultsAreValidAndMatchSpec) {
  Config c;
  EXPECT_NO_THROW(c.Validate());
  EXPECT_EQ(c.rows, 10);
  EXPECT_EQ(c.cols, 10);
  EXPECT_EQ(c.nt, 140);
  EXPECT_DOUBLE_EQ(c.phi, -0.5);
  EXPECT_DOUBLE_EQ(c.amplitude, 4.0);
  EXPECT_DOUBLE_EQ(c.eta, 0.0);
  EXPECT_EQ(c.obs_height, 42);
  EXPECT_EQ(c.obs_width, 42);
  EXPECT_EQ(c.reward_mode, "individual");
  EXPECT_EQ(c.others, "alike");
}

TEST(ConfigTest, RejectsBadFieldsByName) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  ExpectRejected([](Config& c) { c.rows = 0; }, "rows");
  ExpectRejected([](Config& c) { c.cols = -3; }, "cols");
  ExpectRejected([](Config& c) { c.num_robots = 101; }, "num_robots");
  ExpectRejected([](Config& c) { c.num_robots = 0; }, "num_robots");
  ExpectRejected([](Config& c) { c.eta = -1; }, "eta");
  ExpectRejected([](Config& c) { c.noise_std = -0.1; }, "noise_std");
  ExpectRejected([=](Config& c) { c.noise_std = nan; }, "noise_std");
  ExpectRejected([](Config& c) { c.delta = 0; }, "delta");
  ExpectRejected([](Config& c) { c.nt = 0; }, "nt");
  ExpectRejected([](Config& c) { c.obs_height = 9; }, "obs_height");
  ExpectRejected([](Config& c) { c.obs_width = 5; }, "obs_width");
  ExpectRejected([](Config& c) { c.generator = "plasma"; }, "generator");
  ExpectRejected([](Config& c) { c.reward_mode = "selfish"; }, "reward_mode");
  ExpectRejected([](Config& c) { c.render = "ascii"; }, "render");
  ExpectRejected([](Config& c) { c.view = "third"; }, "view");
  ExpectRejected([](Config& c) { c.others = "first"; }, "others");
  ExpectRejected([](Config& c) { c.estimator = "oracle"; }, "estimator");
  ExpectRejected([](Config& c) { c.amplitude = 0; }, "amplitude");
  ExpectRejected([](Config& c) { c.boxes_min = 6; }, "boxes_min");
  ExpectRejected([](Config& c) { c.gp_lengthscale = 0; }, "gp_lengthscale");
  ExpectRejected([](Config& c) { c.generator = "dataset"; }, "dataset");
  ExpectRejected([](Config& c) { c.collision_penalty = -0.5; }, "collision_penalty");
  ExpectRejected([](Config& c) { c.collision_penalty = 101; }, "collision_penalty");
  ExpectRejected([=](Config& c) { c.collision_penalty = nan; }, "collision_penalty");
}

// The documented limits (docs/semantics.md, "Valid ranges"): finite but extreme values
// that would give NaN rewards or hang the generators are refused by name.
TEST(ConfigTest, RejectsExtremeFiniteValuesByName) {
  ExpectRejected([](Config& c) { c.phi = 1e300; }, "phi");
  ExpectRejected([](Config& c) { c.phi = -1e7; }, "phi");
  ExpectRejected([](Config& c) { c.amplitude = 1e160; }, "amplitude");
  ExpectRejected([](Config& c) { c.noise_std = 1e300; }, "noise_std");
  ExpectRejected([](Config& c) { c.delta = 1e300; }, "delta");
  ExpectRejected([](Config& c) { c.eta = 1e300; }, "eta");
  ExpectRejected([](Config& c) { c.nt = kMaxSteps + 1; }, "nt");
  ExpectRejected([](Config& c) { c.boxes_max = kMaxShapes + 1; }, "boxes_max");
  ExpectRejected([](Config& c) { c.bumps_max = 1 << 30; }, "bumps_max");
  ExpectRejected([](Config& c) { c.box_side_max = 1e300; }, "box_side_max");
  ExpectRejected([](Config& c) { c.gp_lengthscale = 1e-200; }, "gp_lengthscale");
  ExpectRejected([](Config& c) { c.dataset_order = "shuffled"; }, "dataset_order");
  ExpectRejected(
      [](Config& c) {
        c.estimator = "gp";
        c.est_lengthscale = 1e-200;
        c.est_sigma_f = c.est_sigma_n = 1.0;
      },
      "est_lengthscale");
  ExpectRejected(
      [](Config& c) {  // the world's GP would need (nt + 1) x cells doubles beyond 2 GiB
        c.estimator = "gp";
        c.est_lengthscale = c.est_sigma_f = c.est_sigma_n = 1.0;
        c.rows = c.cols = c.obs_height = c.obs_width = 64;
        c.nt = 100000;
      },
      "nt");
  // (nt + 1) x robots histories.
  ExpectRejected(
      [](Config& c) {
        c.nt = kMaxSteps;
        c.num_robots = 50;
      },
      "nt");
  // The limits themselves are valid.
  Config edge;
  edge.phi = -1e6;
  edge.amplitude = 1e6;
  edge.noise_std = 1e6;
  edge.nt = kMaxSteps;
  edge.collision_penalty = kMaxCollisionPenalty;
  EXPECT_NO_THROW(edge.Validate());
  edge.collision_penalty = 0;
  EXPECT_NO_THROW(edge.Validate());
}

TEST(ConfigTest, DatasetChecks) {
  Config c;
  c.generator = "dataset";
  auto small = std::make_shared<std::vector<Grid>>(1, Grid::Zero(9, 20));
  c.dataset = small;
  EXPECT_THROW(c.Validate(), std::invalid_argument);
  auto ok = std::make_shared<std::vector<Grid>>(1, Grid::Zero(10, 10));
  c.dataset = ok;
  EXPECT_NO_THROW(c.Validate());
  c.dataset_block = 2;
  EXPECT_THROW(c.Validate(), std::invalid_argument);
  auto with_nan = std::make_shared<std::vector<Grid>>(1, Grid::Zero(10, 10));
  (*with_nan)[0](3, 4) = std::nan("");
  c.dataset = with_nan;
  c.dataset_block = 1;
  EXPECT_THROW(c.Validate(), std::invalid_argument);
  auto huge = std::make_shared<std::vector<Grid>>(1, Grid::Constant(10, 10, 1e301));
  c.dataset = huge;
  EXPECT_THROW(c.Validate(), std::invalid_argument);
}

}  // namespace
}  // namespace deepig
