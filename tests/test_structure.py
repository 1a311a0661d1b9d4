"""Modules with one job each, the package's import structure, and no dead test configuration
(issue 13, item 6; issue 29).

The package has no import cycle and no upward import between the layers of docs/architecture.md
(its table is the one statement of the layer order, read here), and no module over 500 lines. The
simulator's outputs are computed from the simulated states alone (no read of the plant), the
torques by the plant from its settings' gains; the planners' segment law, integrator and base are
modules of their own; every pytest marker that pyproject.toml declares is used.
"""

from __future__ import annotations

import ast
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from rlocp import load_problem
from rlocp.simulation import SimulationSettings, null_space_joint_plan, simulate
from rlocp.simulation.outputs import sample_outputs

from conftest import PROBLEMS, ROOT

PACKAGE = ROOT / "rlocp"


def _imports(path: Path) -> set[str]:
    """The modules that ``path`` imports (absolute names), anywhere in the file."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def _modules() -> dict[str, Path]:
    """Every Python module of the package by dotted name (a package by its ``__init__.py``)."""
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _extensions() -> set[str]:
    """The compiled extension modules (``rlocp._core``): imported, but they import nothing of rlocp.
    Named by the build (CMakeLists.txt's ``pybind11_add_module``, installed into ``rlocp/``), so a
    fresh clone without a compiled copy in the source tree knows them too; a copy there counts as well."""
    declared = re.findall(r"pybind11_add_module\(\s*(\w+)", (ROOT / "CMakeLists.txt").read_text())
    built = {".".join(p.relative_to(ROOT).parent.parts + (p.name.split(".")[0],)) for p in PACKAGE.rglob("*.so")}
    return {f"rlocp.{name}" for name in declared} | built


def _is_type_checking(node) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def _package_imports(name: str, path: Path, modules) -> set[str]:
    """The package's modules that module ``name`` imports, at its top or inside a function (what
    runs when it is called), relative imports resolved; ``from pkg import sub`` counts as ``pkg.sub``
    when ``sub`` is a module, else as ``pkg``. Imports under ``if TYPE_CHECKING:`` never run: skipped.
    A bare ``import rlocp`` (for ``rlocp.__path__``) adds nothing: a module's package is always
    imported before it; ``from rlocp import load_problem`` is an import of the package's face."""
    tree = ast.parse(path.read_text())
    skipped = {id(n) for node in ast.walk(tree) if _is_type_checking(node) for n in ast.walk(node)}
    here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    out = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(here[:len(here) - node.level + 1] + ([base] if base else []))
            out.update(f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if not name.startswith(a.name + "."))
    return {m for m in out if m in modules and m != name}


def _import_graph() -> dict[str, set[str]]:
    modules = _modules()
    known = set(modules) | _extensions()
    return {name: _package_imports(name, path, known) - _extensions() for name, path in modules.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iterative)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_no_import_cycle():
    """No two modules of rlocp import each other, directly or round a longer loop (a function's
    import counts: it runs when the function is called)."""
    assert not _cycles(_import_graph()), _cycles(_import_graph())


def _layers() -> list[tuple[str, list[str]]]:
    """docs/architecture.md's layers, top first: (name, the rlocp paths of its row)."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    start = text.index("## The layers, top to bottom")
    rows = [line for line in text[start:text.index("\n## ", start + 1)].splitlines()
            if line.startswith("| ") and not line.startswith("| layer ")]
    out = []
    for row in rows:
        cells = [c.strip() for c in row.strip().strip("|").split("|")]
        out.append((cells[0], [p for p in re.findall(r"`([^`]+)`", cells[1]) if p.startswith("rlocp/")]))
    return out


def _layer_of(path: Path, layers) -> list[int]:
    rel = path.relative_to(ROOT).as_posix()
    return [i for i, (_, paths) in enumerate(layers)
            if any(rel == p or (p.endswith("/") and rel.startswith(p)) for p in paths)]


def test_every_module_is_in_one_layer():
    """Each module of rlocp belongs to exactly one row of docs/architecture.md's layer table."""
    layers = _layers()
    assert len(layers) >= 5, layers
    wrong = {str(p.relative_to(ROOT)): [layers[i][0] for i in hits] for p in _modules().values()
             if len(hits := _layer_of(p, layers)) != 1}
    assert not wrong, f"modules in no layer or in several (docs/architecture.md): {wrong}"


