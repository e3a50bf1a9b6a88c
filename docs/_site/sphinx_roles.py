"""A griffe extension of the docs site's API reference (``mkdocs.yml``, the python
handler's ``extensions``; not a docs page).

The docstrings are numpydoc and cross-reference in Sphinx's roles
(``:func:`~cdpr_tmd.numerics.engine.simulate```), which mkdocstrings would print as
they stand. Each role becomes an optional cross-reference of mkdocs-autorefs: a link
where the target is on the site, plain code where it is not (never a warning). A name
is resolved as Python would from where it is written: the object, its class, its module,
then the package.
"""

from __future__ import annotations

import re

import griffe

ROLE = re.compile(
    r":(?:py:)?(?:func|class|meth|mod|attr|data|exc|obj|const|type):"
    r"`(~?)([^`<]*?)(?:\s*<([^`>]+)>)?`"
)
NAME = re.compile(r"[A-Za-z_][\w.]*")


def _exists(collection, path: str) -> bool:
    try:
        collection[path]
    except (KeyError, ValueError, griffe.AliasResolutionError, griffe.CyclicAliasError):
        return False  # not a member, or a name imported from outside the package
    return True


def resolve(obj, name: str) -> str:
    """The full path ``name`` means in ``obj``'s docstring: ``name`` itself when it is
    a full path that exists, else the first of ``obj``, its parents (class, module,
    package) that has it as a member, else ``name`` unchanged."""
    collection = obj.modules_collection
    if _exists(collection, name):
        return name
    scope = obj
    while scope is not None:
        candidate = f"{scope.path}.{name}"
        if _exists(collection, candidate):
            return candidate
        scope = scope.parent
    return name


def convert(text: str, obj) -> str:
    """``text`` with every Sphinx role replaced by an optional autoref whose title is
    the role's text (its last part with ``~``), as code."""

    def sub(m: re.Match) -> str:
        tilde, text, target = m.groups()
        if target is None:  # :func:`name` or :func:`~name` (may wrap across lines)
            name = re.sub(r"\s+", "", text)
            call = name.endswith("()")
            name = name.removesuffix("()")
            title = (name.rsplit(".", 1)[-1] if tilde else name) + ("()" if call else "")
        else:  # :meth:`title <target>`
            name, title = target.strip(), " ".join(text.split())
        if not NAME.fullmatch(name):
            return m.group(0)
        return f'<autoref optional identifier="{resolve(obj, name)}">`{title}`</autoref>'

    return ROLE.sub(sub, text)


def _walk(obj):
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _walk(member)


class SphinxRoles(griffe.Extension):
    """Rewrite the roles of every docstring of the package once it is loaded."""

    def on_package(self, *, pkg, **kwargs) -> None:
        for obj in _walk(pkg):
            if obj.docstring is not None and ":" in obj.docstring.value:
                obj.docstring.value = convert(obj.docstring.value, obj)
