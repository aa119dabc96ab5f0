"""Architecture rules: the subpackages are pipeline stages; each imports only from the stages below it,
there is no import cycle, computation never imports plotting, and lcapy/PySpice/matplotlib/scikit-rf/dask are imported
lazily.

The import graph is built from the source (AST), lazy imports inside functions included: an import that only
works because it is deferred is still a dependency.
"""

import ast
import functools
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "shuntcircuit"

# rank of each stage: a module may import only from stages of equal or lower rank
RANKS = {
    "shuntcircuit": 0,  # the package root (version) and the private helpers
    "shuntcircuit._validation": 0,
    "shuntcircuit._poly": 0,
    "shuntcircuit._io": 0,
    "shuntcircuit.mechanics": 1,
    "shuntcircuit.transducer": 2,
    "shuntcircuit.measurement": 2.5,  # bench data (readers); may use mechanics and transducer, nothing above
    "shuntcircuit.circuits": 3,
    "shuntcircuit.config": 3.5,  # TOML -> validated options; builds plates and patches, nothing above
    "shuntcircuit.spice": 4,
    "shuntcircuit.stability": 5,
    "shuntcircuit.experiment": 6,
    "shuntcircuit.plots": 6.5,  # drawing only; below design so the report can draw
    "shuntcircuit.design": 7,
    "shuntcircuit.sweep": 7.5,  # many design jobs and ensembles on a Dask cluster; knows nothing of the physics
    "shuntcircuit.cli": 8,
    "shuntcircuit.__main__": 8,
}
# the only modules outside plots that may import plots (they write figures, they compute nothing)
MAY_IMPORT_PLOTS = ("shuntcircuit.design.report", "shuntcircuit.sweep.report", "shuntcircuit.cli")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def stage(mod: str) -> str:
    best = ""
    for key in RANKS:
        if (mod == key or mod.startswith(key + ".")) and len(key) > len(best):
            best = key
    if not best:
        raise KeyError(f"module {mod} belongs to no stage: add its package to RANKS")
    return best


def _resolve(node: ast.ImportFrom, mod: str, is_pkg: bool) -> str:
    if not node.level:
        return node.module or ""
    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


@functools.cache
def import_graph(pkg: Path = PKG) -> dict[str, frozenset[str]]:
    """Module -> the shuntcircuit modules it imports (anywhere in the file), from the source (parsed once per
    session: four tests read it)."""
    files = {module_name(p): p for p in pkg.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for mod, path in files.items():
        deps: set[str] = set()
        is_pkg = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                base = _resolve(node, mod, is_pkg)
                for alias in node.names:
                    full = f"{base}.{alias.name}"
                    deps.add(full if full in files else base)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
        graph[mod] = frozenset(d for d in deps if d.split(".")[0] == "shuntcircuit" and d != mod)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a list of modules, or None. A package's ``__init__`` importing its own
    submodules is not a cycle unless a submodule imports the package back."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                return stack[stack.index(d) :] + [d]
            if d not in state:
                found = visit(d)
                if found:
                    return found
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return None


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    bad = []
    for mod, deps in graph.items():
        for d in deps:
            if d == "shuntcircuit" or d.startswith("shuntcircuit._"):
                continue  # the root (version) and private helpers are at the bottom
            if RANKS[stage(d)] > RANKS[stage(mod)]:
                bad.append(f"{mod} -> {d} ({stage(mod)} is below {stage(d)})")
            if stage(d) == "shuntcircuit.plots" and stage(mod) != "shuntcircuit.plots":
                if not any(mod == p or mod.startswith(p + ".") for p in MAY_IMPORT_PLOTS):
                    bad.append(f"{mod} -> {d} (computation imports plotting)")
    return sorted(bad)


@pytest.mark.slow
def test_every_module_belongs_to_a_stage():
    for mod in import_graph():
        stage(mod)


@pytest.mark.slow
def test_no_import_cycle():
    assert find_cycle(import_graph()) is None


@pytest.mark.slow
def test_no_upward_import():
    assert upward_imports(import_graph()) == []


def test_the_checks_catch_a_cycle_and_an_upward_import():
    # the rules applied to a graph with a known cycle and a known upward import must fail
    g = {
        "shuntcircuit.stability.loop": {"shuntcircuit.spice.checks"},
        "shuntcircuit.spice.checks": {"shuntcircuit.stability.loop"},
        "shuntcircuit.mechanics.plate": {"shuntcircuit.design.search"},
        "shuntcircuit.design.search": set(),
        "shuntcircuit.circuits.fitting": {"shuntcircuit.plots.fitting"},
        "shuntcircuit.plots.fitting": set(),
    }
    cyc = find_cycle(g)
    assert cyc is not None and set(cyc) == {"shuntcircuit.stability.loop", "shuntcircuit.spice.checks"}
    bad = upward_imports(g)
    assert any("spice.checks -> shuntcircuit.stability.loop" in b for b in bad)
    assert any("mechanics.plate -> shuntcircuit.design.search" in b for b in bad)
    assert any("circuits.fitting -> shuntcircuit.plots.fitting (computation imports plotting)" in b for b in bad)


def test_the_folder_list_is_the_stage_list():
    subpackages = sorted(p.name for p in PKG.iterdir() if (p / "__init__.py").exists())
    assert subpackages == [
        "circuits",
        "cli",
        "design",
        "experiment",
        "measurement",
        "mechanics",
        "plots",
        "spice",
        "stability",
        "sweep",
        "transducer",
    ]
    flat = sorted(p.stem for p in PKG.glob("*.py"))
    assert flat == ["__init__", "__main__", "_io", "_poly", "_validation", "config"]


@pytest.mark.slow
def test_importing_any_computation_module_pulls_no_heavy_dependency():
    mods = sorted(m for m in import_graph() if stage(m) != "shuntcircuit.plots" and m != "shuntcircuit.__main__")
    code = (
        "import importlib, sys\n"
        "HEAVY = ('matplotlib', 'lcapy', 'PySpice', 'skrf', 'dask', 'distributed', 'pandas', 'pyarrow', 'tqdm')\n"
        f"for m in {mods!r}:\n"
        "    importlib.import_module(m)\n"
        "heavy = [m for m in sys.modules if m.split('.')[0] in HEAVY or m.startswith('shuntcircuit.plots')]\n"
        "print(','.join(sorted(heavy)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
    assert len(mods) > 40  # every computation module was imported, not an empty list
