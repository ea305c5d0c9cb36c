"""The circle-criterion certificate on cases with a known answer.

Oracles: closed forms for a first-order discrete G (its Nyquist plot is a circle, so the
criterion reduces to comparing intervals on the real axis and is exact), Khalil's
continuous example (Nonlinear Systems, the circle criterion, G = 4 / ((s+1)(s/2+1)(s/3+1))),
and the closed-loop poles of the loop with the nonlinearity replaced by a linear gain
(python-control's ``loop(...).T.poles()`` on the plant linearized at theta0).
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from marc.analysis.certificate import (SINC_MIN, bisect_boundary, certified_region, certify,
                                       circle_criterion)
from marc.analysis.linear import discrete_pid, loop, rigid_plant

J, D, U, W, TY, TAU = 20e-4, 10e-3, 10e-2, 10 * math.pi, 4e-4, 1e-3   # paper Table 2, 4.1, 5.1


def test_sinc_minimum_is_the_first_side_lobe():
    """min sin(x)/x on a fine grid over [0, 20 pi] (np.sinc) is SINC_MIN, at x = 4.4934."""
    x = np.linspace(1e-9, 20 * math.pi, 2_000_001)
    values = np.sinc(x / math.pi)
    assert SINC_MIN == pytest.approx(values.min(), abs=1e-10)
    assert x[np.argmin(values)] == pytest.approx(4.4934, abs=1e-4)


def _first_order(a: float) -> control.TransferFunction:
    """G(z) = 1 / (z - a): on |z| = 1 a circle with diameter [-1/(1+a), 1/(1-a)]."""
    return control.tf([1.0], [1.0, -a], 1.0)


@pytest.mark.parametrize("alpha, beta, holds, margin", [
    # stable a = 0.5: Nyquist circle on [-2/3, 2]; the loop with a gain k has its pole at
    # 0.5 - k, stable for k in (-0.5, 1.5): the criterion is exact.
    (0.0, 1.4, True, 1 / 1.4 - 2 / 3),                 # right of Re = -1/beta: min Re G + 1/beta
    (0.0, 1.6, False, 1 / 1.6 - 2 / 3),
    (-0.4, 1.4, True, min(1 / 1.4 - 2 / 3, 1 / 0.4 - 2)),   # inside [-1/beta, -1/alpha]
    (-0.6, 1.4, False, min(1 / 1.4 - 2 / 3, 1 / 0.6 - 2)),
])
def test_circle_criterion_on_a_stable_first_order_system(alpha, beta, holds, margin):
    result = circle_criterion(_first_order(0.5), alpha, beta)
    assert result.holds is holds
    assert result.margin == pytest.approx(margin, rel=1e-9)
    gains_stable = all(abs(0.5 - k) < 1 for k in (alpha, beta))
    assert gains_stable is holds


@pytest.mark.parametrize("alpha, beta, stable, holds, margin", [
    # unstable a = 1.5: circle on [-2, -0.4], encircling the disk [-1/alpha, -1/beta]
    # once as the Nyquist criterion asks; the gain k gives the pole 1.5 - k, stable for
    # k in (0.5, 2.5). The distance is the smaller gap between the circles.
    (0.6, 2.4, True, True, min(2 - 1 / 0.6, 1 / 2.4 - 0.4)),
    # disk [-5, -3.33] outside the circle, distance 3.33 - 2 > 0, but 1 / (1 + 0.2 G)
    # is unstable (pole 1.3): the precondition alone fails the criterion
    (0.2, 0.3, False, False, 1 / 0.3 - 2),
])
def test_circle_criterion_on_an_unstable_first_order_system(alpha, beta, stable, holds,
                                                            margin):
    result = circle_criterion(_first_order(1.5), alpha, beta)
    assert (result.stable, result.holds) == (stable, holds)
    assert result.margin == pytest.approx(margin, rel=1e-9)


def _khalil() -> control.TransferFunction:
    s = control.tf("s")
    return 4 / ((s + 1) * (s / 2 + 1) * (s / 3 + 1))


def test_khalil_example_symmetric_sector():
    """|G(j omega)| <= G(0) = 4: the sector [-gamma, gamma] is certified for gamma < 1/4
    and not above (the disk of radius 1/gamma about 0 must hold the plot)."""
    assert circle_criterion(_khalil(), -0.24, 0.24).holds
    assert not circle_criterion(_khalil(), -0.26, 0.26).holds


def test_khalil_example_sector_from_zero():
    """alpha = 0: certified while beta < -1 / min Re G(j omega). With x = omega^2,
    Re G = 4 (1 - x) / q(x), q = (1 - x)^2 + x (11/6 - x/6)^2; its minimum is at a real
    root x > 0 of q + (1 - x) q' = 0. The margin is min Re G + 1/beta."""
    q = np.poly1d([1.0, -1.0]) ** 2 + np.poly1d([1.0, 0.0]) * np.poly1d([-1 / 6, 11 / 6]) ** 2
    roots = (q + np.poly1d([-1.0, 1.0]) * q.deriv()).roots
    x = roots[(abs(roots.imag) < 1e-12) & (roots.real > 0)].real
    re_min = min(4 * (1 - x) / q(x))
    beta_max = -1 / re_min
    result = circle_criterion(_khalil(), 0.0, 0.99 * beta_max)
    assert result.holds
    assert result.margin == pytest.approx(re_min + 1 / (0.99 * beta_max), rel=1e-6)
    assert not circle_criterion(_khalil(), 0.0, 1.01 * beta_max).holds


