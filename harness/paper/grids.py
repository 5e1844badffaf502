"""The grids of the paper's maps (Figs. 7-11, 14): every map spans V_c and one second parameter."""

from __future__ import annotations

V_C = [round(0.05 + 0.025 * i, 3) for i in range(11)]   # m/s, 0.05 ... 0.30: the reference's map points
V_C_COSIM = [round(0.05 + 0.00625 * i, 5) for i in range(41)]   # m/s, the co-simulation's (V_C among them)
GRIDS = {   # name -> (base scenario, second parameter, its values); every map spans V_c too
    "vm": ("fig5", "m_t", [0.25, 0.5, 0.75, 1.0]),
    "vk": ("fig5", "k_c", [1e6, 1e7, 1e8, 1e9]),
    "vkb": ("fig5", "k_b", [100.0, 200.0, 300.0, 400.0]),
    "vdt": ("fig5", "DT", [0.008, 0.016, 0.032, 0.05]),
}
