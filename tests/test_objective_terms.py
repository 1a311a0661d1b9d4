"""The running-cost terms of both transcriptions: the ``rate`` term ∫‖φ̇‖² is exact per piece
(constant acceleration) and adds to the energy, on the planar paper model and the dual UR5."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rlocp.ocp import OcpReducedSettings, OcpSettings
from rlocp.ocp.transcription.full import full_interval
from rlocp.ocp.transcription.kinematic import KinematicReduced, rate_square_mean
from rlocp.ocp.formulation.formulation import Formulation
from rlocp import load_problem

from conftest import PROBLEMS


def test_rate_square_mean_is_the_exact_mean_over_the_piece():
    rng = np.random.default_rng(0)
    rate, acc, h = rng.normal(size=5), rng.normal(size=5), 0.7
    t = np.linspace(0.0, h, 2001)
    samples = np.sum((rate[None, :] + t[:, None] * acc[None, :]) ** 2, axis=1)
    want = np.sum(0.5 * (samples[1:] + samples[:-1]) * np.diff(t)) / h  # trapezoid rule
    got = float(rate_square_mean(ca.DM(rate), ca.DM(acc), h))
    assert got == pytest.approx(want, rel=1e-6)
    # a wrong quadrature (the midpoint rate alone) would differ by h²/12·‖acc‖²
    assert abs(got - np.sum((rate + 0.5 * h * acc) ** 2)) > 1e-3


def _costs(problem, settings_cls, weights, make_interval, args):
    fns = Formulation(problem, settings_cls(objective=weights))
    F = make_interval(fns)
    return float(F(*args(fns))[-1])


@pytest.mark.parametrize("name", ["spinning", "ur5_pair"])
def test_rate_term_adds_to_the_energy_in_both_transcriptions(name):
    """For one piece at a random state: cost(energy + w·rate) = cost(energy) + w·h·mean‖φ̇‖²."""
    p = load_problem(PROBLEMS / f"{name}.py")
    rng = np.random.default_rng(1)
    n, h, w = p.robot.n_phi, 0.6, 0.3
    phi = np.asarray(p.phi0) + rng.normal(scale=0.1, size=n)
    dphi, u = rng.normal(scale=0.05, size=n), rng.normal(scale=0.01, size=n)
    want_rate = h * float(rate_square_mean(ca.DM(dphi), ca.DM(u), h))

    def reduced(fns):
        return KinematicReduced(fns).interval()

    def red_args(fns):
        kin = KinematicReduced(fns)
        phim, dphim, _ = kin.midpoint(phi, dphi, u, h)
        vb = np.asarray(kin.velocity(fns.robot.configuration(phim), dphim)).ravel()[:kin.n_lin]
        return phim, dphim, u, np.zeros(fns.sizes.nb), vb, h, fns.base_values()

    e = _costs(p, OcpReducedSettings, "energy", reduced, red_args)
    both = _costs(p, OcpReducedSettings, (("energy", 1.0), ("rate", w)), reduced, red_args)
    assert e > 0
    assert both == pytest.approx(e + w * want_rate, rel=1e-10)

    q = p.robot.configuration(phi)
    nb = Formulation(p, OcpSettings()).sizes.nb
    v = np.concatenate([np.zeros(nb), dphi])
    a = np.concatenate([rng.normal(scale=0.01, size=nb), u])

    def full_args(fns):
        return q, v, a, h, np.zeros(fns.sizes.nv)

    e = _costs(p, OcpSettings, "energy", full_interval, full_args)
    both = _costs(p, OcpSettings, (("energy", 1.0), ("rate", w)), full_interval, full_args)
    assert e > 0
    assert both == pytest.approx(e + w * want_rate, rel=1e-10)


def test_rate_bound_shares_and_the_note():
    """A joint at a rate bound for most of the samples is named, with its share; one bound None
    counts only the other; rates inside the bounds count as nothing."""
    from rlocp.ocp.base import rate_bound_note, rate_bound_shares
    K = 100
    rates = np.zeros((K, 3))
    rates[:60, 0] = 0.2            # at the upper bound 60 % of the time
    rates[:10, 1] = -0.2           # at the lower bound 10 %
    rates[:, 2] = 0.19             # inside
    np.testing.assert_allclose(rate_bound_shares(rates, (-0.2, 0.2)), [0.6, 0.1, 0.0])
    np.testing.assert_allclose(rate_bound_shares(rates, (None, 0.2)), [0.6, 0.0, 0.0])
    assert np.all(rate_bound_shares(rates, (None, None)) == 0.0)
    note = rate_bound_note(["a", "b", "c"], rate_bound_shares(rates, (-0.2, 0.2)))
    assert note == "joint rates at their bound for much of the plan: a 60 %"
    assert rate_bound_note(["a"], np.array([0.2])) == ""