def _linear_loop_unstable(U_true: float, theta0: float, j_ratio: float = 1.0,
                          delay_samples: int = 0) -> bool:
    """Whether the PID loop is unstable with U sin replaced by the gain U cos(theta0)."""
    lp = loop(rigid_plant(j_ratio * J, D, U_true, theta0), discrete_pid(J, D, W, TY, TAU), TY,
              delay_samples, theta0=theta0)
    return bool(np.max(np.abs(lp.T.poles())) >= 1.0)


# operating angles whose gain U cos(theta0) lies in each sector
THETA0 = {"global": [0.0, math.pi / 2, math.acos(SINC_MIN)],
          "incremental": [0.0, math.pi / 2, 2.0, math.pi]}


@pytest.mark.parametrize("sector", ["global", "incremental"])
def test_certified_plants_are_stable_with_any_linear_gain_in_the_sector(sector):
    """At the certified boundary (U_max of each grid ratio; the sectors below it nest
    inside), the loop with U sin(theta) replaced by U cos(theta0), theta0 spanning the
    sector, is stable."""
    region = certified_region(J, D, W, TY, TAU, [0.5, 1.0, 8.0], 40.0, sector=sector,
                              tol=0.05)
    assert np.all(np.isfinite(region.U_max))
    for ratio, U_max in zip(region.j_ratio, region.U_max):
        assert certify(J, D, U_max, ratio * J, D, W, TY, TAU, sector=sector).holds
        for theta0 in THETA0[sector]:
            assert not _linear_loop_unstable(U_max, theta0, ratio), (ratio, U_max, theta0)


@pytest.mark.parametrize("sector, theta0, U_lo, U_hi", [
    ("global", math.acos(SINC_MIN), 10.0, 50.0), ("incremental", math.pi, 1.0, 20.0)])
def test_not_certified_where_a_linear_gain_in_the_sector_destabilizes(sector, theta0, U_lo,
                                                                      U_hi):
    """U_lin: where the loop with the gain U cos(theta0) (the sector's lower bound) goes
    unstable in [U_lo, U_hi], found by bisection on its poles. 1 % above it the
    certificate does not hold, and the certified U_max lies below U_lin."""
    lo, hi = bisect_boundary(lambda x: _linear_loop_unstable(x, theta0), U_lo, U_hi, 0.01)
    U_out = 1.01 * hi
    assert _linear_loop_unstable(U_out, theta0)
    assert not certify(J, D, U_out, J, D, W, TY, TAU, sector=sector).holds
    region = certified_region(J, D, W, TY, TAU, [1.0], U_hi, sector=sector, tol=0.01)
    assert region.U_max[0] < lo


@pytest.mark.parametrize("delay_samples, lo, hi, beyond", [(0, 1.0, 20.0, 1.01),
                                                          (1, 1e-3, 1.0, 1 / 1.01)])
