"""reproduce does not reopen the results files its own summaries name
(``workflows.paper._results_files``), whatever form the output folder was given in."""

from __future__ import annotations

from cdpr_tmd.workflows.paper import _results_files


def test_the_files_of_the_summaries_in_the_output_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "results"
    summary = {
        "sweep": {"file": str(out / "sweep.nc"), "figures": [str(out / "a.png")]},
        "beyond": {"tmds": {"file": str(out / "tmds.nc")}, "x": [{"file": str(out / "y.nc")}]},
        "elsewhere": {"file": str(tmp_path / "other" / "sweep.nc")},  # not in the folder
        "file": 3,  # not a path
    }
    want = {"sweep.nc", "tmds.nc", "y.nc"}
    assert _results_files(summary, out) == want
    assert _results_files(summary, "results") == want  # a relative --out, as the default
