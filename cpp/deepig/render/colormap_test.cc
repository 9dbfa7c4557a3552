#include "deepig/render/colormap.h"

#include <gtest/gtest.h>

#if DEEPIG_HAVE_OPENCV
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#endif

namespace deepig {
namespace {

#if DEEPIG_HAVE_OPENCV
// The tables are OpenCV's own: applyColorMap and cvtColor on the 256-level ramp.
TEST(ColormapTest, TablesAreOpenCvs) {
  cv::Mat ramp(256, 1, CV_8UC1);
  for (int i = 0; i < 256; ++i) ramp.at<uint8_t>(i, 0) = static_cast<uint8_t>(i);
  cv::Mat colour, gray;
  cv::applyColorMap(ramp, colour, cv::COLORMAP_VIRIDIS);
  cv::cvtColor(colour, gray, cv::COLOR_BGR2GRAY);
  for (int i = 0; i < 256; ++i) {
    const cv::Vec3b c = colour.at<cv::Vec3b>(i, 0);
    EXPECT_EQ(ViridisBgrLut()[i], (std::array<uint8_t, 3>{c[0], c[1], c[2]})) << i;
    EXPECT_EQ(ViridisGrayLut()[i], static_cast<float>(gray.at<uint8_t>(i, 0)) / 255.0f) << i;
  }
}
#endif

TEST(ColormapTest, ViridisEndpointsAndGrayConversion) {
  const auto& bgr = ViridisBgrLut();
  const auto& gray = ViridisGrayLut();
  // Viridis runs from dark purple (68, 1, 84 in RGB) to yellow (253, 231, 37).
  EXPECT_NEAR(bgr[0][2], 68, 2);
  EXPECT_NEAR(bgr[0][1], 1, 2);
  EXPECT_NEAR(bgr[0][0], 84, 2);
  EXPECT_NEAR(bgr[255][2], 253, 2);
  EXPECT_NEAR(bgr[255][1], 231, 2);
  EXPECT_NEAR(bgr[255][0], 37, 2);
  for (int i = 0; i < 256; ++i) {
    // OpenCV's BGR2GRAY on 8 bits: (R*4899 + G*9617 + B*1868 + 8192) >> 14.
    const int y = (bgr[i][2] * 4899 + bgr[i][1] * 9617 + bgr[i][0] * 1868 + 8192) >> 14;
    EXPECT_EQ(gray[i], static_cast<float>(y) / 255.0f) << i;
    if (i > 0) {
      EXPECT_GE(gray[i], gray[i - 1]) << "viridis luminance never falls";
    }
  }
}

TEST(ColormapTest, Quantise) {
  EXPECT_EQ(QuantiseUnit(0.0), 0);
  EXPECT_EQ(QuantiseUnit(1.0), 255);
  EXPECT_EQ(QuantiseUnit(0.5), 128);
  EXPECT_EQ(QuantiseUnit(1.0 / 255.0 * 3.49), 3);
  EXPECT_EQ(QuantiseUnit(-2.0), 0);
  EXPECT_EQ(QuantiseUnit(7.0), 255);
}

}  // namespace
}  // namespace deepig
