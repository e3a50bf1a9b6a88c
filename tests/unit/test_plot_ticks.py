"""The written figures: the study figures made at the resolution they are written at,
and log axes' minor ticks at 2 and 5 per decade where matplotlib labels none of them
(``cdpr_tmd.output.plots``)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from cdpr_tmd.output import plots
from cdpr_tmd.output.plots import (
    DPI,
    LOG_MINOR_SUBS,
    colorbar,
    drawing,
    save,
    thin_log_minor_ticks,
)


def _minor(axis) -> np.ndarray:
    lo, hi = sorted(axis.get_view_interval())
    t = np.asarray(axis.get_minorticklocs())
    return t[(t >= lo) & (t <= hi)]


def test_a_figure_is_made_and_written_at_the_written_resolution(tmp_path):
    before = plots.matplotlib.rcParams["figure.dpi"]
    with drawing("test"):
        fig = plots.plt.figure(figsize=(3.0, 2.0))
    assert fig.dpi == DPI
    assert plots.matplotlib.rcParams["figure.dpi"] == before  # the caller's setting kept
    fig.add_subplot().plot([0, 1], [0, 1])
    (p,) = save(fig, [tmp_path / "f.png"])
    with Image.open(p) as im:
        assert im.size == (round(3.0 * DPI), round(2.0 * DPI))


def test_log_minor_ticks_at_two_and_five_per_decade():
    fig = plots.plt.figure()
    ax = fig.add_subplot()
    ax.loglog([1e-3, 10.0], [1.0, 1e4])
    before = _minor(ax.xaxis)
    thin_log_minor_ticks(fig)
    after = _minor(ax.xaxis)
    mantissa = np.round(after / 10.0 ** np.floor(np.log10(after)), 9)
    assert set(mantissa) == set(LOG_MINOR_SUBS)
    assert after.size < before.size and set(np.round(after, 12)) <= set(np.round(before, 12))
    assert set(np.round(_minor(ax.yaxis) / 10.0 ** np.floor(np.log10(_minor(ax.yaxis))), 9)) \
        == set(LOG_MINOR_SUBS)  # fmt: skip
    plots.plt.close(fig)


@pytest.mark.parametrize("lims", [(2.0, 8.0), (0.3, 0.9), (0.3, 4.0), (1.5, 15.0)])
def test_a_log_axis_with_fewer_than_two_powers_in_view_keeps_its_minor_ticks(lims):
    """There matplotlib labels the minor ticks: none is removed."""
    fig = plots.plt.figure()
    ax = fig.add_subplot()
    ax.semilogy([0, 1], lims)
    ax.set_ylim(*lims)
    before = _minor(ax.yaxis)
    thin_log_minor_ticks(fig)
    np.testing.assert_array_equal(_minor(ax.yaxis), before)
    assert before.size >= 4
    plots.plt.close(fig)


def test_linear_axes_and_a_log_colour_bar():
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import LogNorm

    fig = plots.plt.figure()
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, 1])
    cb = colorbar(fig, ScalarMappable(norm=LogNorm(1e-2, 1e2)), ax=ax)
    linear = ax.xaxis.get_minor_locator()
    thin_log_minor_ticks(fig)
    assert ax.xaxis.get_minor_locator() is linear  # a linear axis is left alone
    t = _minor(cb.ax.yaxis)
    assert t.size and set(np.round(t / 10.0 ** np.floor(np.log10(t)), 9)) == set(LOG_MINOR_SUBS)
    plots.plt.close(fig)


def test_a_short_log_colour_bar_keeps_its_labelled_minor_ticks():
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import LogNorm

    fig = plots.plt.figure()
    ax = fig.add_subplot()
    cb = colorbar(fig, ScalarMappable(norm=LogNorm(2.0, 50.0)), ax=ax)
    fig.canvas.draw()
    before = _minor(cb.ax.yaxis)
    thin_log_minor_ticks(fig)
    np.testing.assert_array_equal(_minor(cb.ax.yaxis), before)
    plots.plt.close(fig)
