// Observation renderer (paper Sec. IV-C, Fig. 3; behaviour spec, section Observation).
//
// Each robot sees an H x W grayscale image (default 42 x 42, values in [0, 1]):
// cell (r, c) covers pixel rows [floor(r H / rows), floor((r + 1) H / rows)) and the same
// for columns; a cell's gray level comes from the caller (see CellGray); robots are
// black bars centred in their cell: the observing robot horizontal (cell width x
// ceil(cell height / 2)), every other robot vertical (ceil(cell width / 2) x cell
// height), the observing robot drawn last. Offsets inside a cell round down.
//
// Ranked others (config others = "ranked", docs/semantics.md): a robot with a higher
// index than the observer has its vertical bar at the right edge of its cell instead
// of the centre, so two robots on one cell see different pictures (needs cells at least
// 2 pixels wide to show).
//
// Egocentric view (docs/semantics.md, "Observation"): the same cells and bars on a virtual grid of
// (2 rows - 1) x (2 cols - 1) cells centred on the observing robot, so that its own cell
// is always the centre cell; virtual cells beyond the grid are black (kOutside).
//
// Fast path (global view): the background is built once per call (one template row per grid row,
// copied to every pixel row of the cell) and copied to every robot's slot; only the
// bars differ between robots.
#ifndef DEEPIG_RENDER_OBSERVATION_RENDERER_H_
#define DEEPIG_RENDER_OBSERVATION_RENDERER_H_

#include <vector>

#include "deepig/common/cell.h"

namespace deepig {

class ObservationRenderer {
 public:
  // Gray level of the virtual cells beyond the grid in the egocentric view.
  static constexpr float kOutside = 0.0f;

  ObservationRenderer(int rows, int cols, int height, int width, bool egocentric = false,
                      bool ranked_others = false);

  // cell_gray: rows x cols gray levels (row-major). positions: n robots.
  // out: n x height x width floats, robot m's image at out + m * height * width.
  void Render(const float* cell_gray, const Cell* positions, int n, float* out) const;

  // Gray levels of the paper's rendering: unmeasured cells (count 0) are 1.0; measured
  // cells are normalised over the measured cells' estimates, v = (x - lo) / (hi - lo)
  // (0.5 when hi == lo), quantised and mapped through the viridis gray LUT.
  // With all_cells, every cell is normalised and drawn from its estimate (MB-DeepIG's
  // render = "estimate").
  static void CellGray(const double* estimate, const int* counts, int num_cells, bool all_cells,
                       float* out);

  int height() const { return height_; }
  int width() const { return width_; }
  bool egocentric() const { return egocentric_; }
  bool ranked_others() const { return ranked_others_; }

 private:
  void RenderEgocentric(const float* cell_gray, const Cell* positions, int n, float* out) const;
  enum class Mark { kSelf, kOther, kOtherRight };
  // The mark of robot k in robot m's image.
  Mark OtherMark(int k, int m) const {
    return ranked_others_ && k > m ? Mark::kOtherRight : Mark::kOther;
  }
  // Draws one robot's bar (virtual cell coordinates) into one image.
  void DrawBar(float* img, int vrow, int vcol, Mark mark) const;

  int rows_, cols_, height_, width_;
  bool egocentric_;
  bool ranked_others_;
  int vrows_, vcols_;           // virtual grid: rows x cols, or 2 rows - 1 x 2 cols - 1
  std::vector<int> row_start_;  // vrows + 1 pixel-row boundaries
  std::vector<int> col_start_;  // vcols + 1 pixel-column boundaries
};

}  // namespace deepig

#endif  // DEEPIG_RENDER_OBSERVATION_RENDERER_H_
