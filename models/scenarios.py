"""The paper's scenarios by name: which end-effector, which parameters, where the obstacle is, how long to run.

Names used everywhere: ``fig4`` (rigid, V_c = 0.05 m/s), ``fig5`` (bi-stable, 0.05), ``fig6`` (0.25), ``fig12``
(0.20), ``prototype`` (Table 4, V_c = 0.25).

Obstacle placement (the paper leaves it open): the obstacle sits where the commanded motion x_c is at
``t_hit = V_c / a_c + T_SETTLE``, i.e. T_SETTLE after the cruise starts, so that contact happens during the
constant-velocity phase once the start-up oscillation of the robot (165 rad/s, damping ratio 0.026) has decayed to
about 3% of its initial amplitude. An explicit ``x_o`` override wins.
"""

from __future__ import annotations

from dataclasses import dataclass

from .params import Params, ParameterError, prototype_params, simulation_params

T_SETTLE = 0.8      # s, cruise time before the nominal contact
T_AFTER = 0.6       # s, simulated time after the nominal contact
CONFIGURATIONS = ("bistable", "rigid")


@dataclass(frozen=True)
class Scenario:
    """A named run: configuration ('bistable' or 'rigid'), parameters, stop time [s]."""

    name: str
    configuration: str
    params: Params
    t_hit: float
    stop_time: float
    description: str
    controller: str = "worst_case"


_DEFS = {
    "fig4": ("rigid", simulation_params, {"V_c": 0.05}, "rigid end-effector, V_c = 0.05 m/s (Fig. 4)"),
    "fig5": ("bistable", simulation_params, {"V_c": 0.05}, "bi-stable, V_c = 0.05 m/s, working mode 1 (Fig. 5)"),
    "fig6": ("bistable", simulation_params, {"V_c": 0.25}, "bi-stable, V_c = 0.25 m/s, working mode 3 (Fig. 6)"),
    "fig12": ("bistable", simulation_params, {"V_c": 0.20}, "bi-stable, V_c = 0.20 m/s, working mode 2 (Fig. 12)"),
    "prototype": ("bistable", prototype_params, {}, "prototype of Table 4, V_c = 0.25 m/s (Figs. 17b, 19b, 20)"),
}
SCENARIO_NAMES = tuple(_DEFS)


def commanded_position(p: Params, t: float) -> float:
    """x_c [m] of the unbraked trapezoidal profile at ``t`` [s]."""
    tc = p.V_c / p.a_c
    if t <= tc:
        return 0.5 * p.a_c * t * t
    return 0.5 * p.a_c * tc * tc + p.V_c * (t - tc)


def place_obstacle(p: Params, t_settle: float = T_SETTLE) -> tuple[Params, float]:
    """Params with x_o at the commanded position T_SETTLE after cruise starts, and that nominal hit time [s]."""
    t_hit = p.V_c / p.a_c + t_settle
    return p.replace(x_o=commanded_position(p, t_hit)), t_hit


def scenario(name: str, **overrides: float) -> Scenario:
    """The named scenario with parameters overridden by name (x_o placed as described unless overridden)."""
    try:
        configuration, preset, base, description = _DEFS[name]
    except KeyError:
        raise ParameterError(f"unknown scenario {name!r}; known scenarios: {', '.join(SCENARIO_NAMES)}") from None
    p = preset(**{**base, **{k: v for k, v in overrides.items() if k != "x_o"}})
    p, t_hit = place_obstacle(p)
    if "x_o" in overrides:
        p = p.replace(x_o=overrides["x_o"])
    return Scenario(name, configuration, p, t_hit, t_hit + T_AFTER, description)
