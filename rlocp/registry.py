"""Method registry: names such as ``"task-level"`` or ``"ocp"`` map to method classes.

Every registered class is a :class:`rlocp.method.Method`, whose docstring states the contract
(``settings_class``, one settings resolution, ``run(problem, initial_plan=None) -> PlanResult``).
Settings classes name their method in the class attribute ``method``. As with scipy's
``solve_ivp(method=...)``, :func:`get_method` accepts a name or the class itself. A method's
``warm_start`` names another method, so :func:`resolve_warm_start` is here too.
"""

from __future__ import annotations

from typing import Callable

from rlocp.errors import InputError
from rlocp.method import METHOD_KINDS, Method, is_validated, mark_validated, warm_start_of, without_warm_start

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


def check_warm_chain(problem, name: str, settings) -> None:
    """Follow the warm starts from method ``name`` (its resolved ``settings``, then each warm
    start's own settings for ``problem``) and refuse a chain that comes back to a method in it:
    each would run the next first, without end.

    Raises
    ------
    InputError
        One line naming the loop, e.g. ``ocp-reduced → ocp → ocp-reduced``.
    """
    chain, warm = [name], warm_start_of(settings)
    while warm is not None:
        if warm in chain:
            raise InputError(f"{name}.warm_start: the warm starts {' → '.join(chain + [warm])} "
                             f"come back to {warm}; set one of them to None")
        chain.append(warm)
        warm = warm_start_of(get_method(warm)(None).resolve_settings(problem))


def resolve_warm_start(problem, name: str, settings, earlier: dict | None = None,
                       log: Callable[[str], None] | None = None, resolved: dict | None = None, runtime=None):
    """The initial plan of method ``name`` from its settings' ``warm_start``, and the settings to run with.

    Parameters
    ----------
    problem : Problem
    name : str
        Registry name of the method that starts from the plan.
    settings : settings dataclass
        Its resolved settings; one without a warm start (:func:`warm_start_of`) has none.
    earlier : dict of str to PlanResult, optional
        Plans already made in this run (by ``rlocp solve``). The same method with the same
        settings gives the same plan, so a plan found here is used instead of planning again.
    log : callable, optional
        Sink of the one line that says where the plan comes from (an OCP passes
        :func:`rlocp.ocp.nlp.progress.note`); default: none.
    resolved : dict of str to settings, optional
        This run's settings per method (:func:`rlocp.runner.check_methods`): a warm start run here
        runs with its entry, not resolved and validated again.
    runtime : RuntimeConfig, optional
        Handed to the warm start's method (:class:`rlocp.method.Method`).

    Returns
    -------
    initial_plan : PlanResult or None
        The warm start's plan: this run's, or one made now with that method's own settings
        (``Cls(None)``). It may have failed: the method then falls back to its documented guess
        and says so in its result (:class:`rlocp.errors.WarmStartUnavailable`). None without a
        warm start, or when this run's plan of it failed.
    settings : settings dataclass
        ``settings``, with ``warm_start`` set to None when this run's plan of it failed (that
        method is not run again inside: it would fail the same way).

    Raises
    ------
    InputError
        If ``warm_start`` names an unknown method or ``name`` itself, a chain of warm starts
        that comes back to a method in it (:func:`check_warm_chain`), or the warm start's own
        settings fail validation (raised by its ``run``).
    """
    warm = warm_start_of(settings)
    if warm is None:
        return None, settings
    log = log or (lambda _line: None)
    if warm == name:
        raise InputError(f"{name}.warm_start names {name} itself")
    plan = (earlier or {}).get(warm)
    if plan is not None and plan.success:
        log(f"[{name}] warm start from this run's {warm} plan")
        return plan, settings
    if plan is not None:
        log(f"[{name}] this run's {warm} plan failed ({plan.status}), so {name} does not start from it "
            f"and does not run {warm} again: it starts without that warm start")
        out = without_warm_start(settings)
        if is_validated(settings, problem):
            mark_validated(out, problem)  # no warm start is nothing new to check
        return None, out
    check_warm_chain(problem, name, settings)
    method = get_method(warm)((resolved or {}).get(warm), runtime=runtime)
    why = f"{warm} is not among this run's earlier methods; " if earlier is not None else ""
    log(f"[{name}] warm start: running {warm} first ({why}its plan is the initial guess)")
    return method.run(problem), settings
