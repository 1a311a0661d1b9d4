"""Compiled solvers: C code for an NLP template's Functions, compiled once and cached on disk.

CasADi generates C for the NLP's objective, constraints and their derivatives (gradient,
constraint Jacobian, Hessian of the Lagrangian) with ``nlpsol.generate_dependencies``; the C
compiler builds a shared library, and ``nlpsol(name, "ipopt", library)`` loads it.

The cache
---------
One folder per entry, ``<cache>/<key>/``, with ``nlp.so`` and ``meta.json``. The key is a hash of
the template's serialized NLP Function (:meth:`NlpTemplate.fingerprint`), the CasADi version, the
compiler's identity and the flags, so a second run with the same robot and settings loads the
library instead of compiling it. The folder is the runtime configuration's
(:meth:`rlocp.runtime.RuntimeConfig.cache_folder`: ``$RLOCP_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/rlocp`` or ``~/.cache/rlocp``). ``meta.json`` holds the library's SHA-256: an
entry whose library is missing, differs or fails to load is rebuilt, never used. Entries are
written to a temporary folder (``<key>.tmp-<pid>-*``) and renamed into place, so a crash leaves no
half entry; the folder of a killed process is removed by ``rlocp solve`` after Ctrl-C, or by the
next compile. A lock file per entry makes concurrent processes (a sweep's workers) compile it once.

The flags are the settings' ``build.compiler_flags``, else the runtime configuration's
(``$RLOCP_COMPILER_FLAGS``; :meth:`rlocp.ocp.settings.BuildSettings.use_flags`), else chosen by the
size of the stage Functions (:func:`resolve_flags`: -O2 for small ones, -O0 for large ones).

Without a compiler, or when compiling fails, :func:`compiled_solver` warns in one line and
returns None: the caller then uses the interpreted solver.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import casadi as ca

from rlocp.runtime import RuntimeConfig, current

#: Version of the cache layout; part of every key.
CACHE_FORMAT = 2

#: The automatic flags (:func:`resolve_flags`) optimize a library whose distinct stage Functions
#: have at most this many SX instructions in all. The planar paper model has 2.3 k (its N = 50 × 4
#: library: gcc -O2 18 s against 5 s at -O0, and a third of the -O0 evaluation time); the dual UR5
#: 12 k and the dual xArm7 24 k, whose derivative code at -O0 already takes 0.5–1.5 min of gcc.
OPTIMIZE_UP_TO = 5000

#: Optimization flags of :func:`resolve_flags` for small and for large libraries.
SMALL_FLAGS, LARGE_FLAGS = "-O2", "-O0"

#: The C compiler's seconds per MB of generated C on a machine with no other load, unoptimized
#: (-O0) and optimized: the compile estimate's rates (:func:`expected_compile_time`) until the
#: cache holds measured ones: gcc 12, planar ocp-reduced, each run scaled by its load per core
#: (docs/notes/ocp-measurements.md, "Compile time against the generated C's size").
COMPILE_SECONDS_PER_MB = {"-O0": 2.8, "optimized": 10.0}


def _load_factor(load: float | None = None) -> float:
    """How much slower a single-threaded compile runs now than on an idle machine: the 1-minute
    load per core, at least 1."""
    try:
        load = os.getloadavg()[0] if load is None else load
    except OSError:  # no load average on this platform
        return 1.0
    return max(1.0, load / max(os.cpu_count() or 1, 1))


def _measured_rates(cache: Path, optimized: bool) -> list[float]:
    """The idle seconds per MB of the cache's earlier compiles with flags of the same kind."""
    rates = []
    for meta in cache.glob("*/meta.json"):
        try:
            m = json.loads(meta.read_text())
            if _optimized(m["flags"]) == optimized and m.get("c_bytes"):
                rates.append(m["t_compile"] / (m["c_bytes"] / 1e6) / _load_factor(m.get("load")))
        except (OSError, ValueError, KeyError, TypeError, ZeroDivisionError):
            continue
    return rates


