"""MkDocs hooks of the docs site (``mkdocs.yml``, ``hooks:``; not a docs page).

The README is the repository's front page and stays where GitHub shows it: the site
renders it as the page ``readme.md`` at build time (no copy kept in ``docs/``), its
links into ``docs/`` made relative to the site. A docs page's link to
``../README.md`` or to ``../examples/gallery/`` (right on GitHub) is pointed at the
README page or the gallery (examples rendered by mkdocs-gallery). And the pages' way of
naming one another, a code span such as `` `docs/loads.md` ``, becomes a link in the
site (the page's text on GitHub is unchanged).
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path

from mkdocs.structure.files import File

README_PAGE = "readme.md"
GALLERY_SRC = "examples/gallery"
GALLERY_PAGES = "generated/gallery"
_LINK = re.compile(r"(\]\()([^)\s]+)")
_MD_LINK = re.compile(r"(!?)\[([^\]]*)\]\(([^)\s]+)\)")
_CODE_PATH = re.compile(r"(?<!\[)`docs/([\w/.-]+\.md)`(?!\]\()")
_FENCE = re.compile(r"^\s*(```|~~~)")


def readme_markdown(text: str) -> str:
    """The README as a page of the site: a link or image into ``docs/`` loses the
    prefix (``docs/img/x.png`` -> ``img/x.png``); a link to another file of the
    repository (``[the licence](LICENSE)``), which the site does not hold, becomes its
    text with the path as code; web links and anchors are left as written."""

    def fix(m: re.Match) -> str:
        bang, title, target = m.groups()
        if target.startswith("docs/"):
            return f"{bang}[{title}]({target[5:]})"
        if "://" in target or target.startswith(("#", "mailto:")) or bang:
            return m.group(0)
        return f"{title} (`{target}`)"

    return _MD_LINK.sub(fix, text)


def site_link(target: str, page_src: str) -> str | None:
    """The site's link for ``target`` written in the docs page ``page_src`` (its path in
    ``docs/``) when ``target`` leaves ``docs/`` for a file the site renders: the README
    (-> its page), ``examples/gallery/README.md`` (-> the gallery) or a gallery script
    (-> its example page). None for any other target (left as written)."""
    path, _, anchor = target.partition("#")
    if "://" in path or not path:
        return None
    here = posixpath.dirname(page_src)
    repo_path = posixpath.normpath(posixpath.join("docs", here, path))
    if repo_path == "README.md":
        new = README_PAGE
    elif repo_path in (GALLERY_SRC, GALLERY_SRC + "/README.md"):
        new = GALLERY_PAGES + "/index.md"
    elif posixpath.dirname(repo_path) == GALLERY_SRC and repo_path.endswith(".py"):
        new = GALLERY_PAGES + "/" + posixpath.basename(repo_path)[:-3] + ".md"
    else:
        return None
    new = posixpath.relpath(new, here or ".")
    return new + ("#" + anchor if anchor else "")


def code_links(markdown: str, page_src: str, pages: set[str]) -> str:
    """Each code span `` `docs/X.md` `` outside fenced code, where ``X.md`` is one of
    ``pages`` (paths in ``docs/``), as a link to it from the page ``page_src``."""
    here = posixpath.dirname(page_src) or "."
    out, fenced = [], False
    for line in markdown.splitlines(keepends=True):
        if _FENCE.match(line):
            fenced = not fenced
        elif not fenced:
            line = _CODE_PATH.sub(
                lambda m: (
                    f"[`docs/{m.group(1)}`]({posixpath.relpath(m.group(1), here)})"
                    if m.group(1) in pages
                    else m.group(0)
                ),
                line,
            )
        out.append(line)
    return "".join(out)


def on_files(files, config):
    root = Path(config["config_file_path"]).parent
    text = (root / "README.md").read_text(encoding="utf-8")
    files.append(File.generated(config, README_PAGE, content=readme_markdown(text)))
    return files


def on_page_markdown(markdown, page, config, files):
    src = page.file.src_uri

    def fix(m):
        new = site_link(m.group(2), src)
        return m.group(0) if new is None else m.group(1) + new

    pages = {f.src_uri for f in files.documentation_pages()}
    return code_links(_LINK.sub(fix, markdown), src, pages)
