"""The figure formats reproduce writes: PNG by default, SVG too with --svg."""

from __future__ import annotations

import matplotlib.pyplot as plt

from cdpr_tmd.output.plots import FORMATS, figure_formats, save_figures


def _figs():
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    return {"line": fig}


def test_save_figures_default_formats_and_the_context(tmp_path):
    a, b, c = (tmp_path / n for n in "abc")
    assert [p.name for p in save_figures(_figs(), a)] == [f"line.{f}" for f in FORMATS]
    with figure_formats(("png",)):
        assert [p.name for p in save_figures(_figs(), b)] == ["line.png"]
        # explicit formats still win inside the context
        assert [p.name for p in save_figures(_figs(), c, ["svg"])] == ["line.svg"]
    # the default is back after the context
    assert [p.name for p in save_figures(_figs(), c)] == ["line.png", "line.svg"]
    assert sorted(p.name for p in b.iterdir()) == ["line.png"]


def test_figure_formats_reset_after_an_error(tmp_path):
    try:
        with figure_formats(("png",)):
            raise RuntimeError("boom")
    except RuntimeError:
        pass
    assert [p.suffix for p in save_figures(_figs(), tmp_path)] == [".png", ".svg"]


def test_reproduce_cli_passes_svg(monkeypatch, tmp_path):
    import cdpr_tmd.workflows.paper as paper
    from cdpr_tmd.cli.main import main

    seen = []

    class Stop(Exception):
        pass

    def fake_reproduce(cfg, out, **kw):
        seen.append(kw["svg"])
        raise Stop

    monkeypatch.setattr(paper, "reproduce", fake_reproduce)
    for extra, want in (([], False), (["--svg"], True)):
        try:
            main(["reproduce", "--out", str(tmp_path / "o"), "--paper-only", "--quiet", *extra])
        except Stop:
            pass
        assert seen[-1] is want
