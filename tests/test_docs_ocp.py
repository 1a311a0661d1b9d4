"""docs/ocp.md against the code: every setting with its default, the Ipopt defaults, the solver
statistics' keys, and the headings that code comments cite."""

from __future__ import annotations

import ast
import dataclasses
import fnmatch
import functools
import re

import pytest

from conftest import ROOT
from rlocp.ocp import BuildSettings, OcpReducedSettings, OcpSettings, SolverSettings
from rlocp.ocp.settings import DEFAULT_IPOPT_OPTIONS

DOC = ROOT / "docs" / "ocp.md"
NOTES = ROOT / "docs" / "notes" / "ocp-measurements.md"

#: Statistics only a compiled solve has (tested in tests/test_ocp_compiled.py, not solved here).
COMPILED_ONLY = {"compiler_flags", "library", "t_codegen", "t_compile"}
#: Written only by a multi-start (solver.restarts > 1; tests/test_ocp_restarts.py checks it).
MULTI_START_ONLY = {"restarts"}


def _section(text: str, heading: str) -> str:
    start = text.index(f"\n## {heading}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else len(text)]


def _table_rows(section: str) -> list[list[str]]:
    rows = []
    for line in section.splitlines():
        if line.startswith("| `"):
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return rows


def _literal(cell: str):
    assert cell.startswith("`") and cell.endswith("`"), cell
    return ast.literal_eval(cell.strip("`"))


def _setting_names() -> list[str]:
    """Every setting as the docs name it: the formulation's fields, then ``solver.*`` and ``build.*``."""
    names = []
    for f in dataclasses.fields(OcpSettings):
        part = getattr(OcpSettings(), f.name)
        if dataclasses.is_dataclass(part):
            names += [f"{f.name}.{g.name}" for g in dataclasses.fields(part)]
        else:
            names.append(f.name)
    return names


def _field_docstrings() -> dict[str, set[str]]:
    """Per settings class in rlocp/ocp/settings.py, the fields followed by a docstring."""
    tree = ast.parse((ROOT / "rlocp" / "ocp" / "settings.py").read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            body, documented = node.body, set()
            for stmt, nxt in zip(body, body[1:]):
                if (isinstance(stmt, ast.AnnAssign) and isinstance(nxt, ast.Expr)
                        and isinstance(nxt.value, ast.Constant) and isinstance(nxt.value.value, str)
                        and nxt.value.value.strip()):
                    documented.add(stmt.target.id)
            out[node.name] = documented
    return out


def test_every_settings_field_has_a_docstring():
    """The docstrings are the settings' one full description: a field added without one fails."""
    docs = _field_docstrings()
    for cls in (OcpSettings, OcpReducedSettings, SolverSettings, BuildSettings):
        own = {f.name for f in dataclasses.fields(cls)}
        if cls is OcpReducedSettings:  # only the fields it redefines
            own = {n for n in own if n in cls.__dict__.get("__annotations__", {})}
        missing = sorted(own - docs[cls.__name__])
        assert not missing, f"{cls.__name__} fields without a docstring: {missing}"


def test_every_setting_is_documented_with_its_defaults():
    rows = _table_rows(_section(DOC.read_text(), "Settings").split("**Ipopt defaults**")[0])
    documented = {r[0].strip("`"): r for r in rows}
    names = _setting_names()
    assert len(documented) == len(rows), "docs/ocp.md's settings table names a field twice"
    assert sorted(documented) == sorted(names), (
        f"docs/ocp.md's settings table and the settings' fields differ: rows without a field "
        f"{sorted(set(documented) - set(names))}, fields without a row {sorted(set(names) - set(documented))}")
    full, reduced = OcpSettings(), OcpReducedSettings()
    for name, row in documented.items():
        assert _literal(row[1]) == functools.reduce(getattr, name.split("."), full), \
            f"ocp default of {name}: docs say {row[1]}"
        assert _literal(row[2]) == functools.reduce(getattr, name.split("."), reduced), \
            f"ocp-reduced default of {name}: docs say {row[2]}"
        assert row[3], f"{name} has no meaning in docs/ocp.md"


def test_problem_files_doc_has_no_second_settings_table():
    """docs/problem-files.md links to the one table instead of repeating it."""
    text = (ROOT / "docs" / "problem-files.md").read_text()
    section = text[text.index("## OCP settings"):]
    section = section[:section.index("\n## ", 1)]
    assert "docs/ocp.md" in section and not _table_rows(section)


def test_ipopt_defaults_are_documented():
    section = _section(DOC.read_text(), "Settings").split("**Ipopt defaults**")[1]
    documented = {r[0].strip("`"): _literal(r[1]) for r in _table_rows(section)}
    assert documented == dict(DEFAULT_IPOPT_OPTIONS)


def _documented_stats() -> list[str]:
    keys = []
    for row in _table_rows(_section(DOC.read_text(), "Result and solver statistics")):
        keys += re.findall(r"`([A-Za-z_*]+)`", row[0])
    return keys


@pytest.fixture(scope="module")
def small_stats():
    from rlocp import load_problem
    from rlocp.ocp import FullOcp, ReducedOcp
    problem = load_problem(ROOT / "problems" / "spinning.py")
    common = dict(N=6, substeps=2, solver=SolverSettings(coarse_N=None), build=BuildSettings(compiled=False))
    reduced = ReducedOcp(OcpReducedSettings(normalize_rows=True, **common)).run(problem)
    assert reduced.success, reduced.message
    full = FullOcp(OcpSettings(**common)).run(problem, initial_plan=reduced)
    assert full.success, full.message
    return reduced.stats.to_dict(), full.stats.to_dict()


def test_solver_statistics_keys_are_documented(small_stats):
    documented = _documented_stats()
    for stats in small_stats:
        missing = [k for k in stats if not any(fnmatch.fnmatchcase(k, d) for d in documented)]
        assert not missing, f"solver statistics not in docs/ocp.md: {missing}"
    seen = set(small_stats[0]) | set(small_stats[1]) | COMPILED_ONLY | MULTI_START_ONLY
    stale = [d for d in documented if not any(fnmatch.fnmatchcase(k, d) for k in seen)]
    assert not stale, f"docs/ocp.md documents statistics the solver does not write: {stale}"


def _cited_headings():
    """(file, doc, heading) for every citation of a docs/ocp.md or docs/notes/ section by its quoted heading."""
    pattern = re.compile(r"(docs/(?:ocp|notes/[\w-]+)\.md)[,:]?\s*\(?\s*\"([^\"]+)\"")
    for folder in ("rlocp", "bench", "tests", "problems", "scripts"):
        for path in sorted(p for p in (ROOT / folder).rglob("*.py") if p.name != "test_docs_ocp.py"):
            text = re.sub(r"\s*\n\s*#*:?\s*", " ", path.read_text())
            for doc, heading in pattern.findall(text):
                yield path.relative_to(ROOT), doc, heading


def test_cited_headings_exist():
    bad = []
    for path, doc, heading in _cited_headings():
        text = (ROOT / doc).read_text()
        headings = [h.replace("`", "") for h in re.findall(r"^#{2,4} (.*)$", text, re.M)]
        bold = re.findall(r"\*\*([^*]+?)\.?\*\*", text)
        if not any(h.startswith(heading) for h in headings + bold):
            bad.append(f"{path}: {doc}, \"{heading}\"")
    assert not bad, "citations of missing sections: " + "; ".join(bad)


def test_reference_stays_a_reference():
    assert len(DOC.read_text().splitlines()) <= 450, "docs/ocp.md is a reference; measurements go to docs/notes/"


def test_statistics_table_is_the_typed_fields():
    """docs/ocp.md's statistics table names exactly the OCP fields of SolverStats (CasADi's
    counters, ``evaluations``, by their key patterns), and SolverStats' docstring describes every field."""
    from rlocp.results import OCP_FIELDS, SolverStats  # noqa: PLC0415
    documented = _documented_stats()
    named = {k for k in documented if "*" not in k}
    assert named == set(OCP_FIELDS) - {"evaluations"}, sorted(named ^ (set(OCP_FIELDS) - {"evaluations"}))
    assert [k for k in documented if "*" in k], "the evaluation counters' patterns are not in docs/ocp.md"
    described = {n.strip() for line in SolverStats.__doc__.splitlines()
                 if re.match(r"^    [a-zA-Z_, ]+ : ", line) for n in line.split(" : ")[0].split(",")}
    assert described == {f.name for f in dataclasses.fields(SolverStats)}, \
        sorted(described ^ {f.name for f in dataclasses.fields(SolverStats)})
