"""The OCP package's folders are its layers (docs/architecture.md): each module imports only from
its own layer or the ones below it, and no two modules import each other in a loop."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

OCP = Path(__file__).resolve().parents[1] / "rlocp" / "ocp"

#: Top down: the registered methods, the method layer, the transcriptions, the formulation, the
#: NLP machinery (with the settings every layer reads).
LAYERS = {"methods": 4, "base": 3, "ladder": 3, "between": 3, "restarts": 3, "transcription": 2, "formulation": 1,
          "nlp": 0, "settings": 0}


def _layer(module: str) -> int:
    """The layer of ``rlocp.ocp.<part>...``; the package face ``rlocp.ocp`` stands above all."""
    parts = module.split(".")
    return LAYERS[parts[2]] if len(parts) > 2 else 5


def _imports() -> dict[str, set[str]]:
    """Each module of the package → the ``rlocp.ocp`` modules it imports (at any depth of its code)."""
    out = {}
    for path in OCP.rglob("*.py"):
        rel = path.relative_to(OCP.parents[1]).with_suffix("")
        name = ".".join(p for p in rel.parts if p != "__init__")
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("rlocp.ocp"):
                found |= {f"{node.module}.{a.name}" if f"{node.module}.{a.name}".replace(".", "/") in _MODULES
                          else node.module for a in node.names}
            elif isinstance(node, ast.Import):
                found |= {a.name for a in node.names if a.name.startswith("rlocp.ocp")}
        out[name] = found
    return out


_MODULES = {str(p.relative_to(OCP.parents[1]).with_suffix("")) for p in OCP.rglob("*.py")}


def test_every_ocp_module_has_a_layer():
    names = {p.relative_to(OCP).parts[0].removesuffix(".py") for p in OCP.iterdir()
             if p.suffix == ".py" or (p.is_dir() and (p / "__init__.py").exists())}
    assert names - {"__init__"} <= set(LAYERS), sorted(names - set(LAYERS) - {"__init__"})


@pytest.mark.parametrize("module", sorted(_imports()))
def test_imports_run_downwards(module):
    up = [m for m in _imports()[module] if _layer(m) > _layer(module)]
    assert not up, f"{module} imports from a higher layer: {up}"


def test_no_import_loop():
    graph = _imports()

    def reach(start):
        seen, todo = set(), [start]
        while todo:
            for m in graph.get(todo.pop(), ()):
                if m not in seen:
                    seen.add(m)
                    todo.append(m)
        return seen

    loops = [m for m in graph if m in reach(m)]
    assert not loops, loops
