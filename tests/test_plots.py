import matplotlib.image
import numpy as np

from fpjax.viewer.plots import plot_part


def test_part_picture(dome_part, tmp_path):
    instance, mesh = dome_part
    path = tmp_path / "dome.png"
    plot_part(instance, mesh, str(path), highlight="L2-P18")
    image = matplotlib.image.imread(path)
    assert image.shape[:2] == (616, 1430)  # 13 x 5.6 in at 110 dpi
    # Not blank: the red prerequisites and the black tool-path are there.
    rgb = image[..., :3]
    red = (rgb[..., 0] > 0.8) & (rgb[..., 1] < 0.3) & (rgb[..., 2] < 0.3)
    black = rgb.max(axis=-1) < 0.15
    assert red.sum() > 200 and black.sum() > 200 and np.std(rgb) > 0.05
