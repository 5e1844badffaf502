"""An interface model identified by the master by rollback probing, for a receiver that exports none
(``coupling = "interface"`` with ``identify = "R.position, R.velocity"``; :mod:`eecosim.engine.interface`).

The reduced model is the one :mod:`eecosim.engine.interface` moves between FMUs that declare it: a mass-spring-
damper seen at the interface following a command with constant acceleration over the step,

    m x'' = c (v_c - v) + k (x_c - x) - F,

given to the force source as its ``ifm_m``, ``ifm_k``, ``ifm_c``, ``ifm_x_c``, ``ifm_v_c``, ``ifm_a_c`` inputs
(``ifm_t_next`` = -1: no breakpoint; ``ifm_a_next`` = ``ifm_a_c``). The receiver R must be able to get and set
its state. Before the force source steps over [t, t + h], the master saves R's state, steps R with its force
input held at 0 over h/2 and over h (and, at the first step, also at :data:`F_PROBE`), reads the position and
velocity outputs and restores R each time: two probe steps per macro step, four at the first. A probe step that
R ends early (FMI 3.0) is continued from where it ended.

The model is in the force source's terms (its units, its sign): F is the source's force (``F_PROBE`` N of it), x
and v are what the source gets. The connections between them may convert units, scale (gain), shift (offset) and
negate (:mod:`eecosim.engine.connections`): the master maps both ways with the same linear transforms (a y + b)
it moves the values with: the probe force into R's input as R gets it, R's position and velocity as the source
gets them (a position or velocity the system does not connect to the source is converted from its declared unit
to the unit of the source's ``ifm_x_c`` / ``ifm_v_c``). So a robot in mm, mm/s and kN, positive the other way, is
identified as well as one in SI (:class:`Maps`).

* m, k, c (once, at the first step): least squares of the closed-form response from rest to the held probe force
  at h/2 and h (the differences of the probes with and without the force);
* the command (every step): x_c, v_c, a_c by least squares from the zero-force ends at h/2 and h, given the state
  at t and the identified plant.

R itself is not changed: it gets the force source's averaged force, as with ``averaged``; the force source
integrates the flange with the identified model inside the step. For a plant that is linear at the interface
with a piecewise-constant commanded acceleration (the paper's robot) the identification is exact to round-off;
otherwise it is the best fit of this model over each step.

**As many states as the robot needs.** At the first step the master also probes R's response from rest to the
held force (+F_PROBE and -F_PROBE, the differences with the zero-force probe) at :data:`PLANT_SAMPLES` sub-steps of
the step (R continues from each sub-step to the next; restored once per force) and fits it with a *chain* of
masses (:func:`chain_model`): the flange (the force acts on it), each mass on a spring-damper to the next, the last
(the motor side) on the servo's spring-damper to the command. One mass is eq 11's m, k, c; two are the flexible-
joint robot (models/robot.py T1-T3: flange, transmission k_g c_g, motor m_m, servo k_r c_r). The fit quality is the
largest residual of the sampled positions and velocities, each relative to its largest value (:func:`fit_error`);
the linearity check compares the responses to +F and -F the same way. The one-mass model is used when its
residual is within :data:`FIT_TOL`; else the two-mass chain (when the source takes the n-state model, ``ifm_n``
... ``ifm_z_*``: :func:`n_state_names`), else the best of them with a warning (a fallback: the run goes on with a
model outside the tolerance; refused under ``strict``). ``meta.json`` ``interface`` ``fit`` records the states,
the residuals of both, the linearity and the tolerance; ``plant`` the chain.

With the n-state model (z = x_flange, v_flange, x_motor, v_motor: the motor side is not observed) the master
estimates the hidden states and the command at every step from R's zero-force response at :data:`STEP_SAMPLES`
sub-steps (least squares of 2 * STEP_SAMPLES values for n - 2 + 3 unknowns): the hidden state the end-effector
integrates from is the one that explains R's own motion over the step, so an error (a step with a breakpoint of the
command, which the constant a_c cannot follow) does not outlive its step, as a state propagated by the master would
(the servo's mode decays over 1 / (zeta omega) = 0.24 s with Table 3's robot). The largest of these per-step
residuals (relative to the step's motion) is recorded (``fit`` ``step_residual_max``). A one-mass model goes the
same way, as the 2-state model (no hidden state), when the source takes the n-state inputs.

**What the receiver misses.** R gets the force averaged over the step (held), while the end-effector integrates
the flange with the force as it varies inside the step: R's state at the step end lacks the forced response to
F(t) - F_avg, which R's own interface model (RobotIfm) adds from the end-effector's ``ifm_dz_*`` and a vendor
robot cannot. The master carries it instead: with the n-state model (A, b) and D = 0 at the start,

    D(t + h) = exp(A h) D(t) + dz - G(h) F_avg,    G(h) = the state's response from rest to a held force of 1,

dz the end-effector's forced response over the step (its ``ifm_dz_*`` outputs), F_avg the force R got over it (the
source's force output as the connection passes it on), and the end-effector integrates from R's state plus D: the
robot as it would be had it felt the force inside each step. D is the model's own propagation, not an estimate of
R's state (that is R's, measured and fitted every step): it needs no correction and stays bounded when the model
is asymptotically stable, which a chain of positive masses, springs and dampers hung on the servo is (checked:
every eigenvalue of A with a negative real part; else D is not carried, a fallback). Without it the end-effector
met R's flange displaced by the response it missed at every step: the two-mass robot's fig6 +3.2 % at 3 ms,
-0.27 % at 1 ms, the one-mass fig5 +0.22 % on the contact force at 12 ms (docs/vendor-robots.md). ``fit``
``carried`` says whether it is (``carried_note``: why not), ``carried_max`` its largest values. :meth:`Identifier.
carried` / :meth:`Identifier.restore_carried` keep it across a rollback.

The fits run with one BLAS thread (:mod:`eecosim.engine.blas`): their matrices are too small to gain from more,
and contended threads made them 10-20 times slower.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from eecosim.engine.blas import one_thread

F_PROBE = 100.0     # N (in the force source's unit), the identification's probe force
MAX_EARLY = 1000    # a probe step ended early (FMI 3.0) is continued at most this often
IDENTIFIED = ("ifm_m", "ifm_k", "ifm_c", "ifm_x_c", "ifm_v_c", "ifm_a_c", "ifm_t_next", "ifm_a_next")
PLANT_SAMPLES = 16  # sub-steps of the first step the plant's forced response is sampled at (h / 16: a mode up to
#                     8 pi / h = 2100 rad/s at 12 ms is sampled within its Nyquist rate)
STEP_SAMPLES = 4    # sub-steps of every step the n-state model's hidden states and command are fitted to
# The fit tolerance: the largest residual of the probe responses relative to their largest value. A model within
# it moves the flange within 0.1 % of the robot's own response to the force, ten times below the 1 % the peak
# forces are asked to be within; an exact model fits to round-off (1e-9 against the vendor robot's RK4), the
# one-mass model of the two-mass vendor robot leaves 0.5.
FIT_TOL = 1e-3
MAX_MASSES = 2      # chains tried: one mass, then two (the n-state model has ifm_n = 2 * masses)
CARRY_MISSED = True  # carry the response the receiver misses inside each step (D; False: benchmarks' "before")


def response_matrices(m: float, k: float, c: float, tau: float):
    """(exp(A tau) of z = (x, v, x_c, v_c, a_c) for the model with a_c constant, the response (x, v) from rest to
    a held force of 1 over ``tau``)."""
    import numpy as np
    from scipy.linalg import expm

    A = np.array([[0, 1, 0, 0, 0], [-k / m, -c / m, k / m, c / m, 0], [0, 0, 0, 1, 0], [0, 0, 0, 0, 1],
                  [0, 0, 0, 0, 0.0]])
    return expm(A * tau), forced_response(m, k, c, tau)


def forced_response(m: float, k: float, c: float, tau: float):
    """The response (x, v) from rest to a held force of 1 over ``tau`` (what :func:`fit_plant` fits)."""
    import numpy as np
    from scipy.linalg import expm

    B = np.array([[0, 1, 0], [-k / m, -c / m, -1.0 / m], [0, 0, 0.0]])
    return (expm(B * tau) @ np.array([0, 0, 1.0]))[:2]


def fit_plant(taus, responses, force: float = F_PROBE) -> tuple[float, float, float]:
    """(m, k, c) from the responses (x, v) from rest to a held ``force`` over each of ``taus``."""
    import numpy as np
    from scipy.optimize import least_squares

    d = np.concatenate([np.asarray(r, dtype=float) for r in responses])
    # scale each residual by its own probe's size (positions and velocities differ by 1/omega)
    scale = np.array([max(abs(d[i]), 1e-300) for i in range(len(d))])

    def residual(q):
        m, k, c = np.exp(q)
        return (np.concatenate([force * forced_response(m, k, c, tau) for tau in taus]) - d) / scale

    # a first guess from the shortest probe: x ~ F tau^2 / (2 m); omega from the ratio of the two probes
    m0 = abs(force) * taus[0] ** 2 / (2.0 * abs(d[0])) if d[0] else 1.0
    q = least_squares(residual, np.log([m0, m0 * (1.0 / taus[-1]) ** 2, m0 / taus[-1]]), xtol=1e-15, ftol=1e-15,
                      gtol=1e-15).x
    return tuple(float(v) for v in np.exp(q))


def fit_command(matrices, state, ends) -> tuple[float, float, float]:
    """(x_c, v_c, a_c) at the step start from the zero-force ends (x, v) at each probe time (``matrices``: the
    exp(A tau) of :func:`response_matrices`), the state (x, v) at the start."""
    import numpy as np

    x0 = np.asarray(state, dtype=float)
    M = np.vstack([E[:2, 2:] for E in matrices])
    b = np.concatenate([np.asarray(e, dtype=float) - E[:2, :2] @ x0 for E, e in zip(matrices, ends)])
    return tuple(float(v) for v in np.linalg.lstsq(M, b, rcond=None)[0])


def chain_model(masses, springs, dampers):
    """(A, B, b) of a chain of N masses in z = (x_0, v_0, ..., x_{N-1}, v_{N-1}), z' = A z + B (x_c, v_c) + b F:
    mass 0 the flange (the force F acts on it, pushing back), spring-damper i between masses i and i + 1, the last
    (i = N - 1) between the last mass (the motor side) and the command x_c (the servo). N = 1 is eq 11; N = 2 is
    models/robot.py's T1-T3 with masses (m_f, m_m), springs (k_g, k_r), dampers (c_g, c_r)."""
    import numpy as np

    N = len(masses)
    A, B, b = np.zeros((2 * N, 2 * N)), np.zeros((2 * N, 2)), np.zeros(2 * N)
    for i in range(N):
        m, r = masses[i], 2 * i + 1
        A[2 * i, r] = 1.0
        for j, k, c in ((i - 1, springs[i - 1], dampers[i - 1]) if i > 0 else (None, 0.0, 0.0),
                        (i + 1, springs[i], dampers[i])):
            if j is None:
                continue
            A[r, 2 * i] -= k / m
            A[r, r] -= c / m
            if j < N:
                A[r, 2 * j] += k / m
                A[r, 2 * j + 1] += c / m
            else:
                B[r] = (k / m, c / m)
    b[1] = -1.0 / masses[0]
    return A, B, b


