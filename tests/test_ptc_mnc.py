"""PTC (eqs. 9-12) and the MNC (eqs. 13-17): discretization, exactness, tracking."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from conftest import ideal, make_scenario, simulate_scenario
from marc.control.ptc import LiftedPtc, linear_part, zoh


def _zoh_reference(A, B, T):
    """ZOH by the augmented-matrix exponential (scipy), the textbook oracle."""
    M = np.zeros((3, 3))
    M[:2, :2], M[:2, 2] = A, B
    E = expm(M * T)
    return E[:2, :2], E[:2, 2]


@pytest.mark.parametrize("A, B, T", [
    ([[0, 1], [0, -5.0]], [0, 500.0], 4e-4),                   # Table 2 linear part
    ([[0, 1], [-50.0, -5.0]], [0, 500.0], 4e-4),               # linearized at theta = 0
    ([[0, 1], [35.0, -5.0]], [0, 500.0], 4e-4),                # at theta = pi (unstable)
    ([[0, 1], [-4e4, -300.0]], [0, 1e3], 4e-3),                # needs scaling and squaring
    ([[-2.0, 3.0], [1.0, -7.0]], [1.0, -2.0], 0.3),
])
def test_zoh_matches_matrix_exponential(A, B, T):
    Ad, Bd = zoh(*np.ravel(A), *B, T)
    Ad_ref, Bd_ref = _zoh_reference(np.array(A, float), np.array(B, float), T)
    assert np.allclose(np.reshape(Ad, (2, 2)), Ad_ref, rtol=1e-12, atol=1e-15)
    assert np.allclose(Bd, Bd_ref, rtol=1e-12, atol=1e-18)


def test_linear_part_matches_closed_form():
    """Ad = [[1, (1-e)/a], [0, e]], Bd = [(T - (1-e)/a)/(a J), (1-e)/(a J)], e = exp(-a T)."""
    J, D, T = 20e-4, 10e-3, 4e-4
    a = D / J
    e = math.exp(-a * T)
    Ad, Bd = linear_part(J, D, T)
    assert Ad == pytest.approx((1, (1 - e) / a, 0, e), rel=1e-13, abs=1e-17)
    assert Bd == pytest.approx(((T - (1 - e) / a) / (a * J), (1 - e) / (a * J)), rel=1e-11)


def test_lifted_ptc_inverts_the_frame_model():
    """x[i+1] = A x[i] + B u_PTC and y0[1] = Cd Ad x + Cd Bd u0 (eq. 10), by simulation of
    the discrete model over the two ticks."""
    Ad, Bd = linear_part(20e-4, 10e-3, 4e-4)
    ptc = LiftedPtc()
    ptc.set_model(Ad, Bd)
    Ad_m, Bd_v = np.reshape(Ad, (2, 2)), np.array(Bd)
    x0, x1 = np.array([0.3, 1.2]), np.array([0.3012, 1.25])
    u0, u1, y1 = ptc.frame(*x0, *x1)
    mid = Ad_m @ x0 + Bd_v * u0
    end = Ad_m @ mid + Bd_v * u1
    assert end == pytest.approx(x1, rel=1e-12)
    assert y1 == pytest.approx(mid[0], rel=1e-14)


def _ideal(scenario_plant, controllers, duration=4.0, nominal=None):
    return make_scenario(duration=duration, plant=scenario_plant, controllers=controllers,
                         nominal=nominal or {})


def _run(sc, recorder, name):
    return simulate_scenario(sc, ideal(sc.plant, sc.timing.Tu), name, (recorder,))


EXACT = {"kind": "ideal", "coulomb": 0.0, "encoder": {"counts_per_rev": 0, "noise": 0.0}}


def test_ptc_is_exact_at_frame_instants_on_the_linear_plant(recorder):
    """Ideal plant with U = 0 and true = nominal: PTC + PID tracks to < 1e-9 rad at every
    frame instant (and the feedback stays ~0)."""
    sc = _ideal(dict(EXACT, U=0.0), [{"name": "I", "kind": "marc", "algorithm": 1}],
                nominal={"U": 0.0})
    stats, _ = _run(sc, recorder, "I")
    e = recorder.signal("I", "theta_d") - recorder.signal("I", "theta1")
    assert np.max(np.abs(e[::2])) < 1e-9
    assert np.max(np.abs(e)) < 1e-9
    assert np.max(np.abs(recorder.signal("I", "u_fb"))) < 1e-5
    assert np.max(np.abs(recorder.signal("I", "u_ff"))) > 0.01


@pytest.mark.parametrize("algorithm", [1, 2])
def test_both_algorithms_track_the_nonlinear_plant(recorder, algorithm):
    """True = nominal (Table 2), U sin(theta) included: RMSD < 1e-6 rad for I and II, against
    1.9e-3 rad for PID alone."""
    sc = _ideal(EXACT, [{"name": "M", "kind": "marc", "algorithm": algorithm}])
    stats, _ = _run(sc, recorder, "M")
    assert stats.rmsd < 1e-6


def test_mnc_k_plus_2_beats_k_plus_1(recorder):
    """Eq. 13 as printed (k, k+2): the two held torques err in opposite directions and
    cancel over the frame; (k, k+1) leaves a first-order error, orders of magnitude larger."""
    sc = _ideal(EXACT, [{"name": "k2", "kind": "marc", "algorithm": 1},
                        {"name": "k1", "kind": "marc", "algorithm": 1, "mnc_second_sample": 1}])
    k2, _ = _run(sc, recorder, "k2")
    k1, _ = _run(sc, recorder, "k1")
    assert k1.rmsd > 100 * k2.rmsd
    assert k1.rmsd < 1e-4


def test_adaptive_algorithm_1_rediscretizes_only_after_rls_updates(recorder, monkeypatch):
    calls = []
    original = LiftedPtc.set_model

    def counting(self, Ad, Bd):
        calls.append(1)
        original(self, Ad, Bd)

    monkeypatch.setattr(LiftedPtc, "set_model", counting)
    sc = _ideal(dict(EXACT, J=28e-4), [{"name": "Ia", "kind": "marc", "algorithm": 1,
                                        "adaptive": True}], duration=2.0)
    calls.clear()
    simulate_scenario(sc, ideal(sc.plant, sc.timing.Tu), sinks=(recorder,))
    updates = sum(1 for e in recorder.events("Ia") if e.record.updated)
    assert 0 < updates and len(calls) == updates + 1            # + 1 at reset


@pytest.mark.slow
@pytest.mark.parametrize("J, D, U", [(20e-4, 10e-3, 10e-2), (64e-4, 15e-3, 12e-2),
                                     (2e-4, 0.1, 1.0), (20e-4, 0.0, 0.0)])
def test_linearized_zoh_matches_the_matrix_exponential(J, D, U):
    """Algorithm II's per-frame ZOH in closed form equals the exact ZOH of eq. 16 at every
    theta_offset (or falls back to it)."""
    from marc.control.ptc import LinearizedZoh
    lin = LinearizedZoh(J, D, U, 4e-4)
    for theta in np.linspace(-math.pi, math.pi, 41):
        w = U * math.cos(theta) / J
        A = np.array([[0.0, 1.0], [-w, -D / J]])
        Ad_ref, Bd_ref = _zoh_reference(A, np.array([0.0, 1.0 / J]), 4e-4)
        got = lin.at(w)
        assert np.allclose(np.reshape(got[:4], (2, 2)), Ad_ref, rtol=1e-13, atol=1e-16)
        assert np.allclose(got[4:], Bd_ref, rtol=1e-13, atol=1e-20)


# --- the MNC of eqs. 13 and 16 as pure functions, and the two feedforward parts alone ---

def test_mnc_eq13_is_the_unbalance_at_the_two_angles():
    from marc.control.feedforward import mnc_eq13
    for U, a, b in ((0.1, 0.3, 0.7), (0.12, -1.2, 2.5), (0.0, 1.0, 2.0)):
        assert mnc_eq13(U, a, b) == (U * math.sin(a), U * math.sin(b))


def test_mnc_eq16_plus_the_linearized_term_is_the_whole_unbalance():
    """Eq. 16 splits U sin(theta_o + delta) into U sin(theta_o) cos(delta), fed forward by
    the MNC, and U cos(theta_o) sin(delta), which the PTC's model linearized at theta_o
    carries (as U cos(theta_o) delta to first order): the two add up to the unbalance."""
    from marc.control.feedforward import mnc_eq16
    rng = np.random.default_rng(3)
    for U, th, d in rng.uniform([0.01, -3, -0.1], [0.2, 3, 0.1], size=(200, 3)):
        first, second = mnc_eq16(U, th, d)
        assert first == U * math.sin(th)
        assert second + U * math.cos(th) * math.sin(d) == pytest.approx(
            U * math.sin(th + d), abs=1e-16)
        assert mnc_eq16(U, th, 0.0)[1] == first             # no motion: the static unbalance


def test_algorithms_i_and_ii_agree_without_unbalance():
    """With U = 0 both feedforward parts are PTC on the same linear model: the same
    torques and nominal outputs (Algorithm II's frame model is then eq. 3 at every angle)."""
    from marc.control.feedforward import AlgorithmI, AlgorithmII
    a, b = AlgorithmI(4e-4), AlgorithmII(4e-4)
    for ff in (a, b):
        ff.set_model(20e-4, 10e-3, 0.0)
    for th0, om0, th1, om1 in ((0.1, 0.5, 0.1006, 0.52), (-0.4, -1.0, -0.4008, -1.01)):
        a.frame(th0, om0, th1, om1, 0.0)
        b.frame(th0, om0, th1, om1, 0.0)
        assert a.u == pytest.approx(b.u, rel=1e-9) and a.y0 == pytest.approx(b.y0, rel=1e-12)


def test_algorithm_i_frame_drives_the_zoh_model_to_the_next_state():
    """Eq. 11 on eq. 3's ZOH: the two torques of a frame (minus the MNC) take the state from
    x_d[i] to x_d[i+1] exactly (scipy's expm as the oracle)."""
    from marc.control.feedforward import AlgorithmI
    J, D, U, T = 20e-4, 10e-3, 0.1, 4e-4
    ff = AlgorithmI(T)
    ff.set_model(J, D, U)
    x0, x1 = np.array([0.2, 0.8]), np.array([0.2007, 0.85])
    ff.frame(x0[0], x0[1], x1[0], x1[1], 0.0)
    Ac, Bc = np.array([[0.0, 1.0], [0.0, -D / J]]), np.array([0.0, 1.0 / J])
    M = expm(np.block([[Ac, Bc[:, None]], [np.zeros((1, 3))]]) * T)
    Ad, Bd = M[:2, :2], M[:2, 2]
    u_ptc = [ff.u[0] - U * math.sin(x0[0]), ff.u[1] - U * math.sin(x1[0])]
    x = Ad @ (Ad @ x0 + Bd * u_ptc[0]) + Bd * u_ptc[1]
    assert x == pytest.approx(x1, rel=1e-10, abs=1e-12)
