"""Conditional RLS (eqs. 4-8, 18): regressor consistency, convergence, projection, gates, P."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import ideal, make_scenario, run, simulate_scenario
from marc.config import EstimatorParams
from marc.control import rls_config
from marc.control.rls import ConditionalRls, TriangularRegressor, min_eig_sym3

OFF_NOMINAL = {"kind": "ideal", "J": 28e-4, "D": 14e-3, "U": 13e-2, "coulomb": 0.0}


def test_min_eig_sym3_matches_numpy():
    rng = np.random.default_rng(0)
    for _ in range(200):
        X = rng.normal(size=(3, 3)) * rng.uniform(0.01, 10, 3)
        A = X @ X.T
        got = min_eig_sym3(A[0, 0], A[0, 1], A[0, 2], A[1, 1], A[1, 2], A[2, 2])
        assert got == pytest.approx(np.linalg.eigvalsh(A)[0], rel=1e-7, abs=1e-9 * np.trace(A))
    assert min_eig_sym3(2, 0, 0, 3, 0, 5) == pytest.approx(2)


def test_triangular_regressor_is_consistent_with_eq2():
    """Samples of an exact eq. 2 motion with held torque: phi^T [J, D, U] = filtered u."""
    J, D, U, T = 20e-4, 10e-3, 10e-2, 4e-4
    from marc.config import Encoder, PlantConfig
    plant = ideal(PlantConfig(kind="ideal", coulomb=0.0, encoder=Encoder(0, 0.0)), T)
    plant.reset(0.4)
    reg = TriangularRegressor(25, T)
    worst = 0.0
    for k in range(400):
        u = 0.1 * math.sin(0.4) + 0.05 * math.sin(2 * math.pi * 3 * k * T)
        reg.push(plant.measure(), u)
        plant.step(u)
        if reg.ready:
            f1, f2, f3, uf = reg.regress()
            worst = max(worst, abs(J * f1 + D * f2 + U * f3 - uf) / abs(uf))
    assert worst < 1e-5


@pytest.mark.parametrize("forgetting", ["per_parameter", "scalar"])
@pytest.mark.parametrize("plant", [
    OFF_NOMINAL,                                                            # +40, +40, +30 %
    dict(OFF_NOMINAL, J=30e-4, D=15e-3, U=15e-2),                           # +50 % each
    dict(OFF_NOMINAL, J=26e-4, D=6e-3, U=6e-2),                             # +30, -40, -40 %
    dict(OFF_NOMINAL, encoder={"counts_per_rev": 131072, "noise": 0.0}),    # 17-bit encoder
])
def test_estimates_reach_the_true_values_within_2_percent(plant, forgetting):
    sc = make_scenario(plant=plant, controllers=[
        {"name": "Ia", "kind": "marc", "algorithm": 1, "adaptive": True,
         "estimator": {"forgetting": forgetting}}])
    r = run(sc).controllers["Ia"]
    for name, err in r.estimate_error.items():
        assert abs(err) < 0.02, (name, err)


def _rls_run(est: dict, plant=OFF_NOMINAL, duration=4.0):
    sc = make_scenario(duration=duration, plant=plant, controllers=[
        {"name": "Ia", "kind": "marc", "algorithm": 1, "adaptive": True, "estimator": est}])
    return sc, ideal(sc.plant, sc.timing.Tu)


def test_projection_keeps_estimates_in_bounds(recorder):
    """True J = 28e-4 with J_max = 24e-4 and U_max = 0.11: the estimates reach the bounds
    and never pass them."""
    sc, p = _rls_run({"J_max": 24e-4, "U_max": 0.11})
    simulate_scenario(sc, p, sinks=(recorder,))
    J = np.array([e.record.J for e in recorder.events("Ia")])
    U = np.array([e.record.U for e in recorder.events("Ia")])
    assert np.all(J <= 24e-4) and np.all(J >= 2e-4)
    assert np.all(U <= 0.11)
    assert J.max() == pytest.approx(24e-4) and U.max() == pytest.approx(0.11)


@pytest.mark.parametrize("est", [{"theta_min": 10.0}, {"kappa_min": 1e9}])
def test_no_update_when_a_pe_condition_fails(recorder, est):
    sc, p = _rls_run(est)
    _, ctrl = simulate_scenario(sc, p, sinks=(recorder,))
    records = recorder.events("Ia")
    assert len(records) == 1000 and not any(e.record.updated for e in records)
    assert ctrl.adaptive.rls.estimate == [20e-4, 10e-3, 10e-2]
    p0 = [getattr(EstimatorParams(), f"p0_{n}") for n in "JDU"]       # the defaults
    assert ctrl.adaptive.rls.P == [[p0[i] if i == j else 0.0 for j in range(3)] for i in range(3)]


def test_gate_18_follows_the_paper_thresholds():
    rls = ConditionalRls(rls_config(EstimatorParams(kappa_min=0.0)), (20e-4, 10e-3, 10e-2))
    phi = (5.0, 1.0, 0.5)
    assert rls.update(phi, 0.1, 0.5, 1.0, 2.0)
    for theta_d, omega_d, alpha_d in ((0.05, 1.0, 2.0), (0.5, 0.4, 2.0), (0.5, 1.0, 0.9)):
        assert not rls.update(phi, 0.1, theta_d, omega_d, alpha_d)
    assert rls.update(phi, 0.1, 0.5, -1.0, -2.0)            # |theta_d'|, |theta_d''|


@pytest.mark.parametrize("forgetting", ["per_parameter", "scalar"])
def test_covariance_stays_symmetric_positive_definite(forgetting):
    """Random regressors with noise, 5000 updates: P symmetric and positive definite."""
    rls = ConditionalRls(rls_config(EstimatorParams(forgetting=forgetting, kappa_min=0.0)),
                         (20e-4, 10e-3, 10e-2))
    rng = np.random.default_rng(2)
    truth = np.array([28e-4, 14e-3, 13e-2])
    for _ in range(5000):
        phi = rng.normal(size=3) * (5.0, 1.5, 0.7)
        u = phi @ truth + 1e-4 * rng.normal()
        assert rls.update(tuple(phi), float(u), 1.0, 1.0, 2.0)
        P = np.array(rls.P)
        assert np.array_equal(P, P.T)
        assert np.linalg.eigvalsh(P)[0] > 0
    assert np.allclose(rls.estimate, truth, rtol=0.02)