def chain_forced(params, dt: float, count: int):
    """The flange's (x, v) at dt, 2 dt, ..., count dt from rest under a held force of 1 for the chain ``params`` =
    (masses..., springs..., dampers...) (:func:`chain_model`): a (count, 2) array."""
    import numpy as np
    from scipy.linalg import expm

    N = len(params) // 3
    A, _, b = chain_model(params[:N], params[N:2 * N], params[2 * N:])
    n = 2 * N
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A, b
    E = expm(M * dt)
    z = np.zeros(n + 1)
    z[n] = 1.0
    out = np.empty((count, 2))
    for i in range(count):
        z = E @ z
        out[i] = z[:2]
    return out


def fit_error(model, data) -> float:
    """The largest residual of ``model`` against ``data`` ((count, 2) arrays of positions and velocities), each
    column relative to its largest absolute value in ``data``."""
    import numpy as np

    d = np.asarray(data, dtype=float)
    scale = np.maximum(np.abs(d).max(axis=0), 1e-300)
    return float((np.abs(np.asarray(model, dtype=float) - d) / scale).max())


def _log_residual(dt: float, data, force: float):
    """(d, count, residual): the samples as an array, their count, and the scaled misfit of the chain whose
    parameters are exp(q) (:func:`chain_forced` under the held ``force``), the fits' objective."""
    import numpy as np

    d = np.asarray(data, dtype=float)
    count = len(d)
    scale = np.maximum(np.abs(d).max(axis=0), 1e-300)

    def residual(q):
        with np.errstate(all="ignore"):
            r = ((force * chain_forced(np.exp(q), dt, count) - d) / scale).ravel()
        return r if np.all(np.isfinite(r)) else np.full(r.shape, 1e10)   # a start far off: no overflow

    return d, count, residual


