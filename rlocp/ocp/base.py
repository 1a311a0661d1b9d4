"""The OCP method contract shared by ``ocp`` and ``ocp-reduced``.

A method is built as ``Cls(settings)`` and run as ``Cls(settings).run(problem, initial_plan=None)
-> PlanResult`` (the contract of every method: :class:`rlocp.method.Method`):

1. the settings are resolved (:meth:`~rlocp.method.Method.resolve_settings`: the given ones, else
   the problem's, else the defaults) and validated (a user error raises
   :class:`rlocp.errors.InputError`, one line);
2. without ``initial_plan``, the ``warm_start`` setting gives it
   (:func:`rlocp.registry.resolve_warm_start`, which runs that method and says so in one line);
3. the formulation is built (:class:`rlocp.ocp.formulation.formulation.Formulation`), and the
   initial guess is made from ``initial_plan`` (:func:`rlocp.ocp.transcription.guess.usable_plan_guess`); from the interpolation
   (no plan, or an unusable one) by grid continuation (``coarse_N``: solves at N = 25, 50, ...
   below N, each from the last);
4. the subclass's transcription (:mod:`rlocp.ocp.methods`) transcribes the problem into a parametrized :class:`rlocp.ocp.nlp.template.NlpTemplate`
   (:meth:`OcpMethod.build`), once per robot and structure in a process, and fills the numbers of
   this problem (:meth:`OcpMethod.values`: guess, bounds, parameters);
5. Ipopt solves it (:func:`rlocp.ocp.nlp.solve.solve_template`), compiled and cached on disk unless
   ``compiled`` is off (:mod:`rlocp.ocp.nlp.compiled`);
6. the solution is decoded into a :class:`rlocp.results.PlanResult` on the grid of the RK4
   substeps (K = N·substeps + 1), with ``tau_ff``, the task velocities and S.

A failed solve (infeasible, iteration or time limit) is a result with ``success=False``,
``status=STATUS_SOLVER_FAILED`` and Ipopt's return status in the message; it never raises.
"""

from __future__ import annotations

import time

import numpy as np

from rlocp.method import Method, mark_validated, validate_once
from rlocp.registry import resolve_warm_start
from rlocp.ocp.between import raised_thresholds
from rlocp.ocp.formulation import functions
from rlocp.ocp.formulation.formulation import Formulation
from rlocp.ocp.ladder import attempt_record, cpu_limit, diagnosis, earliest_violation
from rlocp.ocp.nlp.progress import note, solve_label
from rlocp.ocp.nlp.solve import BUILD_KEYS, SUCCESS_STATUSES, solve_template
from rlocp.ocp.nlp.template import NlpTemplate, NlpValues, template_for
from rlocp.ocp.settings import OcpSettings
from rlocp.ocp.restarts import multi_start, perturbed_guess
from rlocp.ocp.transcription.guess import interpolation_guess, plan_guess, usable_plan_guess
from rlocp.results import STATUS_SOLVER_FAILED, STATUS_SUCCESS, PlanResult


#: A joint whose rate sits at a bound for more than this share of the plan's samples is named in
#: the result's message: the bound, not the objective, shapes its motion. On the dual xArm7 the
#: light wrist rolls can act as reaction wheels at the ±0.2 rad/s bounds (7–25 % of its default
#: plans; docs/notes/ocp-measurements.md, "The grasping tip's radius").
RATE_BOUND_SHARE = 0.25


def rate_bound_shares(rates: np.ndarray, bounds, rel: float = 1e-3) -> np.ndarray:
    """Share of the samples at which each joint's rate is at a finite bound.

    Parameters
    ----------
    rates : numpy.ndarray, shape (K, n)
        Joint rates φ̇ at the plan's samples, rad/s.
    bounds : tuple of (float or None, float or None)
        The rate bounds (lower, upper), rad/s; None is no bound.
    rel : float
        A rate within ``rel``·max(|lower|, |upper|) of a bound counts as at it.

    Returns
    -------
    numpy.ndarray, shape (n,)
        Per joint, the share of the K samples (0 … 1).
    """
    rates = np.atleast_2d(np.asarray(rates, dtype=float))
    lo, hi = (np.nan if b is None else float(b) for b in bounds)
    tol = rel * np.nanmax([abs(lo), abs(hi), 0.0])
    at = np.zeros(rates.shape, dtype=bool)
    if np.isfinite(lo):
        at |= rates <= lo + tol
    if np.isfinite(hi):
        at |= rates >= hi - tol
    return at.mean(axis=0)


def rate_bound_note(names, shares: np.ndarray, share: float = RATE_BOUND_SHARE) -> str:
    """One clause naming the joints whose ``shares`` exceed ``share``, or ``""``."""
    riders = [f"{n} {100 * s:.0f} %" for n, s in zip(names, shares) if s > share]
    if not riders:
        return ""
    return "joint rates at their bound for much of the plan: " + ", ".join(riders)


