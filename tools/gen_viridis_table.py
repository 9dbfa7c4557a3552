"""Writes cpp/deepig/render/viridis_table.inc: OpenCV's COLORMAP_VIRIDIS as 256 (B, G, R)
rows, so that the core needs no OpenCV to render observations (docs/architecture.md,
"Portability"). colormap_test checks the table against cv::applyColorMap.

    python tools/gen_viridis_table.py
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

OUT = Path(__file__).resolve().parents[1] / "cpp" / "deepig" / "render" / "viridis_table.inc"


def main() -> None:
    """Writes the table."""
    ramp = np.arange(256, dtype=np.uint8).reshape(256, 1)
    bgr = cv2.applyColorMap(ramp, cv2.COLORMAP_VIRIDIS).reshape(256, 3)
    rows = [f"    {{{b}, {g}, {r}}}," for b, g, r in bgr.tolist()]
    OUT.write_text(
        "// OpenCV's COLORMAP_VIRIDIS, colour q as (B, G, R): written by "
        "tools/gen_viridis_table.py.\n// clang-format off\n"
        + "\n".join(rows)
        + "\n// clang-format on\n"
    )
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
