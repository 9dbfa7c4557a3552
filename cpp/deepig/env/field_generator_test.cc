#include "deepig/env/field_generator.h"

#include <gtest/gtest.h>

#include <set>
#include <stdexcept>

namespace deepig {
namespace {

Config WithGenerator(const std::string& name) {
  Config c;
  c.generator = name;
  return c;
}

TEST(FieldGeneratorTest, ValuesInRangeAndSeedsReproduce) {
  for (const char* name : {"boxes", "gaussian", "gp"}) {
    Config c = WithGenerator(name);
    FieldGenerator gen(c);
    Rng a(5), b(5), other(6);
    Grid fa, fb, fo;
    bool any_differs = false;
    for (int ep = 0; ep < 50; ++ep) {
      gen.Generate(&a, &fa);
      gen.Generate(&b, &fb);
      gen.Generate(&other, &fo);
      ASSERT_EQ(fa.rows(), 10);
      ASSERT_EQ(fa.cols(), 10);
      EXPECT_TRUE(fa == fb) << name;
      any_differs |= !(fa == fo);
      EXPECT_GE(fa.minCoeff(), 0.0) << name;
      EXPECT_LE(fa.maxCoeff(), c.amplitude + 1e-12) << name;
      if (std::string(name) != "boxes") {
        EXPECT_NEAR(fa.maxCoeff(), c.amplitude, 1e-9) << name;
      }
      if (std::string(name) == "gp") {
        EXPECT_NEAR(fa.minCoeff(), 0.0, 1e-12);
      }
    }
    EXPECT_TRUE(any_differs) << name;
  }
}

TEST(FieldGeneratorTest, BoxesShapeAndHeights) {
  Config c = WithGenerator("boxes");
  FieldGenerator gen(c);
  Rng rng(11);
  Grid f;
  for (int ep = 0; ep < 200; ++ep) {
    gen.Generate(&rng, &f);
    std::set<double> heights;
    for (int i = 0; i < f.size(); ++i) {
      const double v = f.data()[i];
      if (v != 0.0) heights.insert(v);
    }
    // 2-5 boxes, each with its own height; a box can hide another entirely.
    EXPECT_GE(heights.size(), 1u);
    EXPECT_LE(heights.size(), 5u);
    for (double h : heights) {
      EXPECT_GE(h, 0.2 * c.amplitude);
      EXPECT_LT(h, 1.0 * c.amplitude);
    }
    // At most 5 boxes of at most 4x4 cells: at most 80 non-zero cells, at least 1.
    const long nonzero = (f.array() != 0.0).count();
    EXPECT_GE(nonzero, 1);
    EXPECT_LE(nonzero, 80);
  }
}

TEST(FieldGeneratorTest, BoxesScaleWithGrid) {
  Config c = WithGenerator("boxes");
  c.rows = c.cols = 40;
  c.obs_height = c.obs_width = 80;
  FieldGenerator gen(c);
  Rng rng(3);
  Grid f;
  long max_nonzero = 0;
  for (int ep = 0; ep < 100; ++ep) {
    gen.Generate(&rng, &f);
    max_nonzero = std::max<long>(max_nonzero, (f.array() != 0.0).count());
  }
  // Sides are 4-16 cells on a 40x40 grid, so fields cover far more than 80 cells.
  EXPECT_GT(max_nonzero, 300);
  EXPECT_LE(max_nonzero, 5 * 16 * 16);
}

TEST(FieldGeneratorTest, DatasetWindowBlockAverageAndScale) {
  Config c = WithGenerator("dataset");
  c.rows = 2;
  c.cols = 2;
  c.dataset_block = 2;
  // A 4x4 raster: the only window is the whole raster; 2x2 blocks average to 1, 2, 3, 5.
  Grid raster(4, 4);
  raster << 1, 1, 2, 2,  //
      1, 1, 2, 2,        //
      3, 3, 4, 6,        //
      3, 3, 6, 4;
  c.dataset = std::make_shared<std::vector<Grid>>(1, raster);
  c.Validate();
  FieldGenerator gen(c);
  Rng rng(1);
  Grid f;
  gen.Generate(&rng, &f);
  EXPECT_DOUBLE_EQ(f(0, 0), 0.0);
  EXPECT_DOUBLE_EQ(f(0, 1), 1.0);
  EXPECT_DOUBLE_EQ(f(1, 0), 2.0);
  EXPECT_DOUBLE_EQ(f(1, 1), 4.0);
}

TEST(FieldGeneratorTest, DatasetWindowsVary) {
  Config c = WithGenerator("dataset");
  Grid raster(30, 30);
  for (int r = 0; r < 30; ++r)
    for (int col = 0; col < 30; ++col) raster(r, col) = r * r + 3.0 * col;
  c.dataset = std::make_shared<std::vector<Grid>>(1, raster);
  FieldGenerator gen(c);
  Rng rng(2);
  Grid f;
  std::set<double> firsts;
  for (int ep = 0; ep < 30; ++ep) {
    gen.Generate(&rng, &f);
    EXPECT_DOUBLE_EQ(f.minCoeff(), 0.0);
    EXPECT_DOUBLE_EQ(f.maxCoeff(), 4.0);
    firsts.insert(f(0, 1));
  }
  EXPECT_GT(firsts.size(), 3u);
}

// Constant rasters 0, 1, 2 (plus a ramp so that scaling keeps them apart): the field
// tells which raster an episode took.
Config ThreeRasters() {
  Config c = WithGenerator("dataset");
  c.rows = 2;
  c.cols = 2;
  auto rasters = std::make_shared<std::vector<Grid>>();
  for (int k = 0; k < 3; ++k) {
    Grid g(2, 2);
    g << 0, 1, 2, 3 + k;
    rasters->push_back(g);
  }
  c.dataset = rasters;
  return c;
}

TEST(FieldGeneratorTest, DatasetRasterChosenOrDrawn) {
  Config c = ThreeRasters();
  c.Validate();
  FieldGenerator gen(c);
  Rng rng(3);
  Grid f;
  for (int64_t k = 0; k < 7; ++k) {
    EXPECT_EQ(gen.Generate(&rng, &f, k), k % 3);
    EXPECT_DOUBLE_EQ(f(1, 0), 4.0 * 2.0 / static_cast<double>(3 + k % 3));  // 2 x A / max
  }
  std::set<int64_t> drawn;
  for (int ep = 0; ep < 60; ++ep) {
    const int64_t k = gen.Generate(&rng, &f);
    ASSERT_GE(k, 0);
    ASSERT_LT(k, 3);
    drawn.insert(k);
  }
  EXPECT_EQ(drawn.size(), 3u);
  Config boxes = WithGenerator("boxes");
  EXPECT_EQ(FieldGenerator(boxes).Generate(&rng, &f), -1);
}

TEST(FieldGeneratorTest, SubnormalAndHugeRastersScaleToFiniteFields) {
  for (double scale : {1e-320, 2e299}) {
    Config c = WithGenerator("dataset");
    c.rows = c.cols = 2;
    Grid raster(2, 2);
    raster << 1, 2, 3, 4;
    c.dataset = std::make_shared<std::vector<Grid>>(1, raster * scale);
    c.Validate();
    Rng rng(1);
    Grid f;
    FieldGenerator(c).Generate(&rng, &f);
    EXPECT_TRUE(f.allFinite()) << scale;
    EXPECT_DOUBLE_EQ(f.maxCoeff(), 4.0);
    EXPECT_DOUBLE_EQ(f.minCoeff(), 0.0);
  }
}

TEST(FieldGeneratorTest, DatasetOrderIsValidated) {
  Config c = ThreeRasters();
  c.dataset_order = "shuffled";
  EXPECT_THROW(c.Validate(), std::invalid_argument);
  c.dataset_order = "sequential";
  EXPECT_NO_THROW(c.Validate());
}

}  // namespace
}  // namespace deepig