class OcpMethod(Method):
    """Base class of the OCP methods; subclasses set ``settings_class``, :meth:`build` and :meth:`values`.

    Parameters
    ----------
    settings : OcpSettings, optional
        None: the problem's settings for this method, else ``settings_class()``
        (:meth:`rlocp.method.Method.resolve_settings`).
    """

    settings_class = OcpSettings
    name = "ocp"
    kind = "ocp"

    def build(self, form: Formulation) -> NlpTemplate:  # pragma: no cover - abstract
        """Build the parametrized NLP from the formulation (the subclass's transcription)."""
        raise NotImplementedError

    def values(self, form: Formulation, tpl: NlpTemplate, guess) -> NlpValues:  # pragma: no cover - abstract
        """The numbers of ``form``'s problem for ``tpl`` (the subclass's transcription)."""
        raise NotImplementedError

    def template(self, form: Formulation) -> tuple[NlpTemplate, bool]:
        """The NLP template for ``form``: this process's, if one was built for the same robot and
        structure (:func:`rlocp.ocp.nlp.template.template_for`), else a new one; and whether it was
        reused."""
        return template_for(form.structure_key(self.name), form.robot, lambda: self.build(form))

    def run(self, problem, initial_plan: PlanResult | None = None,
            fallback_plans: tuple = (), start: int = 0) -> PlanResult:
        """Solve the OCP on ``problem`` and return the plan (module docstring: the contract).

        Parameters
        ----------
        problem : Problem
        initial_plan : PlanResult, optional
            A plan to start from instead of the ``warm_start`` setting (this run's plan of it,
            passed by the runner, or for instance the solution on a coarser grid, for a
            refinement study). One that failed or does not cover [0, T] is not used: the guess is
            then the interpolation, and the result's message says why.
        fallback_plans : sequence of PlanResult
            Plans to start from if the first solve fails (:mod:`rlocp.ocp.ladder`): ``rlocp solve``
            passes this run's successful heuristic plans, a sweep cell its neighbours'.
        start : int
            The multi-start's start (:mod:`rlocp.ocp.restarts`): 0 the usual guess, i ≥ 1 that
            guess bent by the seeded bump i (:func:`rlocp.ocp.restarts.perturbed_guess`).
        """
        st = self.resolve_settings(problem)
        validate_once(st, problem)
        t0 = time.perf_counter()
        if initial_plan is None:
            initial_plan, st = resolve_warm_start(problem, self.name, st, log=note, runtime=self.runtime)
        if st.solver.restarts > 1:
            return multi_start(self, problem, st, initial_plan, fallback_plans, log=note)
        t_warm = time.perf_counter() - t0
        form = Formulation(problem, st)
        tpl, reused = self.template(form)
        t = np.linspace(0.0, float(problem.T), st.N + 1)
        t_g = time.perf_counter()
        continuation = []
        guess, unusable = usable_plan_guess(form, self.guess_times(st, float(problem.T)), initial_plan)
        if guess is None and st.solver.coarse_N is not None and st.N > st.solver.coarse_N:
            guess, continuation = self._continuation(problem, form, t, start)
            guess.note = "; ".join(n for n in (unusable, guess.note) if n)
        elif guess is None:
            guess = interpolation_guess(form, t)
            guess.note = unusable
        if start and not continuation:  # with the continuation, its first grid was bent
            guess = perturbed_guess(form, guess, st.solver.restart_seed, start)
        t_guess = time.perf_counter() - t_g + t_warm
        values = self.values(form, tpl, guess)
        t_setup = time.perf_counter() - t0 - t_guess
        refine = guess.source.split("+")[0] in ("grid-continuation", self.name)  # this method's optimum, another grid
        cold = guess.source.split("+")[0] == "interpolation"  # bent or not, far from an optimum
        ipopt = cpu_limit(st.solver.ipopt(warm=not cold, refine=refine), st.solver.time_budget)
        t_ladder = time.perf_counter()
        out = self._solve(tpl, values, ipopt, problem, st)
        attempts = [attempt_record(guess.source, ipopt, out)]
        if not out.success and st.solver.retry:
            out, values, guess, attempts = self._ladder(problem, form, tpl, values, guess, ipopt, out, attempts,
                                                        fallback_plans, t_ladder)
        plan = values.decode(out.x)
        S, gjm = self._indices(form, plan["q"])
        out, plan, S, gjm, rounds = self._hold_between_nodes(form, tpl, values, out, plan, S, gjm, problem)
        names = [jn for arm in problem.robot.arms for jn in arm.joint_names]
        shares = rate_bound_shares(plan["v"][:, problem.robot.phi_indices], st.joint_velocity_bounds)
        xh = self._task_velocities(form, plan["q"], plan["v"])
        stats = dict(out.stats, t_setup=t_setup, t_guess=t_guess, t_template=0.0 if reused else tpl.t_build,
                     template_reused=reused, warm_start=guess.source, mu_init=ipopt.get("mu_init"),
                     warm_start_note=guess.note, N=st.N, substeps=st.substeps, method=self.name,
                     continuation=continuation, between_node_rounds=rounds, attempts=attempts,
                     rate_bound_share={n: float(v) for n, v in zip(names, shares) if v > 0},
                     min_singularity_index=float(S.min()), min_gjm_index=float(gjm.min()),
                     singularity_threshold=form.singularity_threshold if st.singularity_bound else None,
                     gjm_thresholds=[float(g) for g in form.gjm_thresholds] if st.gjm_bound else None,
                     **tpl.info, **values.info)
        if out.success:
            status, msg = STATUS_SUCCESS, (f"Ipopt: {out.return_status} in {out.stats['iterations']} iterations, "
                                           f"{out.stats['t_solve']:.2f} s")
        else:
            status, msg = STATUS_SOLVER_FAILED, (f"Ipopt: {out.return_status} after {out.stats['iterations']} "
                                                 f"iterations (max constraint violation "
                                                 f"{out.stats['constraint_violation']:.2e})")
            if len(attempts) > 1:
                msg += (f"; no attempt of the retry ladder solved it ({len(attempts)} attempts, "
                        f"{time.perf_counter() - t_ladder:.0f} s)")
            why = diagnosis(tpl, out.g, float(problem.T)) if out.g is not None else ""
            if why:
                msg += f"; {why}"
        if rounds:
            msg += (f"; singularity bounds raised at the nodes in {len(rounds)} re-solve(s) "
                    f"({sum(r['iterations'] for r in rounds)} iterations), as the plan dipped "
                    f"{100 * rounds[0]['dip']:.1f} % below them between the nodes")
        for extra in (guess.note, rate_bound_note(names, shares)):
            if extra:
                msg += f"; {extra}"
        failed_at = None if out.success or out.g is None else earliest_violation(tpl, out.g, float(problem.T))
        return PlanResult(method=self.name, success=out.success, status=status, message=msg,
                          t=plan["t"], q=plan["q"], v=plan["v"], task_velocities=xh,
                          singularity_index=S, failure_time=failed_at, tau_ff=plan["tau"], stats=stats)

    def _solve(self, tpl, values, ipopt: dict, problem, st):
        """One Ipopt solve of ``tpl`` at ``values`` with the settings ``st``'s solver choices."""
        b, rt = st.build, self.runtime
        return solve_template(tpl, values, ipopt, compiled=b.use_compiled(problem, rt), expand=b.expand,
                              flags=b.use_flags(rt), label=solve_label(self.name, st.N),
                              derivatives=b.use_derivatives(), threads=b.use_threads(rt), runtime=rt)

    def _ladder(self, problem, form, tpl, values, guess, ipopt, out, attempts, fallback_plans, t_ladder):
        """The retry ladder after a failed first solve (:mod:`rlocp.ocp.ladder`); returns
        ``(out, values, guess, attempts)`` of the first success, else of the attempt with the least
        constraint violation, with every attempt recorded."""
        st, T = form.settings, float(problem.T)
        best = (out, values, guess)
        steps = [("interpolation", None)] if guess.source != "interpolation" else []
        steps += [(p.method, p) for p in fallback_plans if p is not None and p.success]
        steps.append(("adaptive", None))
        for label, plan in steps:
            remaining = st.solver.time_budget - (time.perf_counter() - t_ladder)
            if remaining <= 0:
                attempts.append({"guess": label, "return_status": "skipped: time budget spent", "iterations": 0,
                                 "t_solve": 0.0})
                break
            if label == "adaptive":
                g, vals = guess, values
                opts = dict(st.solver.ipopt(warm=guess.source != "interpolation"), mu_strategy="adaptive")
            elif label == "interpolation":
                g = interpolation_guess(form, np.linspace(0.0, T, st.N + 1))
                vals, opts = self.values(form, tpl, g), st.solver.ipopt()
            else:
                g, why = usable_plan_guess(form, self.guess_times(st, T), plan)
                if g is None:
                    attempts.append({"guess": label, "return_status": f"skipped: {why}", "iterations": 0,
                                     "t_solve": 0.0})
                    continue
                vals, opts = self.values(form, tpl, g), st.solver.ipopt(warm=True)
            opts = cpu_limit(opts, remaining)
            note(f"[{self.name}] Ipopt failed ({attempts[-1]['return_status']}): trying again from "
                 f"{'the first guess with the adaptive barrier' if label == 'adaptive' else label}")
            o = self._solve(tpl, vals, opts, problem, st)
            attempts.append(attempt_record(g.source if label != "adaptive" else guess.source, opts, o))
            if o.success:
                return o, vals, g, attempts
            if o.stats["constraint_violation"] < best[0].stats["constraint_violation"]:
                best = (o, vals, g)
        return (*best, attempts)

    def _hold_between_nodes(self, form, tpl, values, out, plan, S, gjm, problem):
        """Re-solve from the solution with the singularity thresholds of the nodes raised around
        every interval where the plan dips below a bound (:mod:`rlocp.ocp.between`), at most
        ``between_node_rounds`` times; a re-solve that fails leaves the last success. Returns
        ``(out, plan, S, gjm, rounds)``, ``rounds`` a record per re-solve."""
        from dataclasses import replace  # noqa: PLC0415
        st, rounds = form.settings, []
        for _ in range(st.between_node_rounds):
            if not out.success:
                break
            raised, dip = raised_thresholds(form, tpl.layout.unpack(values.p, "node"), plan["t"], S, gjm)
            if raised is None:
                break
            pv = {name: tpl.layout.unpack(values.p, name) for name, _ in tpl.layout.blocks}
            pv["node"] = raised
            values = replace(values, x0=out.x, p=tpl.layout.pack(pv))
            note(f"[{self.name}] the plan dips {100 * dip:.1f} % below a singularity bound between the nodes: "
                 "raising the nodes' bounds and solving again")
            again = self._solve(tpl, values, st.solver.ipopt(warm=True, refine=True), problem, st)
            rounds.append({"dip": dip, "return_status": again.return_status,
                           "iterations": again.stats["iterations"], "t_solve": again.stats["t_solve"],
                           "t_solver_build": again.stats["t_solver_build"],
                           "solver_cache": again.stats["solver_cache"]})
            if not again.success:
                break
            # the statistics say how the method's solver was built (its first solve), not the re-solve's
            again.stats.update({k: out.stats[k] for k in BUILD_KEYS if k in out.stats})
            out, plan = again, values.decode(again.x)
            S, gjm = self._indices(form, plan["q"])
        return out, plan, S, gjm, rounds

    def _continuation(self, problem, form: Formulation, t: np.ndarray, start: int = 0):
        """Grid continuation from the interpolation: solve at ``coarse_N``, then at twice that,
        and so on below N, each from the previous solution; return the guess for N from the last
        success (or the interpolation at ``t`` if the first coarse solve fails) and a record per
        solve. The interpolation at N is only built in that case: its IK is the first grid's.
        A multi-start's ``start`` bends the first grid's guess."""
        from dataclasses import replace  # noqa: PLC0415
        st, plan, record = form.settings, None, []
        grid = st.solver.coarse_N
        while grid < st.N:
            note(f"[{self.name}] grid continuation: solving at N = {grid} first")
            # warm_start=None: the first grid starts from the interpolation, as this run does
            coarse = replace(st, N=grid, between_node_rounds=0, solver=replace(
                st.solver, coarse_N=None, warm_start=None, retry=False))
            mark_validated(coarse, problem)  # coarse_N ≥ 2 was checked with the settings
            trial = type(self)(coarse, runtime=self.runtime).run(problem, initial_plan=plan,
                                                                 start=start if plan is None else 0)
            record.append({"N": grid, "return_status": trial.stats.return_status,
                           "iterations": trial.stats.iterations, "t_solve": trial.stats.t_solve,
                           "t_solver_build": trial.stats.t_solver_build, "t_template": trial.stats.t_template})
            if not trial.success:
                break
            plan, grid = trial, 2 * grid
        if plan is None:
            guess = interpolation_guess(form, t)
            guess.note = f"grid continuation failed at N = {grid}; started from the interpolation"
            return guess, record
        out = plan_guess(form, self.guess_times(st, float(problem.T)), plan)
        out.source = "grid-continuation"  # from the interpolation through the grids in the record
        out.note = "grid continuation from N = " + ", ".join(str(r["N"]) for r in record if r["return_status"] in SUCCESS_STATUSES)
        return out, record

    @staticmethod
    def guess_times(st, T: float) -> np.ndarray:
        """Where a plan is sampled for the guess, s: the nodes (N + 1,); ``ocp`` overrides it."""
        return np.linspace(0.0, T, st.N + 1)

    @staticmethod
    def _indices(form: Formulation, Q: np.ndarray):
        f = functions.indices(form).map(Q.shape[0])
        S, gjm = f(Q.T)
        return np.asarray(S).ravel(), np.asarray(gjm).T

    @staticmethod
    def _task_velocities(form: Formulation, Q: np.ndarray, V: np.ndarray) -> np.ndarray:
        f = functions.task_velocity(form).map(Q.shape[0])
        return np.asarray(f(Q.T, V.T)).T
