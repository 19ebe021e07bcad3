"""Motor lag: the motor torque follows the voltage with a first-order lag (armature
inductance, amplifier bandwidth). Not a friction effect and not a candidate of the diagnosis:
data with it must not get a wrong name."""

from __future__ import annotations

from .base import Effect


class MotorLag(Effect):
    """The virtual set-up filters the applied voltage with time constant ``strength``."""

    name = "motor_lag"
    strength = ("time constant of the motor torque's response to the voltage", "s")
    motor = True
    candidate = False

    def motor_lag(self, strength: float) -> float:
        return strength
