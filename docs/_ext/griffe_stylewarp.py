"""Griffe extension of the documentation build (``mkdocs.yml``): the API reference must document everything.

1. ``stylewarp._core`` is compiled from Rust; griffe reads its type stub (``_core.pyi``), whose methods and
   properties carry signatures but no docstrings. Their docstrings are written once, as the Rust doc comments
   that PyO3 exposes at run time, so they are copied from the imported module into the stub's objects (the
   build needs the package installed, ``pip install -e ".[docs]"``).
2. Every public module, class, function, method and property of the package (and every object of
   ``stylewarp.__all__``, wherever it is defined) must then have a docstring: each one missing is a warning on
   MkDocs' logger, and ``mkdocs build --strict`` fails on it.
   Attributes (dataclass fields, constants) are described in their class's or module's docstring instead.
3. The docstrings' Sphinx roles (``:class:`Motion```, ``:func:`stylewarp.align```) become Markdown: a link to
   the object's entry where it is one of ``stylewarp.__all__`` (or a member of one), else inline code. An
   ``Example:`` section is read as Google style's ``Examples:``, so that its doctest shows as code.
"""

from __future__ import annotations

import importlib
import inspect
import logging
import re
from typing import Any

import griffe

#: A child of MkDocs' logger, whose warnings ``--strict`` counts.
logger = logging.getLogger("mkdocs.plugins.griffe_stylewarp")

PACKAGE = "stylewarp"
COMPILED = ("stylewarp._core",)
ROLE = re.compile(r":(?:class|func|meth|attr|mod|exc|data|obj):`~?([\w.]+)(?:\(\))?`")
EXAMPLE = re.compile(r"^(\s*)Example:[ \t]*$", re.M)


def _public(name: str) -> bool:
    return not name.startswith("_")


def _needs_docstring(obj: griffe.Object | griffe.Alias) -> bool:
    return obj.is_module or obj.is_class or obj.is_function or "property" in obj.labels


def _copy_runtime_docstrings(stub: griffe.Module) -> None:
    """Gives each class, function, method and property of the stub that has no docstring the one of the
    imported object of the same name (a warning if the compiled module cannot be imported)."""
    try:
        module = importlib.import_module(stub.path)
    except ImportError as error:
        logger.warning("%s cannot be imported (%s): build the extension first, pip install -e .", stub.path, error)
        return

    def fill(obj: griffe.Object, runtime: Any) -> None:
        for name, member in obj.members.items():
            if member.is_alias or not hasattr(runtime, name):
                continue
            value = getattr(runtime, name)
            if member.is_class:
                fill(member, value)
            if member.docstring is None and _needs_docstring(member):
                doc = inspect.getdoc(value)
                if doc and doc != inspect.getdoc(type(value)):
                    member.docstring = griffe.Docstring(doc, parent=member)

    fill(stub, module)


def _missing_docstrings(package: griffe.Module) -> list[str]:
    """The paths of the public objects without a docstring."""
    missing: set[str] = set()

    def check(obj: griffe.Object) -> None:
        if _needs_docstring(obj) and not (obj.docstring and obj.docstring.value.strip()):
            missing.add(obj.path)

    def walk(obj: griffe.Object) -> None:
        for name, member in obj.members.items():
            if member.is_alias or not _public(name):
                continue
            check(member)
            if member.is_module or member.is_class:
                walk(member)

    check(package)
    walk(package)
    for name in package.exports or ():
        target = package[name]
        target = target.final_target if target.is_alias else target
        check(target)
        if target.is_class:
            walk(target)
    return sorted(missing)


def _link_roles(package: griffe.Module) -> None:
    """Rewrites the Sphinx roles of every docstring in the package as Markdown links or inline code, and its
    ``Example:`` sections as ``Examples:``."""
    exports = set(package.exports or ())

    def target(name: str) -> str | None:
        parts = name.removeprefix(f"{PACKAGE}.").split(".")
        if parts[0] not in exports:
            return None
        try:
            package[".".join(parts)]
        except (KeyError, griffe.AliasResolutionError):
            return None
        return ".".join([PACKAGE, *parts])

    def rewrite(match: re.Match[str]) -> str:
        name = match.group(1)
        path = target(name)
        return f"[`{name}`][{path}]" if path else f"`{name}`"

    def walk(obj: griffe.Object) -> None:
        if obj.docstring is not None:
            obj.docstring.value = EXAMPLE.sub(r"\1Examples:", ROLE.sub(rewrite, obj.docstring.value))
        for member in obj.members.values():
            if not member.is_alias:
                walk(member)

    walk(package)


class StylewarpDocstrings(griffe.Extension):
    """Copies the compiled module's docstrings into its stub, then warns about every missing docstring."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        """Runs once the package is loaded (griffe ≥ 2)."""
        if pkg.name != PACKAGE or pkg.extra["stylewarp_docs"].get("done"):
            return
        pkg.extra["stylewarp_docs"]["done"] = True
        for path in COMPILED:
            _copy_runtime_docstrings(pkg.modules_collection[path])
        for path in _missing_docstrings(pkg):
            logger.warning("%s has no docstring (the API reference documents every public object)", path)
        _link_roles(pkg)

    def on_package_loaded(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        """The same hook under its griffe 1 name."""
        self.on_package(pkg=pkg, **kwargs)
