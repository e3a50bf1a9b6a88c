"""The docs site (``mkdocs.yml``): ``mkdocs build --strict`` with the API reference and
the gallery (every example in ``examples/gallery/`` run), and the build hooks
(``docs/_site/hooks.py``).

The build runs in a copy of the site's sources in a temporary folder (mkdocs-gallery
writes its pages into ``docs/generated/``; the tree stays clean) with the package
imported from this tree's ``src`` (its numba cache shared, so a warm run compiles
nothing). It needs the ``[docs]`` extra, which ``[test]`` pulls in."""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
import time
from html import unescape
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
GALLERY = ROOT / "examples" / "gallery"


def _site_module(name: str, needs: str):
    """A module of ``docs/_site/`` (the build's hooks and griffe extension)."""
    pytest.importorskip(needs)
    spec = importlib.util.spec_from_file_location(
        f"docs_site_{name}", ROOT / f"docs/_site/{name}.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _hooks():
    return _site_module("hooks", "mkdocs")


def _copy_sources(dest: Path) -> None:
    """The site's sources under ``dest``: the config, the README, ``docs/`` (without
    a previous build's gallery) and ``examples/``; ``src`` linked (read by
    mkdocstrings)."""
    shutil.copy2(ROOT / "mkdocs.yml", dest)
    shutil.copy2(ROOT / "README.md", dest)
    shutil.copytree(ROOT / "docs", dest / "docs", ignore=shutil.ignore_patterns("generated"))
    shutil.copytree(ROOT / "examples", dest / "examples",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    (dest / "src").symlink_to(ROOT / "src", target_is_directory=True)


def _mkdocs(cwd: Path, *args: str, timeout: float = 1800) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), MPLBACKEND="Agg",
               NO_MKDOCS_2_WARNING="1")  # fmt: skip
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip


# --- the hooks ---------------------------------------------------------------------


def test_readme_page_links():
    h = _hooks()
    text = (
        "![hero](docs/img/hero.png) see [the guide](docs/guide.md#python-api), "
        "[the licence](LICENSE), [Dask](https://dask.org) and [below](#commands)"
    )
    assert h.readme_markdown(text) == (
        "![hero](img/hero.png) see [the guide](guide.md#python-api), "
        "the licence (`LICENSE`), [Dask](https://dask.org) and [below](#commands)"
    )


def test_code_spans_naming_a_page_become_links():
    h = _hooks()
    pages = {"loads.md", "api/model.md", "index.md"}
    text = (
        "See `docs/loads.md`, `docs/none.md` and [`docs/loads.md`](loads.md).\n"
        "```toml\n# `docs/loads.md`\n```\n"
        "`docs/api/model.md`\n"
    )
    assert h.code_links(text, "guide.md", pages) == (
        "See [`docs/loads.md`](loads.md), `docs/none.md` and [`docs/loads.md`](loads.md).\n"
        "```toml\n# `docs/loads.md`\n```\n"
        "[`docs/api/model.md`](api/model.md)\n"
    )
    assert (
        h.code_links("`docs/loads.md`", "api/model.md", pages) == "[`docs/loads.md`](../loads.md)"
    )


@pytest.mark.parametrize(
    ("target", "page", "expected"),
    [
        ("../README.md", "index.md", "readme.md"),
        ("../README.md#quick-start", "index.md", "readme.md#quick-start"),
        ("../../README.md", "api/index.md", "../readme.md"),
        ("../examples/gallery/README.md", "index.md", "generated/gallery/index.md"),
        ("../examples/gallery/", "index.md", "generated/gallery/index.md"),
        ("../examples/gallery/plot_04_sweep.py", "sweep.md", "generated/gallery/plot_04_sweep.md"),
        ("../../examples/gallery/plot_04_sweep.py", "api/x.md",
         "../generated/gallery/plot_04_sweep.md"),
        ("guide.md", "index.md", None),
        ("../examples/my_case.toml", "index.md", None),
        ("README.md", "index.md", None),  # docs/README.md, not the repository's
        ("https://example.org/README.md", "index.md", None),
        ("#anchor", "index.md", None),
    ],
)  # fmt: skip
def test_site_link(target, page, expected):
    assert _hooks().site_link(target, page) == expected


