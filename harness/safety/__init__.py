"""Safety by design: the safe-speed envelope of an end-effector against ISO/TS 15066 body regions
(:mod:`.envelope`) and the design of the bi-stable end-effector for it (:mod:`.design`, :mod:`.design_report`);
tables and figures in :mod:`.report`, the commands in :mod:`.cli`.

The sweep tasks ``envelope`` and ``design`` are registered as entry points (``eecosim.tasks``) and by their
modules when imported.
"""
