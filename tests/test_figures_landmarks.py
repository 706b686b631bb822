"""The landmark figures say what they show without text over the data."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

from ceilnav.figures.landmarks import plot_fb_separation  # noqa: E402


def test_fb_separation_explains_the_pixel_line_in_the_legend():
    fig, ax = plt.subplots(figsize=(10.0, 3.6))
    try:
        plot_fb_separation(ax=ax)
        fig.canvas.draw()
        assert len(ax.texts) == 0  # no label drawn over the bars
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "one camera pixel (1.225 mm)" in labels
        # the legend sits above every bar
        legend_box = ax.get_legend().get_window_extent()
        for bar in ax.patches:
            assert bar.get_window_extent().y1 <= legend_box.y0 + 1.0
    finally:
        plt.close(fig)
