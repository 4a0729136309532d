"""The calibration's confusion figure: a real PNG that an independent reader opens."""

from __future__ import annotations

import numpy as np
from PIL import Image

from sleeve_edge.figures import confusion_figure


def test_confusion_figure_is_a_png_with_a_drawn_matrix(tmp_path):
    path = tmp_path / "confusion.png"
    confusion_figure(path, [[9, 1, 0], [2, 7, 1], [0, 0, 10]], ["rest", "fist", "point"], cv_accuracy=26 / 30)
    with Image.open(path) as im:
        assert im.format == "PNG" and im.width > 200 and im.height > 150
        rgb = np.asarray(im.convert("RGB"), dtype=np.int32)
    blue = (rgb[..., 2] - rgb[..., 0]) > 80  # the dark cells of the diagonal
    assert blue.mean() > 0.02, "no matrix cells were drawn"
