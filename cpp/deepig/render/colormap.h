// The viridis palette the observation renderer uses (paper Sec. IV-C): OpenCV's
// COLORMAP_VIRIDIS as a 256-entry table (viridis_table.inc, written from OpenCV by
// tools/gen_viridis_table.py) and its gray levels by OpenCV's COLOR_BGR2GRAY formula, so
// the core renders observations without OpenCV (docs/architecture.md, "Portability");
// colormap_test checks both against OpenCV itself.
#ifndef DEEPIG_RENDER_COLORMAP_H_
#define DEEPIG_RENDER_COLORMAP_H_

#include <array>
#include <cstdint>

namespace deepig {

// Gray value / 255 of colour q after cv::cvtColor(COLOR_BGR2GRAY).
const std::array<float, 256>& ViridisGrayLut();

// The colour of q as (B, G, R).
const std::array<std::array<uint8_t, 3>, 256>& ViridisBgrLut();

// Quantises v in [0, 1] to 0..255 as floor(v * 255 + 0.5), clamped.
inline int QuantiseUnit(double v) {
  const double s = v * 255.0 + 0.5;
  if (!(s > 0.0)) return 0;  // also maps NaN to 0
  if (s >= 255.0) return 255;
  return static_cast<int>(s);
}

}  // namespace deepig

#endif  // DEEPIG_RENDER_COLORMAP_H_
