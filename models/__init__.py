"""The paper's physics: bi-stable end-effector, contacts, robot plant and controller (no FMI imports).

Modules: :mod:`models.params` (presets, Tables 1-4), :mod:`models.mechanism` (eqs 1, 2, 14),
:mod:`models.contact` (eqs 3, 4, 9, 10, 13), :mod:`models.end_effector` (eqs 6, 8, 12; rigid end-effector),
:mod:`models.robot` (eqs 5, 7, 11), :mod:`models.controller` (motion law, dead time, scan cycle),
:mod:`models.scenarios` (named runs) and :mod:`models.reference` (monolithic solver, needs scipy).
Everything but :mod:`models.reference` uses the standard library only, so the FMUs can bundle it.
"""