def fit_chain(dt: float, data, force: float, one_mass: tuple[float, float, float]):
    """(params, residual) of the two-mass chain (:func:`chain_model`: masses (m_f, m_m), springs (k_g, k_r),
    dampers (c_g, c_r)) fitted to ``data`` (the flange's (x, v) at dt, 2 dt, ... from rest under the held
    ``force``): least squares in the logarithms of the parameters, from starts about the one-mass fit ``one_mass``
    (m, k, c: the total mass, the servo) over flange fractions, transmission frequencies and damping ratios, the
    servo also at the window's rate; the first start within FIT_TOL / 100 ends the search, else the best."""
    import numpy as np
    from scipy.optimize import least_squares

    d, count, residual = _log_residual(dt, data, force)

    m, k, c = one_mass
    nyquist = math.pi / dt
    T = dt * count
    # the servo from the one-mass fit, else at the sampled window's rate (m / T^2, m / T): the one-mass fit of a
    # two-mass robot can leave the servo at nothing (k = 1e-4 N/m at 6 and 10 ms), out of e^20 of the true one
    servos = [(k, c), (m / T ** 2, m / T)]
    best = None
    for zeta in (0.05, 0.3):
        for frac in (0.1, 0.3):
            for w in (0.1 * nyquist, 0.3 * nyquist, 0.7 * nyquist, 0.03 * nyquist):
                for kr, cr in servos:
                    mf, mm = frac * m, (1.0 - frac) * m
                    kg = w * w / (1.0 / mf + 1.0 / mm)
                    cg = 2.0 * zeta * math.sqrt(kg / (1.0 / mf + 1.0 / mm))
                    q0 = np.log([mf, mm, kg, kr, cg, cr])
                    r = least_squares(residual, q0, bounds=(q0 - 20.0, q0 + 20.0), xtol=1e-15, ftol=1e-15,
                                      gtol=1e-15, max_nfev=300)     # (each parameter within e^20 of its start)
                    e = float(np.abs(r.fun).max())
                    if best is None or e < best[1]:
                        best = (tuple(float(v) for v in np.exp(r.x)), e)
                    if e <= FIT_TOL * 1e-2:
                        return best
    return best