def test_no_upward_import():
    """A module imports only modules of its own layer or of lower ones (docs/architecture.md)."""
    layers, modules = _layers(), _modules()
    level = {name: hits[0] for name, path in modules.items() if len(hits := _layer_of(path, layers)) == 1}
    upward = [f"{a} ({layers[level[a]][0]}) imports {b} ({layers[level[b]][0]})"
              for a, targets in _import_graph().items() for b in sorted(targets)
              if a in level and b in level and level[b] < level[a]]
    assert not upward, upward


def test_every_declared_marker_is_used():
    """A marker that no test carries selects nothing: ``-m "not slow"`` ran the whole suite."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    declared = [m.split(":")[0].strip() for m in config.get("markers", [])]
    sources = "\n".join(p.read_text() for p in (ROOT / "tests").glob("*.py"))
    unused = [m for m in declared if not re.search(rf"pytest\.mark\.{m}\b", sources)]
    assert not unused, f"declared in pyproject.toml but used by no test: {unused}"


def test_modules_stay_below_500_lines():
    """The style's limit (split before 800, aim for at most 500)."""
    long = {str(p.relative_to(ROOT)): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 500}
    assert not long, long


@pytest.mark.parametrize("module, forbidden", [
    # the sampled outputs know the problem and the states, not the plant or its integrator
    ("simulation/outputs.py", ("rlocp.simulation.simulator", "rlocp.simulation.integrators")),
    ("simulation/reference.py", ("rlocp.simulation.simulator", "pinocchio")),
    ("simulation/joint_plans.py", ("rlocp.simulation.simulator",)),
    ("dynamics/batch.py", ("rlocp.simulation", "pinocchio")),
    # the segment law knows no integrator; the integrator no planner
    ("planners/segment.py", ("rlocp.planners.lie_integrator", "rlocp.planners.base", "pinocchio")),
    ("planners/lie_integrator.py", ("rlocp.planners.base", "rlocp.method")),
])
def test_split_modules_import_only_what_their_job_needs(module, forbidden):
    imported = _imports(PACKAGE / module)
    assert not [m for m in imported if m.startswith(forbidden)], imported


def test_outputs_from_the_states_and_torques_from_the_settings_gains():
    """``sample_outputs`` recomputes a simulation's outputs from its states alone, and the torques
    are PD (13) with the SimulationSettings' gains (not the defaults) on the simulated states."""
    problem = load_problem(PROBLEMS / "stationary.py")
    plan = null_space_joint_plan(problem, T=4.0, K=41)
    settings = SimulationSettings(kp=30.0, kd=9.0, dt=0.25)
    sim = simulate(problem, plan, settings)
    assert sim.success, sim.message
    out = sample_outputs(problem, sim.t, sim.q, sim.v)
    assert set(out).isdisjoint({"tau", "phi_ref", "dphi_ref"})
    for key, value in out.items():
        np.testing.assert_allclose(value, getattr(sim, key), rtol=0, atol=1e-12, err_msg=key)
    nqb, nb = problem.robot.nqb, problem.robot.nb
    pd = 30.0 * (sim.phi_ref - sim.q[:, nqb:]) + 9.0 * (sim.dphi_ref - sim.v[:, nb:])
    np.testing.assert_allclose(sim.tau, pd, rtol=0, atol=1e-12)
    # the reference is the plan's: at its samples it is the planned motion
    k = np.searchsorted(plan.t, sim.t[: len(sim.t) // 2])
    on = np.isclose(plan.t[np.minimum(k, len(plan.t) - 1)], sim.t[: len(sim.t) // 2])
    np.testing.assert_allclose(sim.phi_ref[: len(sim.t) // 2][on], plan.q[k[on], nqb:], atol=1e-12)
