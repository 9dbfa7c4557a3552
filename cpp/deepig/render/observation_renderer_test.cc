#include "deepig/render/observation_renderer.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "deepig/render/colormap.h"

namespace deepig {
namespace {

// Checks an image against a picture: a digit d is cell d's gray level, '#' is black.
void ExpectPicture(const float* img, const std::vector<std::string>& picture,
                   const std::vector<float>& cell_gray) {
  for (size_t y = 0; y < picture.size(); ++y) {
    for (size_t x = 0; x < picture[y].size(); ++x) {
      const char ch = picture[y][x];
      const float want = ch == '#' ? 0.0f : cell_gray[static_cast<size_t>(ch - '0')];
      EXPECT_EQ(img[y * picture[y].size() + x], want) << "pixel (" << y << ", " << x << ")";
    }
  }
}

TEST(ObservationRendererTest, HandBuilt3x3BarsPixelByPixel) {
  // 3x3 grid on a 9x9 image: every cell is 3x3 pixels; the observer's bar is
  // 3 wide x ceil(3/2) = 2 high at the cell's top (offset (3-2)/2 = 0); another robot's
  // bar is 2 wide x 3 high at the cell's left.
  ObservationRenderer r(3, 3, 9, 9);
  std::vector<float> gray = {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f, 0.7f, 0.8f, 0.9f};
  std::vector<Cell> robots = {{0, 0}, {2, 1}};
  std::vector<float> out(2 * 81, -1.0f);
  r.Render(gray.data(), robots.data(), 2, out.data());
  ExpectPicture(out.data(),
                {"###111222", "###111222", "000111222", "333444555", "333444555", "333444555",
                 "666##7888", "666##7888", "666##7888"},
                gray);
  ExpectPicture(out.data() + 81,
                {"##0111222", "##0111222", "##0111222", "333444555", "333444555", "333444555",
                 "666###888", "666###888", "666777888"},
                gray);
}

TEST(ObservationRendererTest, UnevenCellsAndObserverDrawnLast) {
  // 2x2 grid on 5x5: rows/cols split at floor(5/2) = 2: cells are 2 or 3 pixels.
  ObservationRenderer r(2, 2, 5, 5);
  std::vector<float> gray = {0.1f, 0.2f, 0.3f, 0.4f};
  // Two robots on the same cell (1, 1): 3x3 pixels at rows/cols 2..4.
  std::vector<Cell> robots = {{1, 1}, {1, 1}};
  std::vector<float> out(2 * 25);
  r.Render(gray.data(), robots.data(), 2, out.data());
  // Observer: bar 3 wide x 2 high at row 2 + (3-2)/2 = 2; other: 2 wide x 3 high at col 2.
  const std::vector<std::string> both = {"00111", "00111", "22###", "22###", "22##3"};
  ExpectPicture(out.data(), both, gray);
  ExpectPicture(out.data() + 25, both, gray);
}

TEST(ObservationRendererTest, RankedOthersTellCoLocatedRobotsApart) {
  // As above, with others = "ranked": robot 0 sees robot 1 (a higher index) with its bar
  // at the right edge of the cell, cols 3..4; robot 1 sees robot 0 as before (cols 2..3).
  ObservationRenderer r(2, 2, 5, 5, /*egocentric=*/false, /*ranked_others=*/true);
  EXPECT_TRUE(r.ranked_others());
  std::vector<float> gray = {0.1f, 0.2f, 0.3f, 0.4f};
  std::vector<Cell> robots = {{1, 1}, {1, 1}};
  std::vector<float> out(2 * 25);
  r.Render(gray.data(), robots.data(), 2, out.data());
  ExpectPicture(out.data(), {"00111", "00111", "22###", "22###", "223##"}, gray);
  ExpectPicture(out.data() + 25, {"00111", "00111", "22###", "22###", "22##3"}, gray);
  // Egocentric, 2 pixels a cell: the higher-index robot's 1-pixel bar in the right column.
  ObservationRenderer e(2, 2, 6, 6, /*egocentric=*/true, /*ranked_others=*/true);
  std::vector<Cell> apart = {{0, 0}, {1, 1}};
  std::vector<float> ego(2 * 36, -1.0f);
  e.Render(gray.data(), apart.data(), 2, ego.data());
  ExpectPicture(ego.data(), {"######", "######", "####11", "##0011", "##223#", "##223#"}, gray);
  ExpectPicture(ego.data() + 36, {"#011##", "#011##", "22####", "2233##", "######", "######"},
                gray);
}

TEST(ObservationRendererTest, EgocentricCanvasCentredOnEachRobot) {
  // 2x2 grid, egocentric: a 3x3 canvas of cells on a 6x6 image (2x2 pixels a cell);
  // canvas cell (1, 1) is the observer's, cells beyond the grid are black ('#').
  // Robot 0 at (0, 0) sees the grid in the canvas's lower right; robot 1 at (1, 1) in its
  // upper left. Bars: the observer's 2 wide x 1 high at the top of the centre cell, the
  // other's 1 wide x 2 high at the left of its cell.
  ObservationRenderer r(2, 2, 6, 6, /*egocentric=*/true);
  EXPECT_TRUE(r.egocentric());
  std::vector<float> gray = {0.1f, 0.2f, 0.3f, 0.4f};
  std::vector<Cell> robots = {{0, 0}, {1, 1}};
  std::vector<float> out(2 * 36, -1.0f);
  r.Render(gray.data(), robots.data(), 2, out.data());
  ExpectPicture(out.data(), {"######", "######", "####11", "##0011", "##22#3", "##22#3"}, gray);
  ExpectPicture(out.data() + 36, {"#011##", "#011##", "22####", "2233##", "######", "######"},
                gray);
}

TEST(ObservationRendererTest, CellGrayMeasuredNormalisation) {
  const auto& lut = ViridisGrayLut();
  const double est[4] = {2.0, -0.5, 4.0, 3.0};
  const int counts[4] = {1, 0, 1, 2};
  float out[4];
  ObservationRenderer::CellGray(est, counts, 4, false, out);
  EXPECT_EQ(out[0], lut[0]);    // lo
  EXPECT_EQ(out[1], 1.0f);      // unmeasured: blank
  EXPECT_EQ(out[2], lut[255]);  // hi
  EXPECT_EQ(out[3], lut[128]);  // v = 0.5 -> floor(128.0) = 128
  // One measured value: v = 0.5.
  const int one[4] = {0, 0, 1, 0};
  ObservationRenderer::CellGray(est, one, 4, false, out);
  EXPECT_EQ(out[2], lut[128]);
  EXPECT_EQ(out[0], 1.0f);
  // Estimate mode normalises over every cell: -0.5 is lo.
  ObservationRenderer::CellGray(est, counts, 4, true, out);
  EXPECT_EQ(out[1], lut[0]);
  EXPECT_EQ(out[2], lut[255]);
  EXPECT_EQ(out[0], lut[QuantiseUnit(2.5 / 4.5)]);
}

}  // namespace
}  // namespace deepig