def fit_one_mass(dt: float, data, force: float, start: tuple[float, float, float]):
    """((m, k, c), residual) of one mass fitted to all of ``data`` (as :func:`fit_chain`), from ``start`` and
    from the flange's first sample (m = force dt / v_1, k and c at the sampled window's rate), the better."""
    import numpy as np
    from scipy.optimize import least_squares

    d, count, residual = _log_residual(dt, data, force)

    m0 = abs(force * dt / d[0, 1]) if d[0, 1] else 1.0
    T = dt * count
    best = None
    for q0 in (np.log(start), np.log([m0, m0 / T ** 2, m0 / T])):
        if not np.all(np.isfinite(q0)):
            continue
        r = least_squares(residual, q0, bounds=(q0 - 20.0, q0 + 20.0), xtol=1e-15, ftol=1e-15, gtol=1e-15,
                          max_nfev=300)
        e = float(np.abs(r.fun).max())
        if best is None or e < best[1]:
            best = (tuple(float(v) for v in np.exp(r.x)), e)
    return best


def n_state_names(n_max: int) -> list[str]:
    """The n-state model's inputs of a source with up to ``n_max`` states (fmus/README.md "The n-state
    contract"): ifm_n, ifm_A_i_j, ifm_B_i_j (j: 0 x_c, 1 v_c), ifm_b_i, ifm_z_i (0-based)."""
    return (["ifm_n"] + [f"ifm_A_{i}_{j}" for i in range(n_max) for j in range(n_max)] +
            [f"ifm_B_{i}_{j}" for i in range(n_max) for j in range(2)] + [f"ifm_b_{i}" for i in range(n_max)] +
            [f"ifm_z_{i}" for i in range(n_max)])


def n_state_capacity(variables) -> int:
    """How many states of the n-state model a source with ``variables`` takes (0: none): the largest n with every
    input of :func:`n_state_names` (n) an input."""
    def takes(name):
        return getattr(variables.get(name), "causality", None) == "input"

    n = 0
    while takes(f"ifm_z_{n}"):
        n += 1
    while n >= 2 and not all(takes(v) for v in n_state_names(n)):
        n -= 1
    return n if n >= 2 else 0


