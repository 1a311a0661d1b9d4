"""Parse ``--vary NAME=SPEC`` options into the parameter grid of a sweep.

A SPEC is either a range ``start:stop:count`` (``count`` values from ``start`` to ``stop``, both
included, as :func:`numpy.linspace`, rounded to 12 significant digits) or a comma-separated list
``a,b,c``. The names:

``spin``
    The target's spin rate, rad/s. Planar: the scalar rate about z. Spatial: the magnitude,
    along the base problem's spin axis (a base problem that does not spin has no axis: error).
``T``
    The capture time, s.
``center.x``, ``center.y``, ``center.z``
    One coordinate of the target's centre, m. The whole target moves: its grapple points are
    translated with the centre, so they stay on its surface (``center.z`` only for a spatial
    problem).
``grapple.angle``
    Turns both grapple points about the target's centre, about the world z axis, rad (positive
    counter-clockwise); the epoch of the points (``points_at``) is unchanged.
``grapple.dx``, ``grapple.dy``, ``grapple.dz``
    Offsets every grapple point in m along one world axis (the points leave the surface: use it
    to probe the reach).
``grapple``
    Whole point lists: each comma-separated item lists the points' coordinates in order, joined
    by ``/``, for example ``2.0/1.5/2.0/0.5`` for two planar points (2.0, 1.5) and (2.0, 0.5).
    A range is not allowed here.
``phi0``
    Indices (integers from 0) into the start poses the problem file lists in its module-level
    ``PHI0_POSES``, a sequence of joint-angle tuples in rad.

Bad specs raise :class:`rlocp.errors.InputError` with one line: an unknown name, an empty range or
list, NaN or inf, a count of 0 (or not an integer), a value given twice, a name varied twice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from rlocp.errors import InputError

#: Every name ``--vary`` accepts, in the order :func:`rlocp.sweep.variants.make_variant` applies them.
NAMES = ("center.x", "center.y", "center.z", "grapple", "grapple.dx", "grapple.dy", "grapple.dz",
         "grapple.angle", "spin", "T", "phi0")


@dataclass(frozen=True)
class VarySpec:
    """One ``--vary`` option: a parameter name and its values.

    Attributes
    ----------
    name : str
        One of :data:`NAMES`.
    values : tuple
        The values in the order given: floats (SI units: rad/s, s, m, rad), ints (``phi0``
        indices) or strings of ``/``-joined coordinates (``grapple`` point lists).
    text : str
        The option as given, ``NAME=SPEC``.
    """

    name: str
    values: tuple[Any, ...]
    text: str

    def validate(self) -> None:
        """Raise :class:`InputError` unless the name is known and the values are distinct."""
        if self.name not in NAMES:
            raise InputError(f"--vary {self.text}: unknown parameter {self.name!r} (known: {', '.join(NAMES)})")
        if not self.values:
            raise InputError(f"--vary {self.text}: empty range")
        if len(set(self.values)) != len(self.values):
            raise InputError(f"--vary {self.text}: a value is given twice")


def _number(text: str, where: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise InputError(f"--vary {where}: {text.strip()!r} is not a number") from None
    if not math.isfinite(x):
        raise InputError(f"--vary {where}: {text.strip()} is not a finite number (NaN or inf)")
    return x


def _range(spec: str, where: str) -> tuple[float, ...]:
    parts = spec.split(":")
    if len(parts) != 3:
        raise InputError(f"--vary {where}: a range is start:stop:count, got {spec!r}")
    if not all(p.strip() for p in parts):
        raise InputError(f"--vary {where}: empty range (start, stop and count are all needed)")
    start, stop = _number(parts[0], where), _number(parts[1], where)
    count_f = _number(parts[2], where)
    if count_f != int(count_f):
        raise InputError(f"--vary {where}: count must be an integer, got {parts[2].strip()}")
    count = int(count_f)
    if count <= 0:
        raise InputError(f"--vary {where}: count must be at least 1, got {count}")
    if count > 1 and start == stop:
        raise InputError(f"--vary {where}: empty range (start = stop = {start:g} with {count} values)")
    # 12 significant digits: 0.02:0.06:3 gives 0.04, not 0.039999999999999994, so a value typed in a
    # list later (a resumed sweep) is the same cell
    return tuple(float(f"{x:.12g}") for x in np.linspace(start, stop, count))


def _points(item: str, where: str, n_coords: int | None) -> str:
    coords = [_number(c, where) for c in item.split("/")]
    if n_coords is not None and len(coords) != n_coords:
        raise InputError(f"--vary {where}: a grapple point list needs {n_coords} coordinates joined by '/', "
                         f"got {len(coords)} in {item!r}")
    return "/".join(repr(c) for c in coords)


def parse_vary(text: str, n_grapple_coords: int | None = None, n_poses: int | None = None,
               dim: int | None = None) -> VarySpec:
    """Parse one ``NAME=SPEC`` option.

    Parameters
    ----------
    text : str
        The option, e.g. ``"spin=0:0.06:13"`` or ``"T=60,90,120"``.
    n_grapple_coords : int, optional
        Coordinates a ``grapple`` point list must have (n_arms × dim), checked when given.
    n_poses : int, optional
        Length of the problem file's ``PHI0_POSES``, checked for ``phi0`` when given.
    dim : int, optional
        2 (planar) or 3 (spatial); a planar problem rejects ``center.z`` and ``grapple.dz``.

    Returns
    -------
    VarySpec

    Raises
    ------
    InputError
        One line naming what is wrong.
    """
    name, sep, spec = text.partition("=")
    name, spec = name.strip(), spec.strip()
    if not sep:
        raise InputError(f"--vary {text}: expected NAME=SPEC, e.g. spin=0:0.06:13 or T=60,90,120")
    if name not in NAMES:
        raise InputError(f"--vary {text}: unknown parameter {name!r} (known: {', '.join(NAMES)})")
    if dim == 2 and name in ("center.z", "grapple.dz"):
        raise InputError(f"--vary {text}: {name} needs a spatial problem (this one is planar)")
    if not spec or not spec.replace(",", "").strip():
        raise InputError(f"--vary {text}: empty range")
    if ":" in spec:
        if name == "grapple":
            raise InputError(f"--vary {text}: grapple takes a comma-separated list of point lists, not a range")
        values: tuple = _range(spec, text)
    else:
        items = [s.strip() for s in spec.split(",")]
        if not all(items):
            raise InputError(f"--vary {text}: empty item in the list")
        if name == "grapple":
            values = tuple(_points(s, text, n_grapple_coords) for s in items)
        else:
            values = tuple(_number(s, text) for s in items)
    if name == "phi0":
        if any(v != int(v) or v < 0 for v in values):
            raise InputError(f"--vary {text}: phi0 takes indices 0, 1, ... into the problem file's PHI0_POSES")
        values = tuple(int(v) for v in values)
        if n_poses is not None and max(values) >= n_poses:
            raise InputError(f"--vary {text}: index {max(values)} is beyond the problem file's PHI0_POSES "
                             f"({n_poses} poses)")
    out = VarySpec(name=name, values=values, text=text)
    out.validate()
    return out


def parse_all(texts: Sequence[str], **checks) -> tuple[VarySpec, ...]:
    """Parse every ``--vary`` option (see :func:`parse_vary` for ``checks``); a name varied twice
    is an error. Returns the specs in the order given (the report's axes follow it)."""
    specs = tuple(parse_vary(t, **checks) for t in texts)
    names = [s.name for s in specs]
    for n in names:
        if names.count(n) > 1:
            raise InputError(f"--vary names {n!r} twice")
    if "grapple" in names and any(n.startswith("grapple.") for n in names):
        raise InputError("--vary grapple (point lists) cannot be combined with grapple.dx/dy/dz/angle")
    return specs


def grid(specs: Sequence[VarySpec]) -> list[dict[str, Any]]:
    """Every combination of the specs' values, the first spec varying slowest.

    Returns
    -------
    list of dict
        ``{name: value}`` per variant; one empty dict when nothing is varied.
    """
    out: list[dict[str, Any]] = [{}]
    for s in specs:
        out = [dict(p, **{s.name: v}) for p in out for v in s.values]
    return out
