"""Measure the C compiler's time against the size of the generated NLP code: the rates behind the
compile estimate of ``rlocp solve`` (rlocp.ocp.nlp.compiled.COMPILE_SECONDS_PER_MB).

Each case builds one OCP library into an empty cache (Ipopt then stops after one iteration) and
prints the generated C's size, the code generation and compile times, the seconds per MB and
the estimate the library would have printed, with the 1-minute load before and after.

    python bench/compile_rate.py                      # the planar paper model, -O0 and -O2
    python bench/compile_rate.py --spatial            # also the dual UR5 at -O0 (about 2 min of gcc)
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def one(problem_file: str, method: str, N: int, flags: str) -> dict:
    from rlocp.ocp.nlp.compiled import cache_dir, expected_compile_time
    from rlocp.problem import load_problem
    from rlocp.registry import get_method
    os.environ["RLOCP_CACHE_DIR"] = tempfile.mkdtemp(prefix="rlocp-compile-rate-")
    problem = load_problem(ROOT / "problems" / problem_file)
    cls = get_method(method)
    base = cls(None).resolve_settings(problem)
    settings = replace(base, N=N, build=replace(base.build, compiled=True, compiler_flags=flags),
                       solver=replace(base.solver, coarse_N=None, warm_start=None, ipopt_options=(("max_iter", 1),)))
    load0 = os.getloadavg()[0]
    cls(settings).run(problem)
    (meta_file,) = cache_dir().glob("*/meta.json")
    meta = json.loads(meta_file.read_text())
    mb = meta["c_bytes"] / 1e6
    return {"problem": problem_file, "method": method, "N": N, "flags": flags, "nx": meta["nx"], "C MB": round(mb, 1),
            "codegen s": round(meta["t_codegen"], 1), "compile s": round(meta["t_compile"], 1),
            "s/MB": round(meta["t_compile"] / mb, 2), "estimate s": round(expected_compile_time(meta["c_bytes"], flags)),
            "load": f"{load0:.1f} -> {os.getloadavg()[0]:.1f}"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spatial", action="store_true", help="also the dual UR5's ocp-reduced at -O0")
    args = ap.parse_args()
    os.environ.setdefault("RLOCP_THREADS", "1")
    cases = [("spinning.py", "ocp-reduced", 10, "-O0"), ("spinning.py", "ocp-reduced", 25, "-O0"),
             ("spinning.py", "ocp-reduced", 10, "-O2"), ("spinning.py", "ocp-reduced", 25, "-O2")]
    if args.spatial:
        cases.append(("ur5_pair.py", "ocp-reduced", 10, "-O0"))
    for case in cases:
        print(json.dumps(one(*case)), flush=True)


if __name__ == "__main__":
    main()
