"""Method registry: names such as ``"task-level"`` or ``"ocp"`` map to method classes.

A method class is built from its settings dataclass and has ``run(problem) -> PlanResult``.
Settings classes name their method in the class attribute ``method``. As with scipy's
``solve_ivp(method=...)``, :func:`get_method` accepts a name or the class itself.
"""

from __future__ import annotations

from rlocp.errors import InputError

METHODS: dict[str, type] = {}


def register(name: str):
    """Class decorator: register a method class under ``name``."""
    def deco(cls):
        METHODS[name] = cls
        cls.name = name
        return cls
    return deco


def _load_builtin_methods() -> None:
    import importlib  # noqa: PLC0415
    for mod in ("rlocp.planners", "rlocp.ocp"):
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise


def get_method(method) -> type:
    """Return the method class for a registered name or a class.

    Raises
    ------
    InputError
        For an unknown name, listing the known ones.
    """
    if isinstance(method, type):
        return method
    _load_builtin_methods()
    if method not in METHODS:
        raise InputError(f"unknown method {method!r} (known: {', '.join(sorted(METHODS)) or 'none'})")
    return METHODS[method]
