"""Independent truths for the FMU tests: the end-effector from models/ integrated by scipy (DOP853 with event
location), and the analytical response of the base-excited robot oscillator to the (braked) trapezoidal motion."""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from eecosim.models.end_effector import back_stop_chi, bistable_forces, obstacle_chi, preload_slider_position


def bistable_truth(p, V, stop_time, sample_dt=1e-6):
    """The bi-stable end-effector with the flange at x_r = V t (tool at rest relative to it on the preloaded
    forward end-stop at t = 0). Returns dict: t, F_contact, impulse (of F_robot, cumulative), t_sensor, t_contact."""
    chi = {"c": 0.0, "be": 0.0}
    C1, C2, s = p.C1, p.C2, p.s_sensor

    def rhs(t, y):
        f = bistable_forces(p, V * t, V, y[0], y[1], chi["c"], chi["be"])
        return [y[1], f.a_t, f.F_robot]

    gs = {
        "contact": lambda t, y: y[0] - p.x_o,
        "forward": lambda t, y: y[0] - V * t,
        "back": lambda t, y: -C2 - (y[0] - V * t + C1),
        "sensor": lambda t, y: (C1 - s) - (y[0] - V * t + C1),
    }
    y = np.array([preload_slider_position(p) - C1, V, 0.0])
    t = 0.0
    side = {k: (1 if g(t, y) > 0 else -1) for k, g in gs.items()}
    events = {"contact": [], "sensor": [], "back": []}
    ts, Fc, J = [], [], []
    while t < stop_time:
        names = list(side)
        evs = []
        for k in names:
            def f(tt, yy, g=gs[k]):
                return g(tt, yy)
            f.terminal = True
            f.direction = -side[k]
            evs.append(f)
        # max_step: a contact lasts 2.6 ms or more, so no contact, end-stop or sensor crossing fits between two steps
        # (with 2e-5 the same events, peak and impulse to 1e-11, at 4x the cost)
        sol = solve_ivp(rhs, (t, stop_time), y, method="DOP853", rtol=1e-12, atol=1e-15, max_step=2e-4,
                        events=evs, dense_output=True)
        t_end = float(sol.t[-1])
        # contact force samples every sample_dt while in contact (it is 0 elsewhere), the segment end always
        if side["contact"] > 0:
            grid = np.arange(math.ceil(t / sample_dt), math.floor(t_end / sample_dt) + 1) * sample_dt
            grid = np.append(grid[(grid >= t) & (grid < t_end)], t_end)
        else:
            grid = np.array([t_end])
        Y = sol.sol(grid)
        for ti, yi in zip(grid, Y.T):
            ts.append(ti)
            Fc.append(bistable_forces(p, V * ti, V, yi[0], yi[1], chi["c"], chi["be"]).F_contact)
            J.append(yi[2])
        if sol.status != 1:
            break
        i = min((j for j, te in enumerate(sol.t_events) if len(te)), key=lambda j: sol.t_events[j][0])
        k = names[i]
        t = float(sol.t_events[i][0])
        y = np.array(sol.y_events[i][0])
        rising = side[k] < 0
        side[k] = -side[k]
        if rising and k == "contact":
            chi["c"] = obstacle_chi(p, y[1])
            events["contact"].append(t)
        elif rising and k == "back":
            chi["be"] = back_stop_chi(p, -(y[1] - V))
            events["back"].append(t)
        elif rising and k == "sensor":
            events["sensor"].append(t)
            del side["sensor"]
    return {"t": np.array(ts), "F_contact": np.array(Fc), "impulse": np.array(J), "events": events}


def trapezoid_response(t, m, k, c, a_c, V_c, d_c=None, t_brake=None):
    """Flange position [m] of m x'' + c x' + k x = c x_c' + k x_c from rest, x_c the trapezoidal motion law
    (braked from ``t_brake`` [s], in the cruise phase, at d_c to standstill if given).

    x_c = a_c/2 [q(t) - q(t - t1)] - d_c/2 [q(t - t_b) - q(t - t_s)] with q(tau) = tau^2 for tau > 0, so by
    superposition x = a_c/2 [r(t) - r(t - t1)] - d_c/2 [r(t - t_b) - r(t - t_s)] with the response to q:
    r(tau) = tau^2 - (2 m / k) [1 - exp(-zeta w tau) (cos(w_d tau) + zeta w / w_d sin(w_d tau))] (particular
    solution tau^2 - 2m/k, homogeneous part fitted to rest)."""
    t = np.asarray(t, dtype=float)
    w = math.sqrt(k / m)
    zeta = c / (2.0 * math.sqrt(k * m))
    wd = w * math.sqrt(1.0 - zeta * zeta)

    def r(tau):
        tau = np.maximum(tau, 0.0)
        return tau * tau - (2.0 * m / k) * (1.0 - np.exp(-zeta * w * tau) *
                                            (np.cos(wd * tau) + zeta * w / wd * np.sin(wd * tau)))

    t1 = V_c / a_c
    x = 0.5 * a_c * (r(t) - r(t - t1))
    if t_brake is not None:
        v_b = min(a_c * t_brake, V_c)
        t_stop = t_brake + v_b / d_c
        x = x - 0.5 * d_c * (r(t - t_brake) - r(t - t_stop))
    return x
