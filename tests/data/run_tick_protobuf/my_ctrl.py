import math


class Pd:
    """PD with the nominal unbalance fed forward; logs its error."""

    signals = ("e", "de")

    def reset(self, context):
        self.U, self.Tu, self.prev, self.e, self.de = context.nominal.U, context.Tu, None, 0.0, 0.0

    def update(self, obs):
        e = obs.theta_d - obs.y
        self.de = 0.0 if self.prev is None else (e - self.prev) / self.Tu
        self.prev = self.e = e
        return 8.0 * e + 0.3 * self.de + self.U * math.sin(obs.theta_d)
