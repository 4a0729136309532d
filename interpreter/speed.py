"""Force-scaled virtual-joystick speed (seed 000 eq. 1)."""

from __future__ import annotations


def eq1_speed(rho: float, rho_min: float, rho_max: float, v_min: float, v_max: float) -> float:
    """v = v_min below rho_min, v_max above rho_max, linear in between.

    Seed 000 prints the middle case as (v_max - v_min)/(rho_max - rho_min) * rho;
    the text says it interpolates between v_min and v_max, so the offsets that
    make the three cases meet are restored: v_min + slope * (rho - rho_min).
    """
    if rho_max <= rho_min:
        raise ValueError(f"rho_max {rho_max} must be above rho_min {rho_min}")
    if rho < rho_min:
        return v_min
    if rho > rho_max:
        return v_max
    return v_min + (v_max - v_min) / (rho_max - rho_min) * (rho - rho_min)


def decision_speed(rho: float, rho_norm: float, rho_min: float, rho_max: float,
                   v_min: float, v_max: float) -> float:
    """Eq. 1 with the class's range the sleeve sent; without one, its rho_norm in [0, 1]."""
    if rho_max > rho_min:
        return eq1_speed(rho, rho_min, rho_max, v_min, v_max)
    return eq1_speed(rho_norm, 0.0, 1.0, v_min, v_max)
