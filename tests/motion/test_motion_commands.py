"""``splatwear motion list`` and ``splatwear motion show``."""

from __future__ import annotations

import numpy as np

from splatwear.cli import main
from splatwear.motion import builtin_clips


def test_list_names_every_builtin_clip(capsys):
    assert main(["motion", "list"]) == 0
    out = capsys.readouterr().out
    for name in builtin_clips():
        assert name in out


def test_show_writes_a_strip_of_silhouettes(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "walk.png"
    assert main(["motion", "show", "walk", "--out", str(out), "--frames", "3"]) == 0
    image = np.asarray(Image.open(out).convert("L"))
    height, width = image.shape
    assert width == 3 * height // 2  # 3 columns, 2 rows (front, side) of square panels
    # Each panel holds a body: a good share of dark (drawn) pixels, not a blank or full square.
    panel = height // 2
    for row in range(2):
        for col in range(3):
            tile = image[row * panel : (row + 1) * panel, col * panel : (col + 1) * panel]
            drawn = (tile < 240).mean()
            assert 0.03 < drawn < 0.5
    assert "wrote" in capsys.readouterr().out
