"""The contract of every method (heuristic planner or OCP), its kind and its warm-start setting.

Contract
--------
A method is a subclass of :class:`Method`, registered under its name with
:func:`rlocp.registry.register`. An implementer:

1. sets the class attribute ``settings_class``, a frozen settings dataclass whose class attribute
   ``method`` is the registry name and whose ``validate(problem)`` raises
   :class:`rlocp.errors.InputError` with one line naming the bad field, and the class attribute
   ``kind``, one of :data:`METHOD_KINDS` (``"heuristic"``: a planner that integrates a law;
   ``"ocp"``: an optimal control problem solved numerically, which ``rlocp solve`` runs after the
   heuristics, each after the method its default ``warm_start`` names, and whose failure is exit
   code 3);
2. may override :meth:`Method.default_settings` (the settings of a problem that configures none);
3. implements :meth:`Method.run`, which starts with ``settings = self.resolve_settings(problem)``
   and ``validate_once(settings, problem)``, and returns a :class:`rlocp.results.PlanResult` that
   reports a failure as a status (it raises only for bad input).

A user builds ``Cls(settings)`` (``None``: the problem's settings for the method, else the
defaults; a settings object of another class is refused in one line; ``runtime``, the process's
:class:`rlocp.runtime.RuntimeConfig` unless given, for what the settings leave to the environment) and calls
``Cls(settings).run(problem, initial_plan=None)``. What a method does with ``initial_plan`` is its
own documented choice: the heuristic planners ignore it (their plans start at rest from the
start pose); the OCPs start from it instead of their ``warm_start`` setting.

Validation once
---------------
:func:`validate_once` is the one way settings are validated: ``settings.validate(problem)``, unless
equal settings were already validated on this very problem in this process (by
:meth:`rlocp.problem.Problem.validate`, the runner's check before any method runs, or an earlier
run), so that one ``rlocp solve`` validates each method's settings once.

Warm starts
-----------
A setting ``warm_start`` names the method whose plan is another method's initial guess
(:func:`warm_start_of`). :func:`rlocp.registry.resolve_warm_start`, beside the names it looks
up, is the one place that turns it into a plan: from this run's earlier plans if it is among
them, else by running that method once, and it says which in one line.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from typing import ClassVar

from rlocp.errors import InputError

#: The kinds of method (:attr:`Method.kind`).
METHOD_KINDS = ("heuristic", "ocp")


class Method:
    """Base of every registered method; see the module contract.

    Parameters
    ----------
    settings : settings_class instance or None
        The settings to run with. None: the problem's own settings for this method
        (``problem.settings_for(name)``) if it configures them, else :meth:`default_settings`.

    runtime : RuntimeConfig, optional
        What the environment says about compiling, threads and the cache (:mod:`rlocp.runtime`);
        None: the process's, :func:`rlocp.runtime.current`. A sweep hands its workers' one here.

    Raises
    ------
    InputError
        If ``settings`` is not None and not an instance of ``settings_class``, one line.
    """

    #: Registry name (set by :func:`rlocp.registry.register`).
    name: ClassVar[str] = ""
    #: The method's frozen settings dataclass.
    settings_class: ClassVar[type] = type(None)
    #: What kind of method it is, one of :data:`METHOD_KINDS` (the module contract, step 1).
    kind: ClassVar[str] = ""

    def __init__(self, settings=None, runtime=None):
        if settings is not None and type(settings) is not self.settings_class:
            raise InputError(f"{self.name or type(self).__name__} expects {self.settings_class.__name__} "
                             f"settings, got {type(settings).__name__}")
        self.settings = settings
        self.runtime = runtime

    @classmethod
    def default_settings(cls, problem=None):
        """The settings of a problem that does not configure this method: ``settings_class()``.

        A subclass may complete them from ``problem``; a planner instead completes the defaults
        while it plans (partition, grapple points at T)."""
        return cls.settings_class()

    def resolve_settings(self, problem):
        """The settings :meth:`run` uses on ``problem``: the given ones, else the problem's for
        this method, else :meth:`default_settings` (see the class parameters). Not validated."""
        if self.settings is not None:
            return self.settings
        configured = problem.settings_for(self.name)
        return configured if configured is not None else self.default_settings(problem)

    def run(self, problem, initial_plan=None):
        """Plan on ``problem``.

        Parameters
        ----------
        problem : Problem
        initial_plan : PlanResult, optional
            A plan to start from; each method documents whether it uses it.

        Returns
        -------
        PlanResult
            Failure is a status (``success=False``), never an exception; only bad input raises
            :class:`rlocp.errors.InputError`.
        """
        raise NotImplementedError


#: Most (settings, problem) pairs :func:`validate_once` remembers; the oldest is forgotten first.
MAX_VALIDATED = 256

_VALIDATED: OrderedDict = OrderedDict()


def _validated_key(settings, problem):
    try:
        return (type(settings), hash(settings), id(problem))
    except TypeError:  # an unhashable settings object: never remembered
        return None


def validate_once(settings, problem) -> None:
    """``settings.validate(problem)``, unless settings equal to these were validated on this very
    ``problem`` object in this process (frozen settings and problems: the same check, the same answer).

    Raises
    ------
    InputError
        From ``validate``, one line naming the bad field.
    """
    if is_validated(settings, problem):
        _VALIDATED.move_to_end(_validated_key(settings, problem))
        return
    settings.validate(problem)
    mark_validated(settings, problem)


def is_validated(settings, problem) -> bool:
    """Whether :func:`validate_once` has these settings (or equal ones) as valid on ``problem``."""
    key = _validated_key(settings, problem)
    hit = _VALIDATED.get(key) if key is not None else None
    return hit is not None and hit[0] is problem and hit[1] == settings


def mark_validated(settings, problem) -> None:
    """Remember ``settings`` as valid on ``problem`` (:func:`validate_once`): after their validation,
    or for settings derived from validated ones by changes that validation covers (the grid
    continuation's coarser grid, a dropped warm start)."""
    key = _validated_key(settings, problem)
    if key is None:
        return
    _VALIDATED[key] = (problem, settings)  # the problem is kept alive, so its id is not reused
    _VALIDATED.move_to_end(key)
    while len(_VALIDATED) > MAX_VALIDATED:
        _VALIDATED.popitem(last=False)


def warm_start_of(settings) -> str | None:
    """The registry name a settings object's warm start names, or None: its solver settings'
    ``warm_start`` (the OCPs: ``settings.solver.warm_start``), else its own ``warm_start`` field."""
    solver = getattr(settings, "solver", None)
    return getattr(solver if solver is not None else settings, "warm_start", None)


def without_warm_start(settings):
    """``settings`` with the warm start of :func:`warm_start_of` set to None."""
    solver = getattr(settings, "solver", None)
    if solver is not None:
        return dataclasses.replace(settings, solver=dataclasses.replace(solver, warm_start=None))
    return dataclasses.replace(settings, warm_start=None)
