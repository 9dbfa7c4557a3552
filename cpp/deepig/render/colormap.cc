#include "deepig/render/colormap.h"

namespace deepig {

namespace {

// OpenCV's 8-bit COLOR_BGR2GRAY in fixed point: (R kR + G kG + B kB + 2^13) >> 14, the
// ITU-R BT.601 weights 0.299, 0.587, 0.114 scaled by 2^14 (colormap_test checks it
// against cv::cvtColor).
constexpr int kGrayR = 4899, kGrayG = 9617, kGrayB = 1868, kGrayShift = 14;

}  // namespace

const std::array<std::array<uint8_t, 3>, 256>& ViridisBgrLut() {
  static const std::array<std::array<uint8_t, 3>, 256> lut = {{
#include "deepig/render/viridis_table.inc"
  }};
  return lut;
}

const std::array<float, 256>& ViridisGrayLut() {
  static const std::array<float, 256> lut = [] {
    std::array<float, 256> out{};
    const auto& bgr = ViridisBgrLut();
    for (int i = 0; i < 256; ++i) {
      const int y = (bgr[i][2] * kGrayR + bgr[i][1] * kGrayG + bgr[i][0] * kGrayB +
                     (1 << (kGrayShift - 1))) >>
                    kGrayShift;
      out[i] = static_cast<float>(y) / 255.0f;
    }
    return out;
  }();
  return lut;
}

}  // namespace deepig
