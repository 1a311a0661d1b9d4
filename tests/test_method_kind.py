"""The method kind on the contract (rlocp.method.Method.kind): every registered method declares it,
the registry refuses one without it, and the run order follows from kinds and warm starts."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from rlocp.method import METHOD_KINDS, Method
from rlocp.registry import METHODS, get_method, kind_of, register, run_order


def test_every_registered_method_declares_its_kind():
    get_method("task-level")  # loads the built-in methods
    kinds = {n: cls.kind for n, cls in METHODS.items()}
    assert set(kinds.values()) <= set(METHOD_KINDS)
    assert kinds["task-level"] == "heuristic" and kinds["ocp"] == kinds["ocp-reduced"] == "ocp"
    assert kind_of("no-such-method") is None


def test_register_refuses_a_method_without_a_kind():
    class Kindless(Method):
        pass

    with pytest.raises(TypeError, match="kind"):
        register("kindless-test")(Kindless)
    assert "kindless-test" not in METHODS


def test_an_ocp_runs_after_the_ocp_its_warm_start_names(monkeypatch):
    """A third OCP warm-started from ``ocp`` runs after it; a heuristic given last runs first."""
    @dataclass(frozen=True)
    class ChainSettings:
        method = "chain-test"
        warm_start: str | None = "ocp"

        def validate(self, problem):
            pass

    class Chain(Method):
        settings_class = ChainSettings
        kind = "ocp"

    monkeypatch.setitem(METHODS, "chain-test", Chain)
    Chain.name = "chain-test"
    assert run_order(["chain-test", "ocp", "ocp-reduced", "task-level"]) == [
        "task-level", "ocp-reduced", "ocp", "chain-test"]
