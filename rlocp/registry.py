"""Method registry: names such as ``"task-level"`` or ``"ocp"`` map to method classes.

Every registered class is a :class:`rlocp.method.Method`, whose docstring states the contract
(``settings_class``, one settings resolution, ``run(problem, initial_plan=None) -> PlanResult``).
Settings classes name their method in the class attribute ``method``. As with scipy's
``solve_ivp(method=...)``, :func:`get_method` accepts a name or the class itself.
"""

from __future__ import annotations

from rlocp.errors import InputError
from rlocp.method import Method

METHODS: dict[str, type[Method]] = {}


def register(name: str):
    """Class decorator: register a :class:`~rlocp.method.Method` subclass under ``name``.

    Raises
    ------
    TypeError
        If the class is not a Method (a programming error, not the user's).
    """
    def deco(cls):
        if not (isinstance(cls, type) and issubclass(cls, Method)):
            raise TypeError(f"{name}: {cls!r} is not a subclass of rlocp.method.Method")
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


def get_method(method) -> type[Method]:
    """Return the method class for a registered name or a :class:`~rlocp.method.Method` subclass.

    Raises
    ------
    InputError
        For an unknown name, listing the known ones, or a class that is not a Method.
    """
    if isinstance(method, type):
        if not issubclass(method, Method):
            raise InputError(f"{method.__name__} is not a method class (a subclass of rlocp.method.Method)")
        return method
    _load_builtin_methods()
    if method not in METHODS:
        raise InputError(f"unknown method {method!r} (known: {', '.join(sorted(METHODS)) or 'none'})")
    return METHODS[method]
