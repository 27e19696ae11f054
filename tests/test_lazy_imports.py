"""Importing the package, or asking the command line for help, loads none of the heavy libraries.

The public names are imported on first use (``sliding_force/_lazy.py``): each package's
``__init__.py`` has a table of where its names live, and the same imports under ``if TYPE_CHECKING:``
for type checkers.  Checked here: what a fresh interpreter holds after ``import sliding_force`` and
after ``sliding-force [COMMAND] --help`` (subprocesses, not timed: the times are printed by
``sims/bench_import.py``), the command list and the commands whose help names no engine default without
numpy, Pinocchio or the engine; that every public name resolves to the object its module defines; that
the table and the type checkers' imports name the same things; that the tables import nothing from
a layer above their package's (``tests/test_layers.py``'s layers).
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
from test_layers import LAYERS, layer_of

PACKAGE = Path(__file__).resolve().parents[1] / "sliding_force"
#: Never loaded by ``import sliding_force`` nor by any ``--help`` (plots, viewer, tuner, cluster, scipy).
HEAVY = ("matplotlib", "meshcat", "optuna", "dask", "distributed", "scipy", "tornado", "pandas")
#: Not loaded by ``import sliding_force`` either (the engine and its libraries come with the first name used).
ENGINE = ("numpy", "pinocchio", "sliding_force._core")
COMMANDS = ("paper", "sweep", "compare", "view", "play", "run", "tune")


def _modules_after(code: str) -> set[str]:
    """The modules a fresh interpreter holds after running ``code`` (its output goes to a pipe)."""
    probe = (f"import json, sys\n{code}\n"
             "sys.__stderr__.write('\\nMODULES ' + json.dumps(sorted(sys.modules)) + '\\n')\n")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120,
                         cwd=PACKAGE.parent)
    assert out.returncode == 0, out.stderr
    line = next(x for x in out.stderr.splitlines() if x.startswith("MODULES "))
    return set(json.loads(line[len("MODULES "):]))


def _loaded(modules: set[str], names) -> list[str]:
    return sorted(n for n in names if n in modules or any(m.startswith(n + ".") for m in modules))


def test_import_sliding_force_loads_neither_the_heavy_libraries_nor_the_engine():
    modules = _modules_after("import sliding_force")
    assert _loaded(modules, HEAVY + ENGINE) == []
    assert sorted(m for m in modules if m.startswith("sliding_force")) == ["sliding_force", "sliding_force._lazy"]


@pytest.mark.parametrize("argv", [["--help"]] + [[c, "--help"] for c in COMMANDS])
def test_help_loads_none_of_the_heavy_libraries(argv):
    modules = _modules_after("from sliding_force.cli import main\n"
                             f"try:\n    main({argv!r})\nexcept SystemExit as exc:\n    assert exc.code == 0\n")
    assert "sliding_force.cli" in modules  # the probe did run the command line
    assert _loaded(modules, HEAVY) == []


#: The ``--help`` that loads neither numpy, Pinocchio nor the engine: the command list, and the commands whose
#: options name no default held by the engine (``paper``, ``run``, ``play``, ``compare`` and ``tune`` name the
#: gains' defaults, which the compiled structs hold, and the recipe's).
LEAN_HELP = [["--help"], ["sweep", "--help"], ["sweep-report", "--help"], ["sweep-replay", "--help"],
             ["view", "--help"]]


@pytest.mark.parametrize("argv", LEAN_HELP)
def test_help_loads_neither_numpy_nor_pinocchio_nor_the_engine(argv):
    code = ("import sys\nfrom sliding_force.cli import main\n"
            f"try:\n    main({argv!r})\nexcept SystemExit as exc:\n    assert exc.code == 0\n")
    modules = _modules_after(code)
    assert "sliding_force.cli" in modules
    assert _loaded(modules, HEAVY + ENGINE) == []


def test_the_command_lists_summaries_are_the_full_parsers():
    """The lean ``--help`` lists every sub-command with the line its full parser gives it."""
    from sliding_force.cli import build_parser

    def listed(parser):
        sub = parser._subparsers._group_actions[0]
        return {a.dest: a.help for a in sub._choices_actions}

    full, lean = build_parser(), build_parser(set())
    assert listed(lean) == listed(full) and len(listed(full)) == 9
    assert set(lean._subparsers._group_actions[0].choices) == set(full._subparsers._group_actions[0].choices)


def test_a_name_used_loads_what_it_needs_and_no_more():
    modules = _modules_after("import sliding_force as sf\nsf.Recipe.from_file('paper')")
    assert "sliding_force.recipe" in modules and _loaded(modules, HEAVY) == []


def _packages():
    return sorted(p for p in PACKAGE.rglob("__init__.py") if "exports(__name__" in p.read_text())


def _module_name(path: Path) -> str:
    return ".".join(["sliding_force", *path.parent.relative_to(PACKAGE).parts])


def _stated(path: Path, eager: dict | None = None) -> tuple[dict[str, str], dict[str, str]]:
    """``({name: module}, {name: module})`` of the ``TYPE_CHECKING`` imports and of the ``exports`` table
    (and, into ``eager``, the names the ``__init__.py`` imports as it runs, but ``exports``)."""
    tree = ast.parse(path.read_text())
    typed, table = {}, {}
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and eager is not None and node.module not in ("__future__", "typing",
                                                                                           "_lazy"):
            eager.update({a.asname or a.name: "." * node.level + (node.module or "") for a in node.names})
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            for imp in node.body:
                assert isinstance(imp, ast.ImportFrom), ast.dump(imp)
                for alias in imp.names:
                    typed[alias.asname or alias.name] = "." * imp.level + (imp.module or "")
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Call) and \
                getattr(node.value.func, "id", None) == "exports":
            mapping = ast.literal_eval(node.value.args[1]) if not isinstance(node.value.args[1], ast.Dict) else {
                ast.literal_eval(k): ast.literal_eval(v) for k, v in zip(node.value.args[1].keys,
                                                                          node.value.args[1].values)}
            for module, names in mapping.items():
                for name in names.split():
                    table[name] = module
    return typed, table


@pytest.mark.parametrize("path", _packages(), ids=lambda p: _module_name(p))
def test_the_table_and_the_type_checkers_imports_state_the_same_names(path):
    eager: dict = {}
    typed, table = _stated(path, eager)
    assert table and typed == table
    package = importlib.import_module(_module_name(path))
    assert set(package.__all__) == set(table) | set(eager)


@pytest.mark.parametrize("path", _packages(), ids=lambda p: _module_name(p))
def test_no_lazy_name_is_also_a_submodule(path):
    """A name that is also a submodule's would become that module once anything imports the submodule
    (the import binds it in the package, and ``__getattr__`` is no longer asked): bind it eagerly."""
    submodules = {p.stem for p in path.parent.glob("*.py")} | {p.name for p in path.parent.iterdir() if p.is_dir()}
    _, table = _stated(path)
    assert sorted(n for n, module in table.items() if n in submodules and module != ".") == []


@pytest.mark.parametrize("path", _packages(), ids=lambda p: _module_name(p))
def test_every_public_name_is_the_object_its_module_defines(path):
    name = _module_name(path)
    package = importlib.import_module(name)
    _, table = _stated(path)
    for public, module in table.items():
        source = importlib.import_module(module, name) if module != "." else package
        expected = getattr(source, public, None)
        if expected is None:
            expected = importlib.import_module(f"{source.__name__}.{public}")
        assert getattr(package, public) is expected, public
        assert public in dir(package)
    with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
        package.no_such_name  # noqa: B018


@pytest.mark.parametrize("path", _packages(), ids=lambda p: _module_name(p))
def test_the_tables_import_nothing_from_a_layer_above(path):
    name = _module_name(path)
    _, table = _stated(path)
    for module in set(table.values()):
        target = importlib.util.resolve_name(module, name) if module != "." else name
        assert layer_of(target) <= layer_of(name), (
            f"{name} (layer {LAYERS[layer_of(name)][0]}) exports from {target} (layer {LAYERS[layer_of(target)][0]})")


def test_star_import_and_from_import_still_work():
    namespace: dict = {}
    exec("from sliding_force import *", namespace)
    import sliding_force as sf

    assert all(namespace[n] is getattr(sf, n) for n in sf.__all__)
    from sliding_force import Recipe, metrics

    assert metrics.summary is sf.metrics.summary and Recipe is sf.Recipe