def command_matrices(A, B, tau: float):
    """exp(Aa tau) of the chain (A, B) augmented with the command: Aa on (z, x_c, v_c, a_c), a_c constant."""
    import numpy as np
    from scipy.linalg import expm

    n = len(A)
    Aa = np.zeros((n + 3, n + 3))
    Aa[:n, :n], Aa[:n, n:n + 2] = A, B
    Aa[n, n + 1] = Aa[n + 1, n + 2] = 1.0
    return expm(Aa * tau)


def not_decaying(A) -> str | None:
    """Why the missed response D would not stay bounded under z' = A z (an eigenvalue of A without a negative real
    part: exp(A h) has one on or outside the unit circle), or None."""
    import numpy as np

    growth = float(np.linalg.eigvals(np.asarray(A, dtype=float)).real.max())
    if growth < 0.0:
        return None
    return f"the identified model is not asymptotically stable (an eigenvalue with real part {growth:.3g} 1/s)"


def missed_propagators(A, b, h: float):
    """(exp(A h), the state's response from rest to a held force of 1 over ``h``) of z' = A z + b F: what the
    missed response D is carried with (:meth:`Identifier.after_step`)."""
    import numpy as np
    from scipy.linalg import expm

    n = len(A)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A, b
    E = expm(M * h)
    return E[:n, :n], E[:n, n].copy()


def fit_hidden_and_command(matrices, taus, state, ends):
    """(hidden states z_2.., (x_c, v_c, a_c), relative residual) at the step start from the zero-force flange
    ends (x, v) at each of ``taus`` (``matrices``: :func:`command_matrices` at each), the observed flange state
    ``state`` = (x, v) at the start. Velocity rows are weighted by tau (to a position); the residual is relative
    to the ends' distance from where the start state would coast."""
    import numpy as np

    x0 = np.asarray(state, dtype=float)
    rows, rhs, base = [], [], []
    for E, tau, e in zip(matrices, taus, ends):
        w = np.array([1.0, tau])
        rows.append(E[:2, 2:] * w[:, None])
        rhs.append((np.asarray(e, dtype=float) - E[:2, :2] @ x0) * w)
        base.append((np.asarray(e, dtype=float) - (x0[0] + x0[1] * tau, x0[1])) * w)
    M, y = np.vstack(rows), np.concatenate(rhs)
    u = np.linalg.lstsq(M, y, rcond=None)[0]
    size = max(float(np.abs(np.concatenate(base)).max()), 1e-300)
    res = float(np.abs(M @ u - y).max()) / size
    n = len(matrices[0]) - 3
    return [float(v) for v in u[:n - 2]], tuple(float(v) for v in u[n - 2:]), res


@dataclass(frozen=True)
class Maps:
    """The linear maps (a, b: a y + b) between the two sides: ``force`` from the source's force to the receiver's
    force input, ``position`` and ``velocity`` from the receiver's outputs to what the source gets. Identity by
    default (both sides in the same units)."""

    force: tuple[float, float] = (1.0, 0.0)
    position: tuple[float, float] = (1.0, 0.0)
    velocity: tuple[float, float] = (1.0, 0.0)

    def as_dict(self) -> dict:
        return {"force": list(self.force), "position": list(self.position), "velocity": list(self.velocity)}