def _load_now() -> float | None:
    try:
        return os.getloadavg()[0]
    except OSError:
        return None


def _optimized(flags: str) -> bool:
    return any(f.startswith("-O") and f not in ("-O0", "-Og") for f in str(flags).split())


def expected_compile_time(c_bytes: int, flags: str, cache: Path | None = None) -> float:
    """The C compiler's expected time for ``c_bytes`` of generated C with ``flags``, s.

    The rate is the median of the cache's own earlier compiles of the same kind (unoptimized or
    optimized, each scaled to an idle machine by the load it ran at), else
    :data:`COMPILE_SECONDS_PER_MB`; times the size and the load now (:func:`_load_factor`). The
    time grows faster than the size for large optimized Functions, so it is an estimate.
    """
    optimized = _optimized(flags)
    rates = sorted(_measured_rates(cache or cache_dir(), optimized))
    rate = rates[len(rates) // 2] if rates else COMPILE_SECONDS_PER_MB["optimized" if optimized else "-O0"]
    return c_bytes / 1e6 * rate * _load_factor()


class CompileWarning(UserWarning):
    """The NLP could not be compiled; the interpreted solver is used."""


def cache_dir(runtime: RuntimeConfig | None = None) -> Path:
    """The cache folder of ``runtime`` (default :func:`rlocp.runtime.current`): ``$RLOCP_CACHE_DIR``,
    else ``$XDG_CACHE_HOME/rlocp``, else ``~/.cache/rlocp``."""
    return (runtime or current()).cache_folder()


def compiler(runtime: RuntimeConfig | None = None) -> str | None:
    """The C compiler of ``runtime`` (default :func:`rlocp.runtime.current`): ``$CC`` if set (a name on
    PATH or a path), else ``cc`` or ``gcc`` on PATH (the toolchain that built the bridge); None if there
    is none."""
    return (runtime or current()).compiler()


def stage_instructions(tpl) -> int | None:
    """SX instructions of the template's distinct stage Functions, summed (each counted once,
    however often the transcription maps it); None if the template recorded no stage calls."""
    if "stagewise" not in tpl.data:
        return None
    _, calls = tpl.data["stagewise"]
    sizes = {c.function.name(): int(c.function.n_instructions()) for c in calls.calls}
    return sum(sizes.values())


def resolve_flags(flags: str | None, tpl) -> str:
    """The compiler flags for ``tpl``: ``flags`` if given (the settings' or the runtime
    configuration's, :meth:`rlocp.ocp.settings.BuildSettings.use_flags`), else :data:`SMALL_FLAGS`
    when :func:`stage_instructions` is at most :data:`OPTIMIZE_UP_TO` and :data:`LARGE_FLAGS`
    otherwise (the compile time grows much faster with the stage size than the gain per
    evaluation; docs/notes/ocp-measurements.md, "Compiler flags by size")."""
    if flags is not None:
        return flags
    n = stage_instructions(tpl)
    return SMALL_FLAGS if n is not None and n <= OPTIMIZE_UP_TO else LARGE_FLAGS


def _compiler_id(cc: str) -> str:
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
        return out.stdout.splitlines()[0] if out.stdout else cc
    except (OSError, subprocess.SubprocessError):
        return cc


def cache_key(tpl, cc: str, flags: str, variant: str = "graph") -> str:
    """Hex key of a template's compiled library (module docstring: what it covers); ``variant``
    names how its derivatives are built (:func:`rlocp.ocp.nlp.solve.solver_for`)."""
    h = hashlib.sha256()
    for part in (str(CACHE_FORMAT), tpl.fingerprint(), ca.__version__, _compiler_id(cc), flags, sys.platform,
                 variant):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:32]


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _valid_entry(folder: Path) -> bool:
    """Whether ``folder`` holds a library that matches its recorded checksum."""
    lib, meta = folder / "nlp.so", folder / "meta.json"
    try:
        recorded = json.loads(meta.read_text())["sha256"]
        return lib.is_file() and _sha256(lib) == recorded
    except (OSError, ValueError, KeyError, TypeError):
        return False


