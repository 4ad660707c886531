"""The package's layout: packages by kind, no import cycle, built-ins found from their folders,
the former flat module paths, and the folders left out of the kernel digest."""

from __future__ import annotations

import ast
import dataclasses
import importlib
import pkgutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import usvhunt
from usvhunt import _jit, _moved, parts
from usvhunt.engine import OPTIONS, KernelConfig

PACKAGE = Path(usvhunt.__file__).resolve().parent


def _module_name(path: Path) -> str:
    names = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(names[:-1] if names[-1] == "__init__" else names)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports, at any depth (function-level imports too)."""
    graph = {}
    for name, path in MODULES.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    target = ".".join([*base, *([node.module] if node.module else [])])
                else:
                    target = node.module or ""
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    found.add(sub if sub in MODULES else target)
            elif isinstance(node, ast.Import):
                found.update(alias.name for alias in node.names)
        graph[name] = {m for m in found if m in MODULES and m != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while (w := stack.pop()) != v:
                component.append(w)
            if component:
                found.append(sorted([v, *component]))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_cycle_finder_finds_a_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_between_the_packages_modules():
    graph = import_graph()
    # the graph sees relative, absolute and function-level imports
    assert "usvhunt.parts" in graph["usvhunt.laws.paper"]
    assert "usvhunt.laws.slots" in graph["usvhunt.parts"]  # imported inside a method
    assert "usvhunt.studies.manoeuvre" in graph["usvhunt.cli"]
    assert cycles(graph) == []


@pytest.mark.slow
def test_every_module_imports_in_a_fresh_interpreter():
    """Each module imported first, in an interpreter where no other module of the package was
    imported before (only the parent packages, as Python imports them), finishes importing.

    Python imports ``usvhunt`` itself before any of its modules, always in the same order, so
    a module that ``import usvhunt`` loads is imported first only in that one order: it is
    covered by importing the package. Every other module is imported first on its own.
    """
    names = [n for n in MODULES if not n.endswith("__main__")]  # those run the CLI
    code = textwrap.dedent(
        f"""
        import importlib, sys

        def forget():
            for loaded in [m for m in sys.modules if m == "usvhunt" or m.startswith("usvhunt.")]:
                del sys.modules[loaded]

        failed = []
        try:
            importlib.import_module("usvhunt")
        except Exception as exc:
            failed.append(f"usvhunt: {{type(exc).__name__}}: {{exc}}")
        by_package = set(sys.modules)
        rest = [name for name in {names!r} if name not in by_package]
        for name in rest:
            forget()
            try:
                importlib.import_module(name)
            except Exception as exc:
                failed.append(f"{{name}}: {{type(exc).__name__}}: {{exc}}")
        print(len(rest))
        print("\\n".join(failed))
        """
    )
    out = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", code], capture_output=True, text=True, check=True
    )
    count, _, failed = out.stdout.partition("\n")
    assert failed.strip() == ""
    # the modules the package does not load: the command line, environments, sweeps, ...
    assert 10 < int(count) < len(names), count


def test_modules_are_in_packages_by_kind():
    top = {p.name for p in PACKAGE.glob("*.py")}
    assert top == {
        "__init__.py", "__main__.py", "_jit.py", "_moved.py", "errors.py", "layout.py",
        "output.py", "parts.py",
    }  # fmt: skip
    for kind in ("laws", "hulls", "invaders", "options", "control", "geometry", "engine",
                 "scenario", "simulation", "sweep", "envs", "viz", "cli", "studies"):  # fmt: skip
        assert (PACKAGE / kind / "__init__.py").is_file(), kind
    # a reader finds eq. (17), the Otter's propellers and the sensing option by name
    assert "(17)" in (PACKAGE / "laws" / "paper.py").read_text(encoding="utf-8")
    assert "def propeller_thrusts" in (PACKAGE / "hulls" / "otter.py").read_text(encoding="utf-8")
    assert (PACKAGE / "options" / "sensing.py").is_file()


@pytest.mark.parametrize(("kind", "package"), [("law", "laws"), ("vessel", "hulls"),
                                               ("invader", "invaders")])  # fmt: skip
def test_builtins_are_the_parts_their_kind_package_defines(kind, package):
    names = parts.builtin_names(kind)
    assert names
    modules = set()
    for name in names:
        part = parts.resolve(kind, name)
        classes = part.params if isinstance(part.params, tuple) else (part.params,)
        owner = classes[0].__module__
        assert owner.startswith(f"usvhunt.{package}."), (name, owner)
        modules.add(owner)
    found = {
        info.name
        for info in pkgutil.iter_modules(
            importlib.import_module(f"usvhunt.{package}").__path__, f"usvhunt.{package}."
        )
    }
    assert modules <= found


def test_options_are_the_modules_of_the_options_package():
    options = importlib.import_module("usvhunt.options")
    found = {info.name for info in pkgutil.iter_modules(options.__path__)}
    assert (
        set(OPTIONS)
        == found
        == {
            "current",
            "disturbance",
            "faults",
            "limits",
            "obstacles",
            "safety",
            "sensing",
            "waves",
            "wind",
        }
    )
    fields = {f.name for f in dataclasses.fields(KernelConfig)}
    assert set(OPTIONS) <= fields  # each option is a KernelConfig field of its name
    for kind, choices in OPTIONS.items():
        assert choices[getattr(KernelConfig(), kind)] is KernelConfig().option(kind)


def forget(monkeypatch: pytest.MonkeyPatch, old: str) -> None:
    """Undo an earlier import of the former path ``old`` (for this test only)."""
    monkeypatch.delitem(sys.modules, old, raising=False)
    if old.removeprefix("usvhunt.") in vars(usvhunt):  # not hasattr: that would import it
        monkeypatch.delattr(usvhunt, old.removeprefix("usvhunt."))


@pytest.mark.parametrize("old", sorted(_moved.MOVED))
def test_a_former_module_path_imports_the_new_module_with_a_warning(old, monkeypatch):
    new = _moved.MOVED[old]
    assert old.removeprefix("usvhunt.") + ".py" not in {p.name for p in PACKAGE.glob("*.py")}
    assert new in MODULES
    forget(monkeypatch, old)
    with pytest.warns(DeprecationWarning, match=rf"{old} has moved to {new}"):
        module = importlib.import_module(old)
    assert module is importlib.import_module(new)
    assert getattr(usvhunt, old.removeprefix("usvhunt.")) is module


def test_a_former_path_in_a_part_reference_and_a_from_import(monkeypatch):
    for old in ("usvhunt.standoff_law", "usvhunt.vessel"):
        forget(monkeypatch, old)
    with pytest.warns(DeprecationWarning, match="usvhunt.laws.standoff"):
        law = parts.resolve("law", "usvhunt.standoff_law:STANDOFF_LAW")
    assert law is parts.resolve("law", "standoff")
    with pytest.warns(DeprecationWarning, match="usvhunt.hulls.paper"):
        from usvhunt.vessel import VesselParams
    assert VesselParams is usvhunt.VesselParams
    with pytest.raises(AttributeError, match="no attribute 'hunting_laws'"):
        _ = usvhunt.hunting_laws
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("usvhunt.hunting_laws")


def test_host_only_is_found_by_folder():
    for package in _jit.HOST_PACKAGES:
        assert (PACKAGE / package / "__init__.py").is_file(), package
        for path in (PACKAGE / package).rglob("*.py"):
            rel = path.relative_to(PACKAGE).as_posix()
            assert (rel in _jit.HOST_ONLY) != (rel in _jit.KERNEL_IN_HOST_PACKAGES), rel
    for rel in _jit.KERNEL_IN_HOST_PACKAGES:  # the exceptions compile code, so they count
        assert "_jit" in (PACKAGE / rel).read_text(encoding="utf-8"), rel
        assert rel in {p.relative_to(PACKAGE).as_posix() for p in _jit.kernel_sources()}
    # the studies are outside the digest; the laws, hulls and options inside it
    hashed = {p.relative_to(PACKAGE).as_posix() for p in _jit.kernel_sources()}
    assert "studies/distributed.py" in _jit.HOST_ONLY and "studies/otter_lag.py" in _jit.HOST_ONLY
    assert {"laws/distributed.py", "hulls/otter.py", "options/sensing.py"} <= hashed


def test_the_speed_baseline_ships_in_the_package():
    from usvhunt.cli.speed import load_baseline

    baseline = load_baseline()
    assert Path(baseline.__file__).resolve().is_relative_to(PACKAGE)
    assert baseline.vehicle_steps_per_s(5) > 0


def test_importing_the_package_compiles_nothing():
    """``import usvhunt`` builds the built-in scenarios but runs no compiled code: numba's
    first dispatch costs about a second, which ``usvhunt --help``, an error message or any
    script that only reads scenarios would pay for nothing."""
    code = textwrap.dedent(
        """
        import gc
        from numba.core.dispatcher import Dispatcher
        import usvhunt
        compiled = sorted({d.py_func.__qualname__ for d in gc.get_objects()
                           if isinstance(d, Dispatcher) and d.overloads})
        print("\\n".join(compiled))
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
