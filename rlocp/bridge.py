"""Loader of the compiled Pinocchio–CasADi bridge (:mod:`rlocp._core`).

The bridge receives a numeric Pinocchio model serialized as text, casts it to ``casadi::SX`` in
C++, runs Pinocchio's own algorithms on it and returns each result as a serialized
``casadi.Function``. This module checks that the installed pin/casadi match the versions the bridge
was compiled against, and deserializes the Functions.
"""

from __future__ import annotations

import importlib.metadata
from typing import Mapping, Sequence

import casadi as ca
import pinocchio as pin

from rlocp.errors import BridgeVersionError, InputError

def runtime_versions() -> dict[str, str]:
    """Return the installed versions of pin and casadi, as ``{"pin": ..., "casadi": ...}``."""
    return {"pin": importlib.metadata.version("pin"), "casadi": ca.__version__}


def check_versions(built: Mapping[str, str], runtime: Mapping[str, str]) -> None:
    """Raise :class:`BridgeVersionError` unless ``built`` and ``runtime`` versions agree.

    Parameters
    ----------
    built, runtime : mapping
        ``{"pin": version, "casadi": version}`` of the bridge's build and of this environment.
    """
    bad = [f"{k} {runtime.get(k)} is installed but the bridge was built against {k} {v}"
           for k, v in built.items() if runtime.get(k) != v]
    if bad:
        raise BridgeVersionError(
            "rlocp's compiled bridge does not match this environment: " + "; ".join(bad)
            + f". Reinstall with `pip install pin=={built['pin']} casadi=={built['casadi']}` "
            "or rebuild rlocp (`pip install --force-reinstall --no-deps .`).")


def _load_core():
    try:
        from rlocp import _core  # noqa: PLC0415  (compiled extension)
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise BridgeVersionError(
            f"rlocp's compiled bridge cannot be loaded ({exc}); reinstall rlocp with `pip install .`"
        ) from exc
    return _core


def built_versions() -> dict[str, str]:
    """Return the pin/casadi versions the compiled bridge was built against."""
    core = _load_core()
    return {"pin": core.pin_build_version, "casadi": core.casadi_build_version}


def ensure_compatible() -> None:
    """Load the compiled bridge and check its build versions against this environment."""
    check_versions(built_versions(), runtime_versions())


def build_functions(model: pin.Model, frame_names: Sequence[str]) -> dict[str, ca.Function]:
    """Build the symbolic Functions of a model through the compiled bridge.

    Parameters
    ----------
    model : pinocchio.Model
        Numeric model (double). It is serialized with ``saveToString`` and cast to SX in C++.
    frame_names : sequence of str
        Frames whose placement and Jacobian are wanted.

    Returns
    -------
    dict of str to casadi.Function
        ``aba(q, v, tau) -> ddq`` (nv,), ``crba(q) -> M`` (nv, nv) symmetric,
        ``nle(q, v)``, ``rnea(q, v, a)``, ``com(q)`` (3,), ``centroidal_map(q) -> Ag`` (6, nv),
        ``integrate(q, dq)``, ``difference(q0, q1)``, and per frame ``placement_<name>(q) -> (p, R)``
        and ``jacobian_<name>(q) -> J`` (6, nv) in LOCAL_WORLD_ALIGNED (linear rows first).
    """
    core = _load_core()
    missing = [n for n in frame_names if not model.existFrame(n)]
    if missing:
        raise InputError(f"frame '{missing[0]}' is not in the model (frames: "
                         + ", ".join(f.name for f in model.frames) + ")")
    try:
        serialized = core.build_functions(model.saveToString(), list(frame_names))
    except ValueError as exc:
        raise InputError(str(exc)) from exc
    return {name: ca.Function.deserialize(text) for name, text in serialized.items()}


# The version check runs when the bridge module is first imported.
ensure_compatible()