def _temp_prefix(pid: int) -> str:
    """The name part after an entry's key of the temporary folders that process ``pid`` builds in."""
    return f".tmp-{pid}-"


def remove_temp_entries(pid: int, cache: Path | None = None) -> None:
    """Remove the temporary build folders of process ``pid`` (one killed during a compile, whose
    own cleanup never ran) from the cache (default :func:`cache_dir`)."""
    for d in (cache or cache_dir()).glob(f"*{_temp_prefix(pid)}*"):
        shutil.rmtree(d, ignore_errors=True)


def _remove_stale_temp_entries(cache: Path) -> None:
    """Remove the temporary build folders of processes that no longer run (killed while compiling)."""
    for d in cache.glob("*.tmp-*-*"):
        pid = d.name.split(".tmp-", 1)[1].split("-", 1)[0]
        if not pid.isdigit():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(d, ignore_errors=True)
        except OSError:  # it runs, under another user
            pass


def _build_entry(tpl, opts: dict, cc: str, flags: str, folder: Path, derivatives=None, label: str = "ocp") -> dict:
    """Generate, compile and install the entry ``folder``; return its timings. ``derivatives``:
    a callable that returns nlpsol options with derivative Functions for the generated code;
    ``label`` names the solve in the progress lines."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_temp_entries(folder.parent)
    tmp = Path(tempfile.mkdtemp(prefix=folder.name + _temp_prefix(os.getpid()), dir=folder.parent))
    try:
        nlp = {"x": tpl.x, "p": tpl.p, "f": tpl.f, "g": tpl.g}
        plain = {k: v for k, v in opts.items() if k != "iteration_callback"}
        t0 = time.perf_counter()
        extra = derivatives() if derivatives is not None else {}
        gen = ca.nlpsol("ocp", "ipopt", nlp, dict(plain, **extra, expand=False))
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            if extra:  # generate_dependencies leaves out given derivative Functions: name them all
                cg = ca.CodeGenerator("nlp.c")
                cg.add(ca.Function("nlp", [tpl.x, tpl.p], [tpl.f, tpl.g], ["x", "p"], ["f", "g"]))
                for name in ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_grad"):
                    cg.add(gen.get_function(name))
                for fn in extra.values():
                    cg.add(fn)
                cg.generate()
            else:
                gen.generate_dependencies("nlp.c")
        finally:
            os.chdir(cwd)
        t_gen = time.perf_counter() - t0
        c_bytes = (tmp / "nlp.c").stat().st_size
        expected, load = expected_compile_time(c_bytes, flags, folder.parent), _load_now()
        from rlocp.ocp.nlp.progress import note, ticking  # noqa: PLC0415
        note(f"[{label}] generated {c_bytes / 1e6:.1f} MB of C in {t_gen:.0f} s; {Path(cc).name} {flags} needs "
             f"about {expected:.0f} s for it at this load"
             + (f" ({load:.1f} on {os.cpu_count()} cores)" if load is not None else ""))
        t0 = time.perf_counter()
        cmd = [cc, "-shared", "-fPIC", *flags.split(), str(tmp / "nlp.c"), "-o", str(tmp / "nlp.so"), "-lm"]
        with ticking(f"[{label}] compiling", expected=expected):
            out = subprocess.run(cmd, capture_output=True, text=True)
        if out.returncode != 0:
            first = (out.stderr.strip().splitlines() or ["no output"])[0]
            raise RuntimeError(f"{Path(cc).name} exited with {out.returncode}: {first}")
        t_cc = time.perf_counter() - t0
        (tmp / "nlp.c").unlink()
        meta = {"sha256": _sha256(tmp / "nlp.so"), "casadi": ca.__version__, "compiler": _compiler_id(cc),
                "flags": flags, "fingerprint": tpl.fingerprint(), "t_codegen": t_gen, "t_compile": t_cc,
                "c_bytes": c_bytes, "t_compile_expected": expected, "load": load,
                "nx": int(tpl.x.numel()), "np": int(tpl.p.numel()), "ng": int(tpl.g.numel())}
        (tmp / "meta.json").write_text(json.dumps(meta, indent=1))
        if folder.exists():  # a corrupt entry being replaced
            shutil.rmtree(folder, ignore_errors=True)
        try:
            os.replace(tmp, folder)
        except OSError:  # another process installed the same entry first
            if not _valid_entry(folder):
                raise
        return {"t_codegen": t_gen, "t_compile": t_cc}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


@contextlib.contextmanager
def _entry_lock(folder: Path):
    """An exclusive lock on ``<folder>.lock`` (POSIX ``flock``; none where it is missing), so two
    processes that need the same library (a sweep's workers) compile it once."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    with open(folder.parent / (folder.name + ".lock"), "w") as f:
        try:
            import fcntl  # noqa: PLC0415
        except ImportError:  # pragma: no cover - not POSIX
            yield
            return
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def compiled_solver(tpl, opts: dict, flags: str | None = None, variant: str = "graph", derivatives=None,
                    label: str = "ocp", runtime: RuntimeConfig | None = None):
    """The template's Ipopt solver from a compiled library: from the cache, else compiled now.

    Parameters
    ----------
    tpl : NlpTemplate
    opts : dict
        nlpsol options (Ipopt's as ``ipopt.<name>``).
    flags : str or None
        Compiler flags besides ``-shared -fPIC``; None chooses them (:func:`resolve_flags`).
    variant : str
        How the derivatives are built (part of the cache key): ``graph`` or ``stagewise``.
    derivatives : callable, optional
        Returns the nlpsol options with the derivative Functions (``jac_g``, ``hess_lag``) to
        generate; called only when the library is compiled. None: CasADi's own.
    label : str
        Names the solve in the progress note that a library is being compiled.
    runtime : RuntimeConfig, optional
        The compiler and the cache folder (default :func:`rlocp.runtime.current`).

    Returns
    -------
    solver : casadi.Function or None
        None if there is no compiler or compiling failed (after one :class:`CompileWarning`).
    info : dict
        ``compiled``, ``cache`` ("hit", "miss" or "rebuilt": a corrupt entry), ``library``,
        ``flags``, and on a miss ``t_codegen`` and ``t_compile`` in s.
    """
    flags = resolve_flags(flags, tpl)
    cc = compiler(runtime)
    if cc is None:
        warnings.warn("no C compiler found (set CC); the OCP uses the interpreted solver", CompileWarning,
                      stacklevel=2)
        return None, {"compiled": False, "cache": "no-compiler"}
    folder = cache_dir(runtime) / cache_key(tpl, cc, flags, variant)
    info = {"compiled": True, "library": str(folder / "nlp.so"), "flags": flags}
    if _valid_entry(folder):
        try:
            return ca.nlpsol("ocp", "ipopt", str(folder / "nlp.so"), opts), dict(info, cache="hit")
        except RuntimeError:
            pass  # a library that does not load is rebuilt below
        state = "rebuilt"
    else:
        state = "rebuilt" if folder.exists() else "miss"
    try:
        with _entry_lock(folder):  # one process compiles; the others wait, then load its library
            if state == "miss" and _valid_entry(folder):
                return ca.nlpsol("ocp", "ipopt", str(folder / "nlp.so"), opts), dict(info, cache="hit")
            from rlocp.ocp.nlp.progress import note  # noqa: PLC0415
            note(f"[{label}] compiling the NLP to C, once for this robot, grid and settings "
                 f"({int(tpl.x.numel())} variables; cached in {folder.parent}; RLOCP_COMPILE=0 skips it)")
            info.update(_build_entry(tpl, opts, cc, flags, folder, derivatives, label))
        return ca.nlpsol("ocp", "ipopt", str(folder / "nlp.so"), opts), dict(info, cache=state)
    except (OSError, RuntimeError, subprocess.SubprocessError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        warnings.warn(f"compiling the OCP failed ({msg}); it uses the interpreted solver", CompileWarning,
                      stacklevel=2)
        return None, {"compiled": False, "cache": "compile-failed"}
