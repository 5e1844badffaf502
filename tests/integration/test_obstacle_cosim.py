"""Body-region obstacles (ISO/TS 15066 Annex A: the chest and the hand, transient and clamped) co-simulated with
the pythonfmu FMUs at the recommended settings (1 ms, the fig5 / fig4 systems with obstacle overrides) against
the monolithic reference: the peak contact force within 1 %."""

import dataclasses

import pytest

from eecosim.paper.collision import run_collision
from eecosim.paper.systems import scenario_system
from eecosim.models.scenarios import scenario

REGIONS = {"chest": dict(k_o=25e3, m_o=40.0), "hand": dict(k_o=75e3, m_o=0.6)}


def _pythonfmu(system):
    comps = [dataclasses.replace(c, fmu=c.fmu + "_pythonfmu") for c in system.components]
    return dataclasses.replace(system, components=comps)


@pytest.mark.parametrize("name", ["fig5", "fig4"])
@pytest.mark.parametrize("obstacle", [1, 2])
@pytest.mark.parametrize("region", ["chest", "hand"])
def test_body_region_peak_contact_force_matches_the_reference(name, obstacle, region, reference):
    system = _pythonfmu(scenario_system(name, obstacle=obstacle, **REGIONS[region]))
    assert system.component("ee").parameters["obstacle"] == obstacle
    res = run_collision(system)
    m = res.metrics()
    _, ref, _, _ = reference(name, obstacle=obstacle, **REGIONS[region])
    F_ref = ref.columns["F_contact"].max()
    assert F_ref > 5.0                       # a real contact (fig5 chest: 9.4 N, fig4 hand clamped: 110 N)
    assert m["peak_contact_force"] == pytest.approx(F_ref, rel=0.01)
    df = res.to_pandas()
    x_s = df["ee.x_obstacle"].to_numpy()
    x_o = scenario(name).params.x_o
    if obstacle == 2:
        assert (x_s == x_o).all() and (df["ee.v_obstacle"] == 0.0).all()
    else:   # the body region was pushed forward, as in the reference
        assert x_s[-1] > x_o
        assert x_s[-1] == pytest.approx(ref.columns["x_obstacle"][-1], rel=0.01, abs=1e-4)
