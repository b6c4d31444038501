"""Every public name is documented: docstrings of the API, help texts of the CLI, API pages.

What "public" means here (the contract of issue #7):

* the names in ``edgeagree.__all__`` and in the ``__all__`` of every module of the package
  (the compiled ``kernel`` included: its public names are documented too, though the API
  reference skips it);
* for a public class, every attribute defined by the class itself or by a base class of the
  package whose name does not start with ``_`` and that is a function, a classmethod, a
  staticmethod or a property (inherited pydantic/dataclass machinery is not ours);
* every command of the click group ``edgeagree.cli.cli``, walked recursively, and every one of
  its options (its help text) and arguments (named, in any case, in the command's help text).

The API reference (``docs/api/<module>.md``) must list exactly each module's ``__all__``, so
that a name added to a module cannot be missing from the reference.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click
import pytest

import edgeagree
from edgeagree.cli import cli

ROOT = Path(__file__).resolve().parents[1]
API_DIR = ROOT / "docs" / "api"
#: Modules that are internal and have no page in the API reference (their docstrings are
#: still checked).
NO_API_PAGE = {"kernels", "cli", "scenarios"}


def _modules() -> list[str]:
    """Every module of the package, subpackages walked (``"sweep.plan"``), packages included."""
    found = pkgutil.walk_packages(edgeagree.__path__, prefix="edgeagree.")
    # a __main__ module runs its program when imported (python -m edgeagree.cli)
    return sorted(
        m.name.removeprefix("edgeagree.") for m in found if not m.name.endswith(".__main__")
    )


def _documented_roots() -> list[str]:
    """The top-level modules and packages that have an API page (public, not internal)."""
    top = pkgutil.iter_modules(edgeagree.__path__)
    return sorted(m.name for m in top if not m.name.startswith("_") and m.name not in NO_API_PAGE)


def _is_package(name: str) -> bool:
    return hasattr(importlib.import_module(f"edgeagree.{name}"), "__path__")


def _submodules(package: str) -> list[str]:
    mod = importlib.import_module(f"edgeagree.{package}")
    return sorted(
        f"{package}.{m.name}"
        for m in pkgutil.iter_modules(mod.__path__)
        if not m.name.startswith("_")
    )


def _has_doc(obj: Any) -> bool:
    """Whether ``obj`` has a docstring of its own.

    Not :func:`inspect.getdoc`, which inherits a base class's docstring (a pydantic model would
    pass with ``BaseModel``'s), and not the ``Name(field, ...)`` signature that
    :func:`dataclasses.dataclass` writes into an undocumented class.
    """
    doc = vars(obj).get("__doc__") if inspect.isclass(obj) else getattr(obj, "__doc__", None)
    if not isinstance(doc, str) or not doc.strip():
        return False
    return not (inspect.isclass(obj) and doc.startswith(f"{obj.__name__}("))


def _public_names(module: Any) -> list[str]:
    return [n for n in getattr(module, "__all__", []) if not n.startswith("__")]


def _own_members(cls: type) -> Iterator[tuple[str, Any]]:
    """Public callables and properties defined by ``cls`` or a base class of the package."""
    seen: set[str] = set()
    for klass in cls.__mro__:
        if not (klass.__module__ or "").startswith("edgeagree"):
            continue
        for name, raw in vars(klass).items():
            if name.startswith("_") or name in seen:
                continue
            seen.add(name)
            func = raw.__func__ if isinstance(raw, (classmethod, staticmethod)) else raw
            if isinstance(func, property):
                yield name, func.fget
            elif inspect.isfunction(func):
                yield name, func
            elif hasattr(func, "func") and inspect.isfunction(func.func):  # cached_property
                yield name, func.func


def _is_alias(obj: Any) -> bool:
    return getattr(obj, "__module__", "") in ("typing", "collections.abc", "types")


def _api_objects() -> Iterator[tuple[str, Any]]:
    """``(qualified name, object)`` for every public function, class and method."""
    for name in _public_names(edgeagree):
        yield f"edgeagree.{name}", getattr(edgeagree, name)
    for mod_name in _modules():
        module = importlib.import_module(f"edgeagree.{mod_name}")
        yield f"edgeagree.{mod_name}", module
        for name in _public_names(module):
            obj = getattr(module, name)
            qual = f"edgeagree.{mod_name}.{name}"
            if inspect.isclass(obj):
                yield qual, obj
                for attr, member in _own_members(obj):
                    yield f"{qual}.{attr}", member
            elif _is_alias(obj):  # a type alias (Literal[...], Callable[...]) has no docstring
                continue
            elif callable(obj) and not isinstance(obj, click.Command):
                yield qual, obj


def test_the_walk_finds_the_api() -> None:
    # A walk that found nothing would pass vacuously: check it reaches names known to exist.
    names = {q for q, _ in _api_objects()}
    for expected in (
        "edgeagree.Digraph",
        "edgeagree.graph.Digraph.from_edges",
        "edgeagree.edgespace.EdgeSpace.L_hat_e",
        "edgeagree.scenario.Scenario.with_overrides",
        "edgeagree.simulation.simulate_batch",
        "edgeagree.simulation.runs.simulate_batch",
        "edgeagree.sweep.plan.plan_sweep",
        "edgeagree.theory.Certificate.uniform_radius",
    ):
        assert expected in names
    assert len(names) > 150


def test_every_public_function_class_and_method_has_a_docstring() -> None:
    missing = sorted({q for q, obj in _api_objects() if not _has_doc(obj)})
    assert missing == [], f"public names without a docstring: {missing}"


def test_every_module_with_public_names_declares_all() -> None:
    no_all = [
        m for m in _modules() if not hasattr(importlib.import_module(f"edgeagree.{m}"), "__all__")
    ]
    assert no_all == [], f"modules without __all__: {no_all}"


def test_the_docstring_check_catches_an_undocumented_name() -> None:
    # The predicate itself, on objects whose answer is known.
    def documented() -> None:
        """Yes."""

    def bare() -> None:
        pass

    class Thing:
        """A class."""

        def method(self) -> None:
            pass

        @property
        def prop(self) -> int:
            """Documented."""
            return 1

    assert _has_doc(documented) and not _has_doc(bare)
    members = {n: m for n, m in vars(Thing).items() if not n.startswith("_")}
    assert not _has_doc(members["method"]) and _has_doc(members["prop"].fget)

    @dataclass
    class Bare:
        x: int

    class Sub(Thing):
        pass

    assert not _has_doc(Bare) and not _has_doc(Sub) and _has_doc(Thing)


# ---------------------------------------------------------------------- CLI
def _commands(cmd: click.Command, path: str = "edgeagree") -> Iterator[tuple[str, click.Command]]:
    yield path, cmd
    if isinstance(cmd, click.Group):
        for name, sub in sorted(cmd.commands.items()):
            yield from _commands(sub, f"{path} {name}")


def _cli_problems(root: click.Command) -> list[str]:
    problems = []
    for path, cmd in _commands(root):
        help_text = (cmd.help or "").strip()
        if not help_text:
            problems.append(f"{path}: no help text")
        for p in cmd.params:
            if isinstance(p, click.Option) and not p.hidden and not (p.help or "").strip():
                problems.append(f"{path} {p.opts[0]}: no help text")
            if isinstance(p, click.Argument):
                metavar = (p.metavar or p.name or "").upper().rstrip(".")
                if not re.search(rf"\b{re.escape(metavar)}\b", help_text, re.I):
                    problems.append(f"{path} {metavar}: argument not described in the help")
    return problems


def test_the_cli_walk_reaches_every_command() -> None:
    paths = [p for p, _ in _commands(cli)]
    assert paths[0] == "edgeagree"
    for name in ("graph", "reproduce"):
        assert f"edgeagree {name}" in paths


def test_every_cli_command_option_and_argument_has_help() -> None:
    problems = _cli_problems(cli)
    assert problems == [], "\n".join(problems)


def test_the_cli_check_catches_missing_help() -> None:
    @click.group()
    def group() -> None:
        """A group."""

    @group.command()
    @click.argument("thing")
    @click.option("--flag", is_flag=True)
    def sub(thing: str, flag: bool) -> None:
        pass

    assert sorted(_cli_problems(group)) == [
        "edgeagree sub --flag: no help text",
        "edgeagree sub THING: argument not described in the help",
        "edgeagree sub: no help text",
    ]


# ---------------------------------------------------------------------- API pages
def _block_members(text: str, module: str) -> list[str]:
    """The ``members:`` list of the ``::: edgeagree.<module>`` block of a page."""
    head = f"::: edgeagree.{module}\n"
    assert head in text, f"the API page does not render edgeagree.{module}"
    block = text.split(head, 1)[1].split(":::", 1)[0]
    block = block.split("members:", 1)[1] if "members:" in block else ""
    return re.findall(r"^\s+- (\w+)\s*$", block, re.M)


@pytest.mark.parametrize("root", _documented_roots())
def test_api_page_lists_exactly_the_module_all(root: str) -> None:
    page = API_DIR / f"{root}.md"
    assert page.is_file(), f"no API page docs/api/{root}.md"
    text = page.read_text()
    mod = importlib.import_module(f"edgeagree.{root}")
    if not _is_package(root):
        assert _block_members(text, root) == list(mod.__all__)
        return
    # a package: the package itself (members: false), then one block per public module,
    # each listing exactly that module's __all__; together they cover the package's __all__
    listed: set[str] = set()
    for sub in _submodules(root):
        names = _block_members(text, sub)
        assert sorted(names) == sorted(importlib.import_module(f"edgeagree.{sub}").__all__), sub
        listed.update(names)
    assert sorted(set(mod.__all__) - listed) == [], f"{root}: names of __all__ on no block"


def test_every_api_page_is_in_the_nav() -> None:
    nav = (ROOT / "mkdocs.yml").read_text()
    pages = sorted(p.name for p in API_DIR.glob("*.md"))
    assert pages, "no API pages"
    assert [p for p in pages if f"api/{p}" not in nav] == []
