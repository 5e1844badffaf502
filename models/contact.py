"""Contact laws: obstacle (eqs 3-4, or a body region of ISO/TS 15066 Annex A), back end-stop (eq 9), forward
end-stop (eq 10), slide friction (eq 13).

Every contact force only pushes: a law whose expression changes sign while the bodies still overlap (hysteresis
damping on a fast restitution, the forward end-stop's damper when the slider leaves it) gives 0 instead.
Pure ``math``, no numpy.
"""

from __future__ import annotations

import math

from .params import HERTZ_M, HERTZ_N


def hysteresis_coefficient(k: float, e: float, v_in: float) -> float:
    """Hysteresis damping coefficient chi [N.s/m^2.5] of a Hertz contact (eq 4).

    chi = 3 (1 - e) / (2 e) * k / v_in, with ``v_in`` [m/s] the approach (penetration) velocity captured at the
    contact onset. An onset at zero approach velocity has no impact to dissipate: chi = 0.
    """
    if v_in <= 0.0:
        return 0.0
    return 3.0 * (1.0 - e) / (2.0 * e) * k / v_in


def hertz_force(delta: float, delta_dot: float, k: float, chi: float) -> float:
    """Pushing force [N] of a Hertz contact with hysteresis damping (eq 3), >= 0.

    F = k delta^m + chi delta^n delta_dot for penetration ``delta`` > 0 [m] (rate ``delta_dot`` [m/s]), m = n = 3/2;
    0 without penetration, and 0 where the damping term would make it pull.
    """
    if delta <= 0.0:
        return 0.0
    if HERTZ_M == HERTZ_N == 1.5:
        d15 = delta * math.sqrt(delta)
        f = d15 * (k + chi * delta_dot)
    else:  # pragma: no cover - the paper fixes m = n = 3/2
        f = k * delta ** HERTZ_M + chi * delta ** HERTZ_N * delta_dot
    return f if f > 0.0 else 0.0


def obstacle_penetration(x_t: float, x_o: float) -> float:
    """Penetration delta = x_t - x_o [m] of the tool into the obstacle (positive in contact)."""
    return x_t - x_o


def body_region_force(delta: float, delta_dot: float, k_o: float, c_o: float) -> float:
    """Pushing force [N] of a body region (ISO/TS 15066 Annex A: a linear spring-damper), >= 0.

    F = k_o delta + c_o delta_dot for penetration ``delta`` = x_t - x_s > 0 [m] of the tool into the body surface
    x_s (rate ``delta_dot`` = v_t - v_s [m/s]); 0 without penetration, and 0 where the damper would make it pull
    (the body region acts only in compression). No hysteresis coefficient: k_c and e_c do not enter.
    """
    if delta <= 0.0:
        return 0.0
    f = k_o * delta + c_o * delta_dot
    return f if f > 0.0 else 0.0


def body_region_acceleration(F_c: float, m_o: float) -> float:
    """Acceleration [m/s^2] of a transient body region of effective mass ``m_o`` [kg]: m_o a_s = +F_c.

    The contact force ``F_c`` [N] pushes the body region forward (away from the tool); nothing else acts on it
    (the free collision of ISO/TS 15066 Annex A). A clamped body region does not move (x_s = x_o, v_s = 0).
    """
    return F_c / m_o


def back_stop_force(x: float, x_dot: float, C2: float, k_be: float, chi_be: float) -> float:
    """Force F_e [N] of the back end-stop on the slider (eq 9), >= 0 (pushes the slider forward).

    Active when |x| > C2 on the back side (x < -C2). The penetration is -C2 - x and its rate -x_dot; eq 9 writes
    the rate as |x_dot|, which equals -x_dot on approach. On restitution (x_dot > 0) the literal |x_dot| would make
    the damping push energy into the slider, contradicting "the same formulation of Equations 3 and 4"; the
    penetration rate is used throughout so the hysteresis always dissipates.
    """
    return hertz_force(-C2 - x, -x_dot, k_be, chi_be)


def forward_stop_force(x: float, x_dot: float, C1: float, k_fe: float, c_fe: float) -> float:
    """Force F_e [N] of the forward end-stop on the slider (eq 10), <= 0 (pushes the slider back).

    F_e = -k_fe (x - C1) - c_fe x_dot when x > C1; 0 otherwise and 0 where the damper would pull.
    """
    if x <= C1:
        return 0.0
    f = -k_fe * (x - C1) - c_fe * x_dot
    return f if f < 0.0 else 0.0


def friction_force(v_r: float, v_t: float, F_n: float, mu: float, v0: float) -> float:
    """Friction F_f [N] on the tool along the slide (eq 13): mu |F_n| tanh((v_r - v_t) / v0).

    Positive when the flange moves forward faster than the tool (friction drags the tool along). The robot feels
    -F_f (eq 11). ``F_n`` enters by magnitude: friction depends on how hard the slider is pressed, not on the side.
    """
    if mu == 0.0:
        return 0.0
    return mu * abs(F_n) * math.tanh((v_r - v_t) / v0)
