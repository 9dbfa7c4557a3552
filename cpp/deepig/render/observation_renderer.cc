#include "deepig/render/observation_renderer.h"

#include <algorithm>
#include <cstring>

#include "deepig/render/colormap.h"

namespace deepig {

ObservationRenderer::ObservationRenderer(int rows, int cols, int height, int width, bool egocentric,
                                         bool ranked_others)
    : rows_(rows),
      cols_(cols),
      height_(height),
      width_(width),
      egocentric_(egocentric),
      ranked_others_(ranked_others),
      vrows_(egocentric ? 2 * rows - 1 : rows),
      vcols_(egocentric ? 2 * cols - 1 : cols) {
  row_start_.resize(static_cast<size_t>(vrows_) + 1);
  col_start_.resize(static_cast<size_t>(vcols_) + 1);
  for (int r = 0; r <= vrows_; ++r)
    row_start_[r] = static_cast<int>(static_cast<long>(r) * height / vrows_);
  for (int c = 0; c <= vcols_; ++c)
    col_start_[c] = static_cast<int>(static_cast<long>(c) * width / vcols_);
}

void ObservationRenderer::DrawBar(float* img, int vrow, int vcol, Mark mark) const {
  const int y0 = row_start_[vrow], y1 = row_start_[vrow + 1];
  const int x0 = col_start_[vcol], x1 = col_start_[vcol + 1];
  const int ch = y1 - y0, cw = x1 - x0;
  int top = y0, bottom = y1, left = x0, right = x1;
  if (mark == Mark::kSelf) {
    const int bh = (ch + 1) / 2;
    top = y0 + (ch - bh) / 2;
    bottom = top + bh;
  } else {
    const int bw = (cw + 1) / 2;
    left = mark == Mark::kOtherRight ? x1 - bw : x0 + (cw - bw) / 2;
    right = left + bw;
  }
  for (int y = top; y < bottom; ++y)
    std::fill(img + y * width_ + left, img + y * width_ + right, 0.0f);
}

void ObservationRenderer::RenderEgocentric(const float* cell_gray, const Cell* positions, int n,
                                           float* out) const {
  const size_t plane = static_cast<size_t>(height_) * width_;
  for (int m = 0; m < n; ++m) {
    float* img = out + m * plane;
    const int dr = positions[m].row - (rows_ - 1), dc = positions[m].col - (cols_ - 1);
    for (int vr = 0; vr < vrows_; ++vr) {
      float* first = img + static_cast<size_t>(row_start_[vr]) * width_;
      const int gr = vr + dr;
      for (int vc = 0; vc < vcols_; ++vc) {
        const int gc = vc + dc;
        const bool inside = gr >= 0 && gr < rows_ && gc >= 0 && gc < cols_;
        std::fill(first + col_start_[vc], first + col_start_[vc + 1],
                  inside ? cell_gray[gr * cols_ + gc] : kOutside);
      }
      for (int y = row_start_[vr] + 1; y < row_start_[vr + 1]; ++y) {
        std::memcpy(img + static_cast<size_t>(y) * width_, first, sizeof(float) * width_);
      }
    }
    for (int k = 0; k < n; ++k) {
      if (k != m) DrawBar(img, positions[k].row - dr, positions[k].col - dc, OtherMark(k, m));
    }
    DrawBar(img, rows_ - 1, cols_ - 1, Mark::kSelf);
  }
}

void ObservationRenderer::CellGray(const double* estimate, const int* counts, int num_cells,
                                   bool all_cells, float* out) {
  double lo = 0.0, hi = 0.0;
  bool any = false;
  for (int i = 0; i < num_cells; ++i) {
    if (!all_cells && counts[i] == 0) continue;
    if (!any) {
      lo = hi = estimate[i];
      any = true;
    } else {
      lo = std::min(lo, estimate[i]);
      hi = std::max(hi, estimate[i]);
    }
  }
  const auto& lut = ViridisGrayLut();
  const bool flat = !(hi > lo);
  const double range = hi - lo;
  for (int i = 0; i < num_cells; ++i) {
    if (!all_cells && counts[i] == 0) {
      out[i] = 1.0f;
    } else {
      const double v = flat ? 0.5 : (estimate[i] - lo) / range;
      out[i] = lut[QuantiseUnit(v)];
    }
  }
}

void ObservationRenderer::Render(const float* cell_gray, const Cell* positions, int n,
                                 float* out) const {
  if (n <= 0) return;
  if (egocentric_) {
    RenderEgocentric(cell_gray, positions, n, out);
    return;
  }
  const size_t plane = static_cast<size_t>(height_) * width_;
  // Background into robot 0's slot.
  for (int r = 0; r < rows_; ++r) {
    float* first = out + static_cast<size_t>(row_start_[r]) * width_;
    for (int c = 0; c < cols_; ++c) {
      std::fill(first + col_start_[c], first + col_start_[c + 1], cell_gray[r * cols_ + c]);
    }
    for (int y = row_start_[r] + 1; y < row_start_[r + 1]; ++y) {
      std::memcpy(out + static_cast<size_t>(y) * width_, first, sizeof(float) * width_);
    }
  }
  for (int m = 1; m < n; ++m) std::memcpy(out + m * plane, out, sizeof(float) * plane);

  for (int m = 0; m < n; ++m) {
    float* img = out + m * plane;
    // Others first (in robot order), then the observer itself.
    for (int k = 0; k < n; ++k) {
      if (k != m) DrawBar(img, positions[k].row, positions[k].col, OtherMark(k, m));
    }
    DrawBar(img, positions[m].row, positions[m].col, Mark::kSelf);
  }
}

}  // namespace deepig
