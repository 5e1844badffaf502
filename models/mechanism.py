"""The chevron bi-stable mechanism (section 2, Fig. 2): spring forces along and across the slide.

Slider coordinate ``x`` [m] is measured from the springs' neutral position, positive towards the obstacle; the
forward end-stop is at x = C1, the back end-stop (on the robot flange) at x = -C2. Pure ``math``, no numpy.
"""

from __future__ import annotations

import math


def spring_length(x: float, H: float) -> float:
    """Actual spring length L = sqrt(H^2 + x^2) [m] (eq 2)."""
    return math.sqrt(H * H + x * x)


def bistable_force(x: float, N: float, k_b: float, L0: float, H: float) -> float:
    """Component F_b [N] of the springs' force along the slide, acting on the slider (eq 1).

    F_b = N k_b (L0 - L) x / L: positive (pushing the tool forward, onto the forward end-stop) for 0 < x < C1,
    zero at x = 0, negative (pulling the tool back to the second stable position) for x < 0. Odd in x.
    """
    L = math.sqrt(H * H + x * x)
    return N * k_b * (L0 - L) * x / L


def normal_force(x: float, N: float, k_b: float, L0: float, H: float) -> float:
    """Component F_n [N] of the springs' force perpendicular to the slide (eq 14); it loads the friction (eq 13)."""
    L = math.sqrt(H * H + x * x)
    return N * k_b * (L0 - L) * H / L
