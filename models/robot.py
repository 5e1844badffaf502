"""Reduced robot plant (eqs 5, 7, 11): a base-excited mass-spring-damper along the approach direction."""

from __future__ import annotations


def robot_acceleration(x_c: float, v_c: float, x_r: float, v_r: float, F_robot: float,
                       m: float, k_r: float, c_r: float) -> float:
    """Flange acceleration [m/s^2]: (c_r (v_c - v_r) + k_r (x_c - x_r) - F_robot) / m  (eq 11).

    ``x_c``, ``v_c`` [m, m/s]: commanded motion (the motion law of the controller). ``F_robot`` [N]: force the
    end-effector puts on the flange, positive pushing the robot back (F_b + F_e + F_f; the contact force for the
    rigid end-effector). ``m`` [kg]: m_r, or m_r + m_t with the rigid end-effector.
    """
    return (c_r * (v_c - v_r) + k_r * (x_c - x_r) - F_robot) / m
