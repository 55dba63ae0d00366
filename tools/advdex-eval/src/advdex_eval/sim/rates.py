"""The simulator's clock: physics at PHYSICS_HZ (MuJoCo's TIMESTEP in every model), controlled at a rate that
divides it (each control step runs a whole number of physics steps)."""

from __future__ import annotations

from advdex_common.errors import InputError

PHYSICS_HZ = 500.0
TIMESTEP = 1.0 / PHYSICS_HZ  # s: 50 physics steps per 10 Hz control step


def substeps(control_hz: float, physics_hz: float = PHYSICS_HZ) -> int | None:
    """Physics steps per control step: ``physics_hz / control_hz`` when it is a whole number >= 1, else None."""
    ratio = physics_hz / control_hz
    if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
        return None
    return round(ratio)


def check_control_hz(control_hz: float) -> None:
    """InputError unless ``--control-hz`` divides the physics rate."""
    if substeps(control_hz) is None:
        raise InputError(
            f"--control-hz {control_hz:g}: physics runs at {PHYSICS_HZ:g} Hz, so the control rate must divide it "
            "(e.g. 10, 20, 25, 50)"
        )
