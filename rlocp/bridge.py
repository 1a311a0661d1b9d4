"""Loader of the compiled Pinocchio–CasADi bridge (:mod:`rlocp._core`).

The bridge receives a numeric Pinocchio model as flat arrays (joint kinds and axes, placements,
inertias, armature, gravity and the wanted frames; packed by :func:`model_spec`), builds it in C++ on
its trimmed joint collection, casts it to ``casadi::SX``, runs Pinocchio's own algorithms on it and
returns each result as a serialized ``casadi.Function``. This module checks that the installed
pin/casadi match the versions the bridge was compiled against, and deserializes the Functions.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path
from typing import Mapping, Sequence

import casadi as ca
import pinocchio as pin

from rlocp.errors import BridgeVersionError, InputError

# Joint kinds of the compiled bridge (JointKind in rlocp/_bridge/bridge.hpp), by Pinocchio short name.
_KINDS = {"JointModelRX": 0, "JointModelRY": 0, "JointModelRZ": 0, "JointModelRevoluteUnaligned": 0,
          "JointModelFreeFlyer": 1, "JointModelPlanar": 2}
_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}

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


def load_failure_message(exc: Exception, package_dir: str | Path) -> str:
    """The one-line message when ``rlocp._core`` does not import.

    Parameters
    ----------
    exc : Exception
        The ImportError.
    package_dir : str or Path
        The folder rlocp was imported from (``rlocp.__path__[0]``).

    If that folder is a source checkout (``rlocp/_bridge/`` and a ``pyproject.toml`` beside the
    package) without a compiled ``_core``, the checkout shadows the installed package: Python
    puts the current directory (``python -c``, ``python -m``) first on ``sys.path``. The message
    says so and what to do, as numpy's does, instead of asking for a reinstall that changes
    nothing.
    """
    pkg = Path(package_dir)
    checkout = (pkg / "_bridge").is_dir() and (pkg.parent / "pyproject.toml").is_file()
    if checkout and not any(pkg.glob("_core*")):
        return (f"rlocp was imported from its source checkout ({pkg}), which has no compiled bridge "
                "(rlocp/_core): the checkout shadows the installed rlocp. Run Python from another "
                "directory, and the tests with `.venv/bin/pytest` (not `python -m pytest`); "
                "`pip install .` installs the bridge into the environment, not into the checkout")
    return f"rlocp's compiled bridge cannot be loaded ({exc}); reinstall rlocp with `pip install .`"


def _load_core():
    try:
        from rlocp import _core  # noqa: PLC0415  (compiled extension)
    except ImportError as exc:  # depends on the install; tests/test_bridge_import.py
        import rlocp  # noqa: PLC0415
        raise BridgeVersionError(load_failure_message(exc, rlocp.__path__[0])) from exc
    return _core


def built_versions() -> dict[str, str]:
    """Return the pin/casadi versions the compiled bridge was built against."""
    core = _load_core()
    return {"pin": core.pin_build_version, "casadi": core.casadi_build_version}


def ensure_compatible() -> None:
    """Load the compiled bridge and check its build versions against this environment."""
    check_versions(built_versions(), runtime_versions())


def _placement(M: pin.SE3) -> list[float]:
    return [float(x) for x in M.rotation.ravel()] + [float(x) for x in M.translation]


def model_spec(model: pin.Model, frame_names: Sequence[str], joint_types: Sequence[str]) -> dict:
    """Pack a numeric model as the compiled bridge's flat arrays (``ModelSpec`` in bridge.hpp).

    Parameters
    ----------
    model : pinocchio.Model
        Numeric model; its joints must be of ``joint_types``.
    frame_names : sequence of str
        Frames of the model whose placement and Jacobian are wanted.
    joint_types : sequence of str
        Pinocchio short names of the joint types the bridge builds (``_core.joint_types``).

    Returns
    -------
    dict
        The keyword arguments of ``_core.build_functions``: per joint 1..njoints-1 its kind, parent,
        name, axis (3), placement (12: rotation row-major, translation [m]) and inertia (10: mass
        [kg], lever [m], rotational inertia about the centre of mass xx, yx, yy, zx, zy, zz [kg m^2]);
        the armature (nv,), the gravity (6,: linear [m/s^2], angular), and per frame its name,
        parent joint and placement (12).

    Raises
    ------
    InputError
        For a joint of another type, or a frame that is not in the model.
    """
    missing = [n for n in frame_names if not model.existFrame(n)]
    if missing:
        raise InputError(f"frame '{missing[0]}' is not in the model (frames: "
                         + ", ".join(f.name for f in model.frames) + ")")
    spec: dict = {k: [] for k in ("kinds", "parents", "names", "axes", "placements", "inertias")}
    for j in range(1, model.njoints):
        joint = model.joints[j]
        kind = joint.shortname()
        if kind not in joint_types or kind not in _KINDS:
            raise InputError("rlocp bridge: the model has a joint type the bridge does not build (planar/free-flyer "
                             f"root and revolute joints only): joint '{model.names[j]}' is a {kind}")
        axis = joint.extract().axis if kind == "JointModelRevoluteUnaligned" else _AXES.get(kind, (0.0, 0.0, 0.0))
        I = model.inertias[j]
        S = I.inertia
        spec["kinds"].append(_KINDS[kind])
        spec["parents"].append(int(model.parents[j]))
        spec["names"].append(model.names[j])
        spec["axes"] += [float(x) for x in axis]
        spec["placements"] += _placement(model.jointPlacements[j])
        spec["inertias"] += [float(I.mass), *(float(x) for x in I.lever),
                             *(float(S[i, k]) for i, k in ((0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (2, 2)))]
    spec["armature"] = [float(x) for x in model.armature]
    spec["gravity"] = [float(x) for x in model.gravity.linear] + [float(x) for x in model.gravity.angular]
    frames = [model.frames[model.getFrameId(n)] for n in frame_names]
    spec["frame_names"] = list(frame_names)
    spec["frame_parents"] = [int(f.parentJoint) for f in frames]
    spec["frame_placements"] = [x for f in frames for x in _placement(f.placement)]
    return spec


def build_functions(model: pin.Model, frame_names: Sequence[str]) -> dict[str, ca.Function]:
    """Build the symbolic Functions of a model through the compiled bridge.

    Parameters
    ----------
    model : pinocchio.Model
        Numeric model (double), of the joint types in ``_core.joint_types``. It is packed as flat
        arrays (:func:`model_spec`), rebuilt in C++ and cast to SX.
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
    spec = model_spec(model, frame_names, getattr(core, "joint_types", _KINDS))
    try:
        if getattr(core, "model_input", None) == "spec":
            serialized = core.build_functions(**spec)
        else:
            # A bridge built before the model went across as arrays reads Model.saveToString() (kept
            # so that an editable checkout works until it is rebuilt; its Functions agree numerically).
            serialized = core.build_functions(model.saveToString(), list(frame_names))
    except ValueError as exc:
        raise InputError(str(exc)) from exc
    return {name: ca.Function.deserialize(text) for name, text in serialized.items()}


# The version check runs when the bridge module is first imported.
ensure_compatible()