class Identifier:
    """Probes slave ``robot`` (force input ``force``, outputs ``position``, ``velocity``) before slave ``source``
    steps, and sets ``source``'s :data:`IDENTIFIED` inputs (and, with a chain of more than one mass, its n-state
    inputs :func:`n_state_names`); ``maps`` (:class:`Maps`) are the connections' transforms between the two;
    ``where`` names the connection in a fallback (:attr:`fallbacks`: a fit outside FIT_TOL)."""

    def __init__(self, robot, source, force: str, position: str, velocity: str, record: dict | None = None,
                 maps: Maps | None = None, where: str = ""):
        self.robot, self.source = robot, source
        self.maps = maps or Maps()
        for side, (a, b) in vars(self.maps).items():
            if not (math.isfinite(a) and math.isfinite(b) and a != 0.0):
                raise ValueError(f"identify: the {side} map {a!r} y + {b!r} is not invertible")
        self.record = record if record is not None else {}   # gets the identified plant and the probe count
        self.where = where or f"identify {robot.name}"
        self.f_acc = robot.accessor([force])
        self.xv_acc = robot.accessor([position, velocity])
        self.in_acc = source.accessor(list(IDENTIFIED))
        self.n_max = n_state_capacity(source.variables)
        self.n_acc = source.accessor(n_state_names(self.n_max)) if self.n_max else None
        self.plant: tuple[float, float, float] | None = None
        self.chain: tuple | None = None     # (A, B, b) of the n-state model, None: the one-mass model
        self.fallbacks: list = []           # eecosim.engine.fallbacks.Fallback: a fit outside FIT_TOL
        self._mats: dict[float, list] = {}
        self.probes = 0
        # the forced response the receiver misses (module docstring, "What the receiver misses"): D at the start
        # of the next step, the start of the step under way, the propagators by step length
        self.missed = None
        self._t_step: float | None = None
        self._props: dict[int, tuple] = {}
        self._dz_acc = None
        import scipy.linalg  # noqa: F401  (loaded now, so that one_thread finds their BLAS libraries)
        import scipy.optimize  # noqa: F401

    def state(self) -> tuple[float, float]:
        """The receiver's position and velocity now, as the source gets them."""
        (ax, bx), (av, bv) = self.maps.position, self.maps.velocity
        x, v = self.robot.get(self.xv_acc)
        return ax * x + bx, av * v + bv

    def _probe(self, t: float, taus, F: float, chained: bool = False) -> list:
        """(x, v) of the receiver (as the source gets them) after each of ``taus`` [s] from ``t`` with the source's
        force ``F`` held, each from the saved state (``chained``: one run through the taus, in order, restored
        once at the end)."""
        r = self.robot
        a, b = self.maps.force
        held = r.get(self.f_acc)
        st = r.save_state()
        out = []
        try:
            r.set(self.f_acc, [a * F + b])
            pos = t
            for tau in taus:
                if chained:
                    self._step(pos, t + tau - pos)
                    pos = t + tau
                else:
                    r.set(self.f_acc, [a * F + b])
                    self._step(t, tau)
                out.append(self.state())
                if not chained:
                    r.restore_state(st)
                self.probes += 1
            if chained:
                r.restore_state(st)
        finally:
            r.free_state(st)
            r.set(self.f_acc, held)
        return out

    def _step(self, t: float, tau: float) -> None:
        r, pos, end = self.robot, t, t + tau
        for _ in range(MAX_EARLY):
            if not r.do_step(pos, end - pos):
                raise RuntimeError(f"the probe step of {r.name!r} from t = {t!r} s over {tau!r} s failed")
            early = getattr(r, "early", None)
            if early is None or not pos < early < end:
                return
            pos = early     # it returned early (FMI 3.0): on from there with the force still held
        raise RuntimeError(f"the probe step of {r.name!r} from t = {t!r} s returned early {MAX_EARLY} times")

    def _identify_plant(self, t: float, h: float, free) -> None:
        """The first step: the one-mass plant from the h/2 and h probes (``free``: their zero-force ends), the
        forced responses at PLANT_SAMPLES sub-steps, the fit quality, and the chain when one mass is not enough."""
        import numpy as np

        taus = (0.5 * h, h)
        forced = self._probe(t, taus, F_PROBE)
        self.plant = fit_plant(taus, [[a - b for a, b in zip(f, z)] for f, z in zip(forced, free)])
        dt = h / PLANT_SAMPLES
        sub = [dt * (i + 1) for i in range(PLANT_SAMPLES)]
        z0 = np.array(self._probe(t, sub, 0.0, chained=True))
        up = np.array(self._probe(t, sub, F_PROBE, chained=True)) - z0
        down = np.array(self._probe(t, sub, -F_PROBE, chained=True)) - z0
        linearity = fit_error(-down, up)
        e1 = fit_error(F_PROBE * chain_forced(self.plant, dt, PLANT_SAMPLES), up)
        fit = {"states": 2, "residual": e1, "residual_one_mass": e1, "tolerance": FIT_TOL, "linearity": linearity,
               "samples": PLANT_SAMPLES, "sample_step": dt}
        self.record["plant"] = dict(zip(("m", "k", "c"), self.plant))
        poor = None
        if e1 > FIT_TOL:     # the two probes' fit is not enough: one mass fitted to all the samples
            plant, e = fit_one_mass(dt, up, F_PROBE, self.plant)
            if e < e1:
                self.plant, e1 = plant, e
                fit["residual"] = fit["residual_one_mass"] = e1
                self.record["plant"] = dict(zip(("m", "k", "c"), self.plant))
        if e1 > FIT_TOL and MAX_MASSES >= 2:
            params, e2 = fit_chain(dt, up, F_PROBE, self.plant)
            fit["residual_two_masses"] = e2
            if e2 >= e1:     # two masses explain no more: the one-mass model, outside its tolerance
                poor = (f"the best linear model at the flange leaves a residual of {e1:.3g} of the probe responses "
                        f"with one mass, {e2:.3g} with two (tolerance {FIT_TOL:g})")
            elif self.n_max < 4:
                poor = (f"the one-mass model's residual is {e1:.3g} (tolerance {FIT_TOL:g}) and {self.source.name} "
                        f"does not take an n-state model of 4 states (its ifm_n ... ifm_z_* inputs; takes "
                        f"{self.n_max})")
            else:
                masses, springs, dampers = params[:2], params[2:4], params[4:]
                self.chain = chain_model(masses, springs, dampers)
                fit["states"], fit["residual"] = 4, e2
                self.record["plant"] = {"chain": "flange, motor", "masses": list(masses), "springs": list(springs),
                                        "dampers": list(dampers)}
                if e2 > FIT_TOL:
                    poor = (f"the best linear model at the flange (two masses) leaves a residual of {e2:.3g} of the "
                            f"probe responses (one mass: {e1:.3g}; tolerance {FIT_TOL:g})")
        if poor is None and linearity > FIT_TOL:
            poor = (f"the responses to +{F_PROBE:g} and -{F_PROBE:g} differ by {linearity:.3g} of their size (not "
                    f"linear at the flange; tolerance {FIT_TOL:g})")
        fit["poor"] = poor is not None
        self.record["fit"] = fit
        if poor is not None:
            from eecosim.engine.fallbacks import Fallback

            self.fallbacks.append(Fallback(
                self.where, f"an identified model of {self.robot.name} within the fit tolerance",
                f"the {fit['states']}-state model as fitted", poor + f" at t = {t!r} s"))

    def before_step(self, t: float, h: float) -> tuple:
        """Probe the robot at ``t`` [s] for a step of ``h`` [s] and set the source's model inputs; returns them.
        (One BLAS thread meanwhile: :mod:`eecosim.engine.blas`.)"""
        with one_thread():
            return self._before_step(t, h)

    def _before_step(self, t: float, h: float) -> tuple:
        taus = (0.5 * h, h)
        free = None
        self._t_step = t
        if self.plant is None:
            free = self._probe(t, taus, 0.0)
            self._identify_plant(t, h, free)
            if self.chain is None and self.n_max >= 2:   # one mass, as the 2-state model: the missed response
                self.chain = chain_model([self.plant[0]], [self.plant[1]], [self.plant[2]])  # is carried (D)
            self._setup_missed()
        if self.chain is not None:
            return self._before_step_n(t, h)
        free = free or self._probe(t, taus, 0.0)
        key = round(h * 1e9)     # ns: t + h - t differs from h in its last bits from step to step
        mats = self._mats.get(key)
        if mats is None:
            mats = [response_matrices(*self.plant, tau)[0] for tau in taus]
            if len(self._mats) < 64:
                self._mats[key] = mats
        xc, vc, ac = fit_command(mats, self.state(), free)
        values = (*self.plant, xc, vc, ac, -1.0, ac)
        if not all(math.isfinite(v) for v in values):
            raise RuntimeError(f"the identified interface model of {self.robot.name!r} is not finite: {values}")
        self.source.set(self.in_acc, list(values))     # (ifm_n stays at its start, 0: the one-mass model)
        self.record["probe_steps"] = self.probes
        return values

    def _setup_missed(self) -> None:
        """Carry the missed response (D) when the source takes the n-state model and reports its forced response
        (ifm_dz_0 .. ifm_dz_{n-1} outputs); ``fit`` ``carried`` says whether it is."""
        import numpy as np

        fit = self.record["fit"]
        fit["carried"] = False
        if not CARRY_MISSED:
            fit["carried_note"] = "identify.CARRY_MISSED is off (no D carried)"
            return
        if self.chain is None:
            fit["carried_note"] = f"{self.source.name} does not take the n-state model (no D carried)"
            return
        n = len(self.chain[0])
        names = [f"ifm_dz_{i}" for i in range(n)]
        lacking = [v for v in names if getattr(self.source.variables.get(v), "causality", None) != "output"]
        if lacking:
            fit["carried_note"] = f"{self.source.name} has no output {', '.join(lacking)} (no D carried)"
            return
        unstable = not_decaying(self.chain[0])
        if unstable:
            fit["carried_note"] = unstable + " (no D carried)"
            from eecosim.engine.fallbacks import Fallback

            self.fallbacks.append(Fallback(
                self.where, "the forced response the robot misses inside each step carried by the master",
                "the robot's state as it is", fit["carried_note"]))
            return
        self._dz_acc = self.source.accessor(names)
        self.missed = np.zeros(n)
        fit["carried"], fit["carried_max"] = True, [0.0] * n

    def _propagators(self, h: float) -> tuple:
        """(exp(A h), the response to a held force of 1 over h) of the n-state model, cached by ``h`` in ns."""
        key = round(h * 1e9)
        P = self._props.get(key)
        if P is None:
            P = missed_propagators(self.chain[0], self.chain[2], h)
            if len(self._props) < 64:
                self._props[key] = P
        return P

    def after_step(self, t_end: float, force: float) -> None:
        """The source has stepped from the start given to :meth:`before_step` to ``t_end`` [s] and the receiver
        gets ``force`` (the source's force as it is passed on, in the source's unit) over the same time: carry
        the missed response D over the step with the source's forced response (its ifm_dz_* outputs)."""
        if self.missed is None or self._t_step is None:
            return
        with one_thread():
            self._carry(t_end, force)

    def _carry(self, t_end: float, force: float) -> None:
        import numpy as np

        h = t_end - self._t_step
        self._t_step = None
        if not h > 0.0:
            return
        Phi, G = self._propagators(h)
        dz = np.array(self.source.get(self._dz_acc), dtype=float)
        D = Phi @ self.missed + dz - G * force
        if not np.all(np.isfinite(D)):
            raise RuntimeError(f"the missed response of {self.robot.name!r} is not finite at t = {t_end!r} s: "
                               f"{list(D)} (forced response {list(dz)}, force {force!r})")
        self.missed = D
        top = self.record["fit"]["carried_max"]
        self.record["fit"]["carried_max"] = [max(a, abs(float(d))) for a, d in zip(top, D)]

    def carried(self):
        """What :meth:`restore_carried` takes back after a rollback."""
        return None if self.missed is None else (self.missed.copy(), self._t_step)

    def restore_carried(self, saved) -> None:
        if saved is not None:
            self.missed, self._t_step = saved[0].copy(), saved[1]

    def _before_step_n(self, t: float, h: float) -> tuple:
        """:meth:`before_step` with the n-state model: hidden states and command fitted to the zero-force
        response at STEP_SAMPLES sub-steps; the source gets ifm_m = 0 and the n-state inputs."""
        A, B, b = self.chain
        n = len(A)
        taus = [h * (i + 1) / STEP_SAMPLES for i in range(STEP_SAMPLES)]
        free = self._probe(t, taus, 0.0, chained=True)
        key = round(h * 1e9)
        mats = self._mats.get(key)
        if mats is None:
            mats = [command_matrices(A, B, tau) for tau in taus]
            if len(self._mats) < 64:
                self._mats[key] = mats
        x0 = self.state()
        hidden, (xc, vc, ac), res = fit_hidden_and_command(mats, taus, x0, free)
        fit = self.record["fit"]
        fit["step_residual_max"] = max(fit.get("step_residual_max", 0.0), res)
        z = [*x0, *hidden]
        if self.missed is not None:     # the robot as it would be had it felt the force over each step
            z = [float(v + d) for v, d in zip(z, self.missed)]
        values = (0.0, 0.0, 0.0, xc, vc, ac, -1.0, ac)
        N = self.n_max
        linear = ([float(n)] + [float(A[i][j]) if i < n and j < n else 0.0 for i in range(N) for j in range(N)] +
                  [float(B[i][j]) if i < n else 0.0 for i in range(N) for j in range(2)] +
                  [float(b[i]) if i < n else 0.0 for i in range(N)] + [float(z[i]) if i < n else 0.0 for i in range(N)])
        if not all(math.isfinite(v) for v in (*values, *linear)):
            raise RuntimeError(f"the identified interface model of {self.robot.name!r} is not finite: {values}, "
                               f"z = {z}")
        self.source.set(self.in_acc, list(values))
        self.source.set(self.n_acc, linear)
        self.record["probe_steps"] = self.probes
        return values
