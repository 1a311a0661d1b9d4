"""Dump, or compare, every Function the compiled bridge returns for the planar and the UR5-pair model.

Used to check that a change to the bridge's build (optimization level, split translation units,
precompiled headers) leaves its symbolic graphs unchanged::

    OLD/.venv/bin/python bench/bridge_functions.py dump /tmp/old.json
    NEW/.venv/bin/python bench/bridge_functions.py dump /tmp/new.json
    python bench/bridge_functions.py compare /tmp/old.json /tmp/new.json

``compare`` reports, per Function, whether the serialized text is identical, and otherwise the
largest difference of their outputs at random inputs (the check passes at 1e-14, relative to
max(1, |output|)) and the change of its instruction count (the graph's size, which the OCP pays at
every evaluation). It exits 1 when any Function differs beyond that.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

TOL = 1e-14


def _models() -> dict:
    """The two models of tests/test_bridge.py: the paper's planar robot and the dual UR5."""
    from rlocp.models import dual_arm_from_urdf, paper_robot
    from rlocp.models.urdf import example_robot_urdf
    ur5 = example_robot_urdf("ur_description/urdf/ur5_robot.urdf")
    return {"planar": paper_robot(), "ur5_pair": dual_arm_from_urdf(ur5, ee_frame="tool0")}


def dump(path: Path) -> None:
    """Write ``{model: {name: serialized Function}}`` and the bridge's build time per model."""
    from rlocp import bridge
    out: dict = {"_seconds": {}}
    for key, robot in _models().items():
        t0 = time.perf_counter()
        functions = bridge.build_functions(robot.model, robot.all_frames)
        out["_seconds"][key] = time.perf_counter() - t0
        out[key] = {name: f.serialize() for name, f in sorted(functions.items())}
    path.write_text(json.dumps(out))
    print(f"{path}: " + ", ".join(f"{k} {len(out[k])} Functions in {out['_seconds'][k]:.2f} s"
                                  for k in out if not k.startswith("_")))


def _max_difference(text_a: str, text_b: str, rng: np.random.Generator, n_samples: int = 5) -> float:
    import casadi as ca
    fa, fb = ca.Function.deserialize(text_a), ca.Function.deserialize(text_b)
    if fa.n_in() != fb.n_in() or fa.n_out() != fb.n_out():
        return float("inf")
    worst = 0.0
    for _ in range(n_samples):
        args = [rng.normal(size=fa.size_in(i)) for i in range(fa.n_in())]
        ra, rb = fa(*args), fb(*args)
        ra, rb = (ra, rb) if isinstance(ra, (list, tuple)) else ([ra], [rb])
        for a, b in zip(ra, rb):
            a, b = np.asarray(a.full()), np.asarray(b.full())
            if a.shape != b.shape:
                return float("inf")
            worst = max(worst, float(np.abs(a - b).max()) / max(1.0, float(np.abs(b).max())))
    return worst


def compare(path_a: Path, path_b: Path) -> int:
    """Print the comparison of two dumps; return 0 when all Functions agree (bit for bit or 1e-14)."""
    import casadi as ca
    a, b = json.loads(path_a.read_text()), json.loads(path_b.read_text())
    rng = np.random.default_rng(0)
    bad = 0
    for key in sorted(k for k in a if not k.startswith("_")):
        if set(a[key]) != set(b.get(key, {})):
            print(f"{key}: different Function names: {sorted(set(a[key]) ^ set(b.get(key, {})))}")
            bad += 1
            continue
        identical = [n for n in a[key] if a[key][n] == b[key][n]]
        print(f"{key}: {len(identical)}/{len(a[key])} Functions identical bit for bit "
              f"(bridge time {a['_seconds'][key]:.2f} s vs {b['_seconds'][key]:.2f} s)")
        for name in sorted(set(a[key]) - set(identical)):
            err = _max_difference(a[key][name], b[key][name], rng)
            na, nb = (ca.Function.deserialize(d[key][name]).n_instructions() for d in (a, b))
            print(f"  {name}: serialized text differs; max relative output difference {err:.1e}; "
                  f"{na} -> {nb} instructions")
            bad += err > TOL
        sizes = [sum(ca.Function.deserialize(t).n_instructions() for t in d[key].values()) for d in (a, b)]
        print(f"  all {key} Functions: {sizes[0]} -> {sizes[1]} instructions ({sizes[1] / sizes[0] - 1:+.1%})")
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("dump").add_argument("path", type=Path)
    cmp = sub.add_parser("compare")
    cmp.add_argument("a", type=Path)
    cmp.add_argument("b", type=Path)
    args = parser.parse_args(argv)
    if args.command == "dump":
        dump(args.path)
        return 0
    return compare(args.a, args.b)


if __name__ == "__main__":
    sys.exit(main())
