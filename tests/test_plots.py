import numpy as np
import pytest

from mmqp.errors import MmqpError
from mmqp.results.plots import (
    figure_png,
    label_panel,
    plot_currents,
    plot_power,
    plot_top_view,
    pyplot,
)
from mmqp.results.report_html import PNG_SIGNATURE
from mmqp.scenario import Scenario
from mmqp.sim import simulate


@pytest.fixture(scope="module")
def run():
    return simulate(Scenario(path="circle", distance=14.0, plant="kinematic"))


@pytest.mark.slow
def test_top_view_is_a_picture_with_content(run, tmp_path):
    out = plot_top_view([("a", run), ("b", run)], tmp_path / "top.png", strokes=10)
    import matplotlib.image as mpimg

    img = mpimg.imread(out)
    assert img.shape[1] > img.shape[0]  # two panels side by side
    assert np.std(img[..., :3]) > 0.05  # not blank


@pytest.mark.slow
def test_unmetered_runs_are_refused_for_energy_plots(run, tmp_path):
    with pytest.raises(MmqpError, match=r"has no 'bus_power' array"):
        plot_power([("kinematic", run)], tmp_path / "p.png")
    with pytest.raises(MmqpError, match=r"has no 'bus_current' array"):
        plot_currents([("kinematic", run)], tmp_path / "c.png", names=["a"])


def test_the_figure_helpers_draw_one_labelled_panel_to_png_bytes():
    plt = pyplot()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="line")
    label_panel(ax, title="t", title_size=9, xlabel="x", ylabel="y", legend={"fontsize": 7})
    assert (ax.get_title(), ax.get_xlabel(), ax.get_ylabel()) == ("t", "x", "y")
    assert ax.get_legend() is not None
    png = figure_png(fig)
    assert png.startswith(PNG_SIGNATURE)
    assert fig.number not in plt.get_fignums()  # the figure was closed
