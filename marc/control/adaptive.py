"""The adaptive part of MARC (Fig. 3's RLS block): the filtered regressor, the conditional
RLS (eqs. 4-8, 18) and the model it hands to the feedforward (eq. 12).

It sees only the encoder samples, the torques applied after them and the desired state at
the regressor's instant; it may not touch the feedforward, the feedback or the plant. Its
output is the model (J, D, U, Fc) the feedforward should use.
"""

from __future__ import annotations

from marc.control.interface import EstimatorRecord
from marc.control.rls import ConditionalRls, RlsConfig, TriangularRegressor

__all__ = ["AdaptiveEstimator"]


class AdaptiveEstimator:
    """Regressor, conditional RLS and the start-up rate limit of the feedforward model.

    Parameters
    ----------
    cfg : RlsConfig
        RLS settings, one entry per parameter (3: J, D, U; 4: also Fc).
    initial : tuple of 3 or 4 floats
        Initial estimate (Table 2: the nominal J, D, U; Fc starts at 0).
    regressor : TriangularRegressor
        Builds the filtered regressor from the samples pushed in.
    max_step : float, optional
        At each call the model moves toward the RLS estimate by at most this fraction of
        each parameter's initial value (Fc: of 1 % of its projection range); None uses the
        estimate at once (eq. 12).

    Attributes
    ----------
    model : tuple of 4 floats
        The model the feedforward should use: J [kg m^2], D [N m s/rad], U [N m], Fc [N m]
        (0 without friction).
    delay : int
        Ticks between the newest sample and the regressor's centre: the desired state
        :meth:`step` needs is that many ticks old.
    push : callable
        ``push(y, u)``: one tick's encoder sample and the torque applied after it [rad],
        [N m].
    """

    def __init__(self, cfg: RlsConfig, initial: tuple[float, ...], regressor: TriangularRegressor,
                 max_step: float | None = None) -> None:
        self.rls = ConditionalRls(cfg, initial)
        self.regressor = regressor
        self.push = regressor.push
        self.friction = self.rls.n == 4
        self.delay = regressor.M + 1
        self._max_delta = None
        if max_step is not None:
            self._max_delta = [max_step * (abs(v) if v else 0.01 * (hi - lo))
                               for v, lo, hi in zip(self.rls.initial, cfg.lower, cfg.upper)]
        self.reset()

    def reset(self) -> None:
        """Initial estimate and covariance; no samples."""
        self.rls.reset()
        self.regressor.reset()
        est = self.rls.estimate                                     # the initial estimate
        self.model = (est[0], est[1], est[2], est[3] if self.friction else 0.0)

    def step(self, theta_d: float, omega_d: float, alpha_d: float) -> bool:
        """One estimator call: RLS on the window ending at the newest sample (eqs. 4-8, 18).

        Parameters
        ----------
        theta_d, omega_d, alpha_d : float
            Desired state ``delay`` ticks ago [rad], [rad/s], [rad/s^2], for the gate (18).

        Returns
        -------
        bool
            Whether :attr:`model` changed (the feedforward must be re-discretized, eq. 12).
        """
        rls = self.rls
        if not self.regressor.ready:
            rls.kappa, rls.gate, rls.updated = 0.0, False, False
            return False
        *phi, u = self.regressor.regress()
        updated = rls.update(tuple(phi), u, theta_d, omega_d, alpha_d)
        if not (updated or self._max_delta is not None):
            return False
        est = rls.estimate
        if self._max_delta is not None:
            est = [m + max(-b, min(b, e - m))
                   for m, e, b in zip(self.model, est, self._max_delta)]
        new = (est[0], est[1], est[2], est[3] if self.friction else 0.0)
        changed = new != self.model
        self.model = new
        return changed

    def record(self) -> EstimatorRecord:
        """The RLS estimate and its gates after the last :meth:`step`."""
        r = self.rls
        e = r.estimate
        return EstimatorRecord(e[0], e[1], e[2], r.kappa, r.gate, r.updated,
                               e[3] if self.friction else None)
