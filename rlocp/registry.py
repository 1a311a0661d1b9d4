"""Method registry: names such as ``"task-level"`` or ``"ocp"`` map to method classes.

Every registered class is a :class:`rlocp.method.Method`, whose docstring states the contract
(``settings_class``, one settings resolution, ``run(problem, initial_plan=None) -> PlanResult``).
Settings classes name their method in the class attribute ``method``. As with scipy's
``solve_ivp(method=...)``, :func:`get_method` accepts a name or the class itself.
"""

from __future__ import annotations

from rlocp.errors import InputError
from rlocp.method import METHOD_KINDS, Method, warm_start_of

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
        if cls.kind not in METHOD_KINDS:
            raise TypeError(f"{name}: {cls.__name__}.kind must be one of {METHOD_KINDS}, got {cls.kind!r}")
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


def kind_of(name: str) -> str | None:
    """The :attr:`~rlocp.method.Method.kind` of the method registered as ``name``; None if none is."""
    _load_builtin_methods()
    cls = METHODS.get(name)
    return None if cls is None else cls.kind


def run_order(names=None) -> list[str]:
    """``names`` (default: every registered method) in the order ``rlocp solve`` runs them.

    The heuristics first, in the given order; then the OCPs, each after the OCP its default
    settings' ``warm_start`` names when that one is among ``names`` (so ``ocp`` follows
    ``ocp-reduced``, whose plan it starts from), else in the given order.

    Raises
    ------
    InputError
        For an unknown name (:func:`get_method`).
    """
    _load_builtin_methods()
    names = list(METHODS) if names is None else list(names)
    classes = {n: get_method(n) for n in names}
    ocps = [n for n in names if classes[n].kind == "ocp"]
    out: list[str] = []

    def place(n: str, path: tuple[str, ...]) -> None:
        if n in out:
            return
        warm = warm_start_of(classes[n].default_settings())
        if warm in ocps and warm not in path:  # a loop of warm starts keeps the given order
            place(warm, path + (n,))
        out.append(n)

    for n in ocps:
        place(n, (n,))
    return [n for n in names if classes[n].kind != "ocp"] + out