def test_sphinx_roles_become_optional_autorefs():
    """The docstrings' Sphinx roles, resolved from where they are written (the object,
    its class, its module, the package), as optional cross-references."""
    roles = _site_module("sphinx_roles", "griffe")
    import griffe

    modules = {
        "__init__.py": "",
        "engine.py": "def simulate():\n    pass\n\nclass Result:\n    def at(self):\n        pass\n",
        "case.py": "class Case:\n    def paper(self):\n        pass\n",
    }
    with griffe.temporary_visited_package("pkg", modules) as pkg:
        method = pkg["engine.Result.at"]
        ref = '<autoref optional identifier="{}">`{}`</autoref>'
        for text, expected in [
            (":func:`simulate`", ref.format("pkg.engine.simulate", "simulate")),
            (":meth:`at`", ref.format("pkg.engine.Result.at", "at")),
            (":class:`~pkg.case.Case`", ref.format("pkg.case.Case", "Case")),
            (":class:`~pkg.case.\n    Case`", ref.format("pkg.case.Case", "Case")),
            (":meth:`case.Case.paper`", ref.format("pkg.case.Case.paper", "case.Case.paper")),
            (":meth:`Case.paper() <pkg.case.Case.paper>`",
             ref.format("pkg.case.Case.paper", "Case.paper()")),
            (":func:`simulate()`", ref.format("pkg.engine.simulate", "simulate()")),
            (":func:`numpy.sqrt`", ref.format("numpy.sqrt", "numpy.sqrt")),
            (":data:`O_*`", ":data:`O_*`"),  # not a name: left as written
            ("``name : type``", "``name : type``"),
        ]:  # fmt: skip
            assert roles.convert(text, method) == expected, text


def test_config_is_offline_and_strict():
    """No plugin that fetches at build time (social cards, privacy), no web fonts, and
    every link check a warning, so that ``--strict`` fails on it."""
    yaml = pytest.importorskip("yaml")
    cfg = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    names = {p if isinstance(p, str) else next(iter(p)) for p in cfg["plugins"]}
    assert not names & {"social", "privacy", "material/social", "material/privacy"}
    assert {"search", "gallery", "mkdocstrings"} <= names
    assert cfg["theme"]["font"] is False
    assert cfg["strict"] is True
    assert set(cfg["validation"]["links"].values()) == {"warn"}
    assert cfg["plugins"][[next(iter(p)) if isinstance(p, dict) else p
                           for p in cfg["plugins"]].index("mkdocstrings")]["mkdocstrings"][
        "handlers"]["python"]["options"]["docstring_style"] == "numpy"  # fmt: skip


# --- the build ---------------------------------------------------------------------


