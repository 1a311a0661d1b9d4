"""One built NLP for many problems: the parametrized transcription and its values.

A transcription (:mod:`rlocp.ocp.transcription.reduced`, :mod:`rlocp.ocp.transcription.full`) builds an
:class:`NlpTemplate` once per robot and settings: decision vector ``x``, parameter vector ``p``
(the start, the target's pose at every node, the grapple points at T, the capture time, the
bounds actually imposed and the scales), objective and constraints, all MX. For each problem it
fills an :class:`NlpValues` (guess, bounds, ``p``) numerically. One solver, interpreted or
compiled (:mod:`rlocp.ocp.nlp.compiled`), then serves every problem with the same robot and settings;
:func:`template_for` keeps the templates of this process.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Callable

import casadi as ca
import numpy as np


class ParameterLayout:
    """Named blocks of the NLP's parameter vector ``p``.

    Parameters
    ----------
    blocks : sequence of (str, (int, int))
        Name and (rows, columns) of each block, stored column-major one after the other.
    """

    def __init__(self, blocks):
        self.blocks = [(name, (int(r), int(c))) for name, (r, c) in blocks]
        self.offsets, k = {}, 0
        for name, (r, c) in self.blocks:
            self.offsets[name] = (k, r, c)
            k += r * c
        self.size = k

    def symbols(self, name: str = "p", kind=ca.MX) -> tuple[Any, dict[str, Any]]:
        """``(p, views)``: a parameter vector (size,) of ``kind`` (``casadi.MX`` or ``casadi.SX``)
        and each block of it as a matrix (:meth:`views`)."""
        p = kind.sym(name, self.size)
        return p, self.views(p)

    def views(self, p) -> dict[str, Any]:
        """Each block of the vector ``p`` (size,), symbolic (SX, MX) or numeric, as a (rows,
        columns) matrix, column-major."""
        if isinstance(p, (ca.SX, ca.MX, ca.DM)):
            return {name: ca.reshape(p[k:k + r * c], r, c) for name, (k, r, c) in self.offsets.items()}
        return {name: self.unpack(p, name) for name in self.offsets}

    def rows(self, name: str) -> slice:
        """The entries of block ``name`` in ``p``, as a slice."""
        k, r, c = self.offsets[name]
        return slice(k, k + r * c)

    def pack(self, values: dict[str, Any]) -> np.ndarray:
        """The numeric ``p`` (size,) from one array per block (any shape with rows·columns entries,
        matrices column-major); raise ``KeyError`` for a missing block."""
        out = np.empty(self.size)
        for name, (k, r, c) in self.offsets.items():
            a = np.asarray(values[name], dtype=float)
            if a.ndim == 2:
                a = a.ravel("F")
            a = a.ravel()
            if a.size != r * c:
                raise ValueError(f"parameter block {name!r} needs {r * c} values, got {a.size}")
            out[k:k + r * c] = a
        return out

    def unpack(self, p: np.ndarray, name: str) -> np.ndarray:
        """Block ``name`` of a numeric ``p`` as an (rows, columns) array."""
        k, r, c = self.offsets[name]
        return np.asarray(p[k:k + r * c]).reshape(c, r).T


@dataclass
class NlpValues:
    """The numbers of one problem for an :class:`NlpTemplate`.

    Attributes
    ----------
    x0, lbx, ubx : ndarray, shape (nx,)
        Guess and bounds of the (scaled) decision vector.
    p : ndarray, shape (np,)
        Parameter values (:class:`ParameterLayout`).
    decode : callable
        ``decode(x) -> dict`` of the plan's arrays (``t``, ``q``, ``v``, ``tau``).
    info : dict
        Facts for the stats (scales, objective at the guess).
    """

    x0: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    p: np.ndarray
    decode: Callable[[np.ndarray], dict]
    info: dict = field(default_factory=dict)


@dataclass
class NlpTemplate:
    """A transcribed, parametrized NLP ``min f(x, p) s.t. lbg ≤ g(x, p) ≤ ubg, lbx ≤ x ≤ ubx``.

    Attributes
    ----------
    x, p, f, g : casadi.MX
        Decision vector, parameters, scaled objective and scaled constraints.
    lbg, ubg : ndarray, shape (ng,)
        Constraint bounds (they depend only on the structure).
    layout : ParameterLayout
    info : dict
        Constraint counts and blocks, sizes.
    data : dict
        What the transcription needs to fill values and decode (Functions, sizes).
    t_build : float
        Wall time of the transcription, s.
    solvers : dict
        Built solvers by option key (:func:`rlocp.ocp.nlp.solve.solver_for`).
    """

    x: Any
    p: Any
    f: Any
    g: Any
    lbg: np.ndarray
    ubg: np.ndarray
    layout: ParameterLayout
    info: dict = field(default_factory=dict)
    data: dict = field(default_factory=dict)
    t_build: float = 0.0
    solvers: dict = field(default_factory=dict)

    @property
    def objective_function(self) -> ca.Function:
        """``J(x, p)``: the objective before its scale (the ``objective_scale`` block)."""
        if "J" not in self.data:
            self.data["J"] = ca.Function("J", [self.x, self.p], [self.data["J_expr"]])
        return self.data["J"]

    def fingerprint(self) -> str:
        """SHA-256 of the serialized NLP Function ``nlp(x, p) -> (f, g)``: the structure that a
        compiled solver is built from."""
        if "fingerprint" not in self.data:
            fn = ca.Function("nlp", [self.x, self.p], [self.f, self.g])
            self.data["fingerprint"] = hashlib.sha256(fn.serialize().encode()).hexdigest()
        return self.data["fingerprint"]


#: Most templates (with their solvers) one process keeps; the least recently used is dropped
#: first. A spatial template with its solver holds 0.3–1 GB (the dual xArm7's ``ocp``), so a
#: process that visits many robots or structures stays bounded; a sweep uses one.
MAX_TEMPLATES = 8

_TEMPLATES: OrderedDict = OrderedDict()


def template_for(key: tuple, owner, build: Callable[[], NlpTemplate]) -> tuple[NlpTemplate, bool]:
    """The template of ``key`` built in this process, or ``build()`` and keep it (at most
    :data:`MAX_TEMPLATES`, the least recently used dropped first).

    Parameters
    ----------
    key : tuple
        What fixes the template's structure (hashable; for the OCPs
        :meth:`rlocp.ocp.formulation.formulation.Formulation.structure_key`).
    owner : object
        The object the template was built from (a robot); a kept template is reused only for the
        same object, so a key that holds its ``id`` never matches a new object at a reused address.
    build : callable
        Builds the template when none is kept.

    Returns
    -------
    template : NlpTemplate
    reused : bool
        Whether it came from this process's cache.
    """
    hit = _TEMPLATES.get(key)
    if hit is not None and hit[0] is owner:
        _TEMPLATES.move_to_end(key)
        return hit[1], True
    tpl = build()
    _TEMPLATES[key] = (owner, tpl)
    _TEMPLATES.move_to_end(key)
    while len(_TEMPLATES) > max(1, int(MAX_TEMPLATES)):
        _TEMPLATES.popitem(last=False)
    return tpl, False


def clear_templates() -> None:
    """Forget the templates (and their solvers) of this process."""
    _TEMPLATES.clear()
