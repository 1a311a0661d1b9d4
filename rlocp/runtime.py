"""The process's runtime configuration: the environment, read once, in this module only.

``rlocp`` reads these variables and nothing else of the environment:

==========================  ====================================================================
``RLOCP_COMPILE``           which robots' OCPs are compiled to C when the settings leave it open
                            (``compiled=None``): ``1`` (the default; also ``true``, ``yes``, ``on``,
                            ``all``) every robot, ``planar`` planar robots only, ``0`` (also
                            ``false``, ``no``, ``off``) none
``RLOCP_THREADS``           threads of an interpreted solver's stage-wise maps when the settings
                            leave them open (``threads=None``), a positive integer
``RLOCP_CACHE_DIR``         the compiled OCP libraries' folder
``XDG_CACHE_HOME``          without ``RLOCP_CACHE_DIR``: the folder is ``$XDG_CACHE_HOME/rlocp``,
                            else ``~/.cache/rlocp``
``CC``                      the C compiler (a name on PATH or a path), else ``cc`` or ``gcc``
``RLOCP_COMPILER_FLAGS``    the C compiler's flags when the settings leave them open
==========================  ====================================================================

:func:`current` reads them once per process into a frozen :class:`RuntimeConfig`; code that needs
one takes a config as an argument (None: :func:`current`), so a caller such as the sweep hands its
workers a config explicitly instead of changing their environment.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from rlocp.errors import InputError

#: Most threads :meth:`RuntimeConfig.default_threads` picks by itself.
MAX_THREADS = 4

#: Values of ``RLOCP_COMPILE`` and the mode each means.
COMPILE_VALUES = {"1": "all", "true": "all", "yes": "all", "on": "all", "all": "all", "": "all",
                  "planar": "planar", "0": "none", "false": "none", "no": "none", "off": "none"}


def available_cpus() -> int:
    """The number of CPUs this process may use (its affinity where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class RuntimeConfig:
    """What the environment says about compiling, threads and the cache (module docstring).

    The defaults are those of an empty environment.
    """

    compile: str = "all"
    """Which robots are compiled when the settings leave it open: ``"all"``, ``"planar"`` or
    ``"none"`` (``$RLOCP_COMPILE``)."""
    threads: int | None = None
    """Threads of the interpreted stage-wise maps when the settings leave them open; None: the CPUs
    this process may use, at most :data:`MAX_THREADS` (``$RLOCP_THREADS``)."""
    cache_dir: str | None = None
    """Folder of the compiled libraries; None: ``xdg_cache_home/rlocp`` (``$RLOCP_CACHE_DIR``)."""
    xdg_cache_home: str | None = None
    """Base of the default cache folder; None: ``~/.cache`` (``$XDG_CACHE_HOME``)."""
    cc: str | None = None
    """The C compiler, a name on PATH or a path; None: ``cc`` or ``gcc`` on PATH (``$CC``)."""
    compiler_flags: str | None = None
    """C compiler flags when the settings leave them open; None: chosen by the NLP's size
    (``$RLOCP_COMPILER_FLAGS``)."""

    @classmethod
    def from_environment(cls, environ: Mapping[str, str] | None = None) -> RuntimeConfig:
        """The configuration of ``environ`` (default ``os.environ``), validated.

        Raises
        ------
        InputError
            A variable has a value it cannot take, one line naming it.
        """
        env = os.environ if environ is None else environ
        mode = env.get("RLOCP_COMPILE", "1").strip().lower()
        if mode not in COMPILE_VALUES:
            raise InputError(f"RLOCP_COMPILE must be 0, planar or 1, got {mode!r}")
        text = env.get("RLOCP_THREADS", "").strip()
        threads = None
        if text:
            try:
                threads = int(text)
            except ValueError:
                raise InputError(f"RLOCP_THREADS must be a positive integer, got {text!r}") from None
        flags = env.get("RLOCP_COMPILER_FLAGS")
        out = cls(compile=COMPILE_VALUES[mode], threads=threads,
                  cache_dir=env.get("RLOCP_CACHE_DIR") or None, xdg_cache_home=env.get("XDG_CACHE_HOME") or None,
                  cc=env.get("CC"), compiler_flags=flags.strip() if flags is not None and flags.strip() else None)
        out.validate()
        return out

    def validate(self) -> None:
        """Check every field; raise :class:`InputError` with a one-line message naming it."""
        if self.compile not in ("all", "planar", "none"):
            raise InputError(f"RuntimeConfig.compile must be 'all', 'planar' or 'none', got {self.compile!r}")
        t = self.threads
        if t is not None and (isinstance(t, bool) or not isinstance(t, int) or t < 1):
            raise InputError(f"RLOCP_THREADS must be a positive integer, got {t!r}")
        for name in ("cache_dir", "xdg_cache_home", "cc", "compiler_flags"):
            if getattr(self, name) is not None and not isinstance(getattr(self, name), str):
                raise InputError(f"RuntimeConfig.{name} must be None or a string")

    def compiles(self, planar: bool) -> bool:
        """Whether a robot (``planar`` or not) is compiled when the settings leave it open."""
        return self.compile == "all" or (self.compile == "planar" and bool(planar))

    def default_threads(self) -> int:
        """``threads``, else the CPUs this process may use, at most :data:`MAX_THREADS`."""
        return self.threads if self.threads is not None else max(1, min(MAX_THREADS, available_cpus()))

    def cache_folder(self) -> Path:
        """The compiled libraries' folder: ``cache_dir``, else ``xdg_cache_home/rlocp``, else
        ``~/.cache/rlocp``."""
        if self.cache_dir:
            return Path(self.cache_dir).expanduser()
        return Path(self.xdg_cache_home or str(Path.home() / ".cache")) / "rlocp"

    def compiler(self) -> str | None:
        """The C compiler's path: ``cc`` looked up on PATH, else ``cc`` or ``gcc``; None without one."""
        if self.cc is not None:
            return shutil.which(self.cc)
        return shutil.which("cc") or shutil.which("gcc")


_CURRENT: RuntimeConfig | None = None


def current() -> RuntimeConfig:
    """This process's configuration, read from the environment on the first call.

    Raises
    ------
    InputError
        A variable has a value it cannot take (:meth:`RuntimeConfig.from_environment`).
    """
    global _CURRENT  # noqa: PLW0603 - read once per process
    if _CURRENT is None:
        _CURRENT = RuntimeConfig.from_environment()
    return _CURRENT