def test_not_certified_beyond_the_linear_inertia_boundary(delay_samples, lo, hi, beyond):
    """J_true / J_nom 1 % past where the loop at theta0 = 0 (gain U) goes unstable, found by
    bisection on its poles: not certified. Above: the continuous design without filter or
    sampling loses stability at J_true = 9 J_nom by Routh, (D + Kd) Kp = J Ki. Below: a
    light plant raises the crossover until the computation delay destabilizes the loop."""
    _, j_lin = bisect_boundary(lambda r: _linear_loop_unstable(U, 0.0, r, delay_samples),
                               lo, hi, 1e-2 * lo)
    if delay_samples == 0:
        assert j_lin == pytest.approx(9.0, rel=0.05)
    assert _linear_loop_unstable(U, 0.0, beyond * j_lin, delay_samples)
    assert not certify(J, D, U, beyond * j_lin * J, D, W, TY, TAU, delay_samples).holds


def test_the_incremental_sector_certifies_less():
    """[-U, U] contains [SINC_MIN U, U]: its certified U_max is smaller at every ratio."""
    ratios = [0.5, 2.0]
    wide = certified_region(J, D, W, TY, TAU, ratios, 40.0, sector="incremental", tol=0.05)
    narrow = certified_region(J, D, W, TY, TAU, ratios, 40.0, sector="global", tol=0.05)
    assert np.all(wide.U_max < narrow.U_max)


def test_certified_region_brackets_its_boundary():
    """U_max is certified and U_max + tol is not; the J range at U is the grid run around 1."""
    ratios = np.array([0.5, 1.0, 2.0, 4.0, 8.0, 12.0])
    tol = 0.02
    region = certified_region(J, D, W, TY, TAU, ratios, 40.0, tol=tol)
    assert math.isnan(region.U_max[-1])            # past the J boundary: nothing certified
    for ratio, U_max in zip(ratios[:-1], region.U_max[:-1]):
        assert certify(J, D, U_max, ratio * J, D, W, TY, TAU).holds
        assert not certify(J, D, U_max + tol, ratio * J, D, W, TY, TAU).holds
    U_mid = region.U_max[3]
    assert region.j_ratio_range(U_mid) == (0.5, 4.0)
    with pytest.raises(ValueError, match="U = 1000.0: expected an unbalance certified"):
        region.j_ratio_range(1000.0)


@pytest.mark.parametrize("threshold, unstable_above", [(0.3, True), (0.7, False)])
def test_bisect_boundary_brackets_a_threshold(threshold, unstable_above):
    calls = []

    def is_unstable(x):
        calls.append(x)
        return (x > threshold) if unstable_above else (x < threshold)

    stable, unstable = bisect_boundary(is_unstable, 0.0, 1.0, 1e-6)
    assert abs(stable - unstable) <= 1e-6
    assert not is_unstable(stable) and is_unstable(unstable)
    assert min(stable, unstable) <= threshold <= max(stable, unstable)
    assert len(calls) <= 2 + math.ceil(math.log2(1 / 1e-6)) + 2


@pytest.mark.parametrize("call, message", [
    (lambda: bisect_boundary(lambda x: False, 0.0, 1.0, 0.1), "hi = 1.0: expected an end where"),
    (lambda: bisect_boundary(lambda x: x > 0.5, 1.0, 0.0, 0.1), "hi = 0.0: expected a finite"),
    (lambda: circle_criterion(_first_order(0.5), 1.0, 1.0), "alpha = 1.0: expected a number "
     "below beta"),
    (lambda: circle_criterion(_first_order(0.5), 0.0, -1.0), "beta: -1.0 must be positive"),
    (lambda: circle_criterion(control.tf([1.0, 0.0], [1.0, -0.5], 1.0), 0.0, 1.0),
     "expected a strictly proper system"),
    (lambda: certify(J, D, 0.0, J, D, W, TY, TAU), "U_true: 0.0 must be positive"),
    (lambda: certify(J, D, U, J, D, W, TY, TAU, sector="local"), "sector = 'local'"),
    (lambda: certified_region(J, D, W, TY, TAU, [2.0, 1.0], 1.0), "j_ratios = [2.0, 1.0]"),
])
def test_bad_input_raises_a_one_line_value_error(call, message):
    with pytest.raises(ValueError) as info:
        call()
    assert message in str(info.value) and "\n" not in str(info.value)