@pytest.mark.slow
def test_broken_link_fails_the_strict_build(tmp_path):
    """The site's own link checks, on a two-page site: a link to a missing page and one
    to a missing anchor each fail ``--strict``; fixed, it builds."""
    yaml = pytest.importorskip("yaml")
    cfg = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    small = {k: cfg[k] for k in ("site_name", "strict", "validation", "markdown_extensions")}
    small.update(nav=["index.md", "other.md"], plugins=["search"], theme={"name": "mkdocs"})
    (tmp_path / "mkdocs.yml").write_text(yaml.safe_dump(small), encoding="utf-8")
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "other.md").write_text("# Other\n\n## A section\n", encoding="utf-8")
    for link, needle in (("missing.md", "missing.md"), ("other.md#no-such", "no-such")):
        (docs / "index.md").write_text(f"# Home\n\n[x]({link})\n", encoding="utf-8")
        r = _mkdocs(tmp_path, "-d", str(tmp_path / "site"), timeout=120)
        assert r.returncode != 0, r.stderr
        assert needle in r.stderr
    (docs / "index.md").write_text("# Home\n\n[x](other.md#a-section)\n", encoding="utf-8")
    r = _mkdocs(tmp_path, "-d", str(tmp_path / "site"), timeout=120)
    assert r.returncode == 0, r.stderr


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The whole site built with ``--strict`` (the gallery run): its folder, the build's
    log and its wall time (s)."""
    pytest.importorskip("mkdocs_gallery")
    pytest.importorskip("mkdocstrings_handlers.python")
    pytest.importorskip("material")
    src = tmp_path_factory.mktemp("site_src")
    _copy_sources(src)
    start = time.perf_counter()
    r = _mkdocs(src, "--strict", "-d", str(src / "site"))
    wall = time.perf_counter() - start
    assert r.returncode == 0, r.stderr[-6000:]
    gallery = sum(
        map(float, re.findall(r"examples/gallery/plot_\w+\.py:\s+([0-9.]+) sec", r.stderr))
    )
    print(
        f"\nmkdocs build --strict: {wall:.1f} s, of which the gallery's examples {gallery:.1f} s"
    )
    return src / "site", r.stderr, wall


@pytest.mark.slow
def test_site_has_every_page(site):
    out, _, _ = site
    for page in ("index.html", "readme/index.html", "guide/index.html",
                 "architecture/index.html", "api/numerics/index.html",
                 "generated/gallery/index.html"):  # fmt: skip
        assert (out / page).is_file(), page
    for md in (ROOT / "docs").glob("*.md"):
        assert (out / md.stem / "index.html").is_file() or md.stem == "index", md.name
    readme = (out / "readme/index.html").read_text(encoding="utf-8")
    assert 'src="../img/hero_response_tmd.png"' in readme
    assert (out / "img/hero_response_tmd.png").is_file()
    index = (out / "index.html").read_text(encoding="utf-8")
    assert 'href="readme/"' in index and 'href="generated/gallery/"' in index


@pytest.mark.slow
def test_api_reference_from_the_docstrings(site):
    out, _, _ = site
    html = (out / "api/numerics/index.html").read_text(encoding="utf-8")
    assert 'id="cdpr_tmd.numerics.engine.simulate_batch"' in html
    # numpydoc sections rendered as tables, not as text
    assert "Parameters:" in html or "doc-section-title" in html
    model = (out / "api/model/index.html").read_text(encoding="utf-8")
    assert 'id="cdpr_tmd.model.case.Case"' in model


@pytest.mark.slow
def test_gallery_ran_every_example(site):
    """Each example's page shows its code, its printed output and, where it draws, its
    figures; none failed (mkdocs-gallery fails the build on an example that raises)."""
    out, log, _ = site
    scripts = sorted(GALLERY.glob("plot_*.py"))
    assert len(scripts) >= 9
    for script in scripts:
        page = out / "generated/gallery" / script.stem / "index.html"
        html = page.read_text(encoding="utf-8")
        assert "mkd-glr-script-out" in html, script.name  # what it printed
        images = re.findall(rf'src="\.\./images/(mkd_glr_{script.stem}_\d+\.png)"', html)
        assert images, script.name
        for img in images:
            assert (out / "generated/gallery/images" / img).stat().st_size > 1000
        assert f"examples/gallery/{script.name}" in log  # in the timing summary
    # what the calibration example printed: the preset against the paper's numbers
    html = (out / "generated/gallery/plot_06_calibration/index.html").read_text("utf-8")
    text = unescape(re.sub(r"<[^>]+>", "", html))
    no_tmd = re.search(r"without TMD: paper 162.66 s, preset ([0-9.]+) s", text)
    tmd = re.search(r"the paper's TMD: paper 5.699 s, preset ([0-9.]+) s", text)
    assert no_tmd and tmd, text[-3000:]
    assert float(no_tmd.group(1)) == pytest.approx(162.66, rel=1e-3)
    assert float(tmd.group(1)) == pytest.approx(5.699, rel=1e-3)
    assert "\nidentifiable\n" in text


@pytest.mark.slow
def test_site_needs_no_network(site):
    """No page loads a script, a style sheet or a font from another host."""
    out, _, _ = site
    pattern = re.compile(r'<(?:script|link)[^>]+(?:src|href)="(?:https?:)?//', re.I)
    for page in out.rglob("*.html"):
        assert not pattern.search(page.read_text(encoding="utf-8")), page


@pytest.mark.slow
def test_failing_example_fails_the_build(tmp_path):
    """A gallery example that raises fails the build (as the site's gallery settings
    say), naming it."""
    yaml = pytest.importorskip("yaml")
    pytest.importorskip("mkdocs_gallery")
    cfg = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    gallery = next(p for p in cfg["plugins"] if isinstance(p, dict) and "gallery" in p)
    small = {k: cfg[k] for k in ("site_name", "strict", "validation", "markdown_extensions")}
    small.update(plugins=["search", gallery], theme={"name": "mkdocs"},
                 nav=["index.md", {"Examples": "generated/gallery"}])  # fmt: skip
    (tmp_path / "mkdocs.yml").write_text(yaml.safe_dump(small), encoding="utf-8")
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs/index.md").write_text("# Home\n", encoding="utf-8")
    ex = tmp_path / "examples/gallery"
    ex.mkdir(parents=True)
    (ex / "README.md").write_text("# Examples\n", encoding="utf-8")
    (ex / "plot_ok.py").write_text('"""\n# Fine\n\nPrints.\n"""\n\nprint("fine")\n', "utf-8")
    (ex / "plot_bad.py").write_text('"""\n# Bad\n\nRaises.\n"""\n\nraise ValueError("boom")\n',
                                    "utf-8")  # fmt: skip
    r = _mkdocs(tmp_path, "-d", str(tmp_path / "site"), timeout=300)
    assert r.returncode != 0
    assert "plot_bad.py" in r.stderr + r.stdout
