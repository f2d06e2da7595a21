"""The controllers ``dfl compare`` knows, by name (plain data: the command line's help reads it
without importing numpy or the engine, :mod:`dfl.compare.engine`)."""

from __future__ import annotations

__all__ = ["CONTROLLERS", "DEFAULT_CONTROLLERS"]

_FL_METHODS = ("tustin", "prewarp", "backward", "filtered_tustin")

#: Controller names and what they are.
CONTROLLERS = {
    "pid": "independent-joint PID on the voltage, gains from the model (no feed-forward)",
    "pid_gravity": "PID on the voltage + gravity feed-forward R km^-1 r g(q_d)",
    "pid_ff": "PID on the voltage + gravity, velocity and acceleration feed-forward",
    "fl_continuous": "continuous feedback linearization (computed torque, evaluated continuously)",
    **{f"fl_{m}": f"digital feedback linearization (digital computed torque with the study's model), "
                  f"D(z) by {m}" for m in _FL_METHODS},
}
#: ``dfl compare``'s default controllers.
DEFAULT_CONTROLLERS = ("pid", "pid_gravity", "pid_ff", "fl_backward", "fl_tustin")
