"""The n joints of a robot arm linearised at the contact pose, under a joint impedance controller that tracks the
paper's motion law along the approach direction u (the physics of the RobotArm FMU).

:mod:`eecosim.models.arm` reads an arm from its URDF (pinocchio) and reduces it to one mass along u. This module
keeps its n joints. At the contact pose q0 (arm joints only, n <= :data:`ARM_N_MAX`):

* M        the joint-space inertia M(q0) (n x n, symmetric positive definite) [kg m^2 for revolute joints]
* K, D     the joint controller's stiffness and damping, diagonal (joint impedance tau = K (q_d - q) +
           D (q_d' - q'), gravity compensated) [N m/rad, N m s/rad]
* J_u      the TCP's speed along u per joint speed, u^T J(q0) (1 x n) [m/rad]
* s        the joint motion per metre of TCP travel along u (n) [rad/m]: the controller's Cartesian approach
           mapped to the joints, q_d(t) = q0 + s x_c(t); J_u s = 1 (the TCP follows x_c along u). The project
           writes s = J6^+ (u, 0): the minimum-norm joint motion moving the TCP along u at fixed orientation
           (the 6 x n frame Jacobian's pseudo-inverse), what a Cartesian straight-line approach asks of the joints.
* m_t      a tool carried rigidly at the TCP [kg], a point mass moving with the TCP along u:
           M -> M + m_t J_u^T J_u                                                                        (R0)
           (Sherman-Morrison: the effective mass along u is then m_u + m_t exactly, ISO/TS 15066's m_R).

With dq = q - q0 the joints' deviation from the contact pose and F = F_robot the end-effector's force on the
flange along u (positive pushing the robot back; the joints feel tau = -J_u^T F):

    M dq'' = K (s x_c - dq) + D (s v_c - dq') - J_u^T F                                               (R1)
    x_r = J_u dq,   v_r = J_u dq',   a_r = J_u dq''                                                   (R2)

n = 1, M = m_r, K = k_r, D = c_r, J_u = s = 1 is eq 11 (Table 3's robot). Along u the arm is seen as

    m_u = 1 / (J_u M^-1 J_u^T),   k_u = 1 / (sum_i J_u,i^2 / K_i),   c_u = 1 / (sum_i J_u,i^2 / D_i)  (R3)

(:mod:`eecosim.models.arm` (A1), (A4); c_u = 0 when a joint moving the TCP along u has no damping).

Exact propagation. Between the motion law's breakpoints the commanded acceleration acc is constant and F is held,
so the tracking error e = dq - s x_c obeys M e'' + D e' + K e = -(J_u^T F + M s acc), a linear oscillator about
the constant

    e* = -K^-1 (J_u^T F + M s acc)                                                                     (R4)

and y = (e - e*, e' / W) obeys y' = A y with the 2n x 2n matrix

    A = [[0, W I], [-M^-1 K / W, -M^-1 D]],   W = sqrt(max_i (M^-1)_ii K_i)                           (R5)

(the velocities in units of W, the fastest joint's own frequency, so that A is balanced), propagated by
exp(A span) (:func:`eecosim.fmus.stepping.expm`):

    dq(b) = s x_c(b) + e* + y_pos(b),   dq'(b) = s v_c(b) + W y_vel(b)                                (R6)

The interface model (the n-state contract of :mod:`eecosim.fmus.interface_model`). Being linear, the arm is its own
exact interface model, written in coordinates whose first position is the TCP along u: with r the pivot joint (the
largest |J_u,r|, the first of equals) and the others j_1 < ... < j_{n-1},

    p = T dq,   p_0 = J_u dq = x_r,   p_k = J_u,r dq_{j_k}  (k >= 1)                                    (R7)
    dq_{j_k} = p_k / J_u,r,   dq_r = (p_0 - sum_k J_u,j_k dq_{j_k}) / J_u,r                            (T^-1)

(every p_k a length [m], p_k' a speed [m/s]; T is J_u,r times the identity with row r replaced by J_u / J_u,r,
entries of at most 1, so it is well conditioned), and (R1) becomes, with G tau = T M^-1 tau,

    p'' = -G K T^-1 p - G D T^-1 p' + G K s x_c + G D s v_c - G J_u^T F                               (R8)

The 2n states z = (p_0, p_0', p_1, p_1', ..., p_{n-1}, p_{n-1}') (pairs of a position and its speed, z_0 = x_r,
z_1 = v_r, as the contract has them) obey z' = A z + B (x_c, v_c) + b F with

    A[2k][2k+1] = 1,  A[2k+1][2j] = -(G K T^-1 e_j)_k,  A[2k+1][2j+1] = -(G D T^-1 e_j)_k,
    B[2k+1] = ((G K s)_k, (G D s)_k),  b[2k+1] = -(G J_u^T)_k   (b_1 = -1 / m_u),  the other entries 0   (R9)

The robot adds the end-effector's forced response dz to its joints through T^-1: dq += T^-1 (dz_0, dz_2, ...),
dq' += T^-1 (dz_1, dz_3, ...).

Every function here is plain ``math`` on flat row-major lists, loops in a fixed order, so the C port
(``fmus/native/src/physics/eecosim_arm.c``, the same names) gives the same bits; the stepper around them is
:class:`eecosim.fmus.arm_stepping.ArmStepper`. Bad parameters are refused by :func:`arm_check` with a message
naming the FMU variable (``M_1_0``, ``K_3``, ``J_u_*``, ``s_*``).
"""

from __future__ import annotations

import math

ARM_N_MAX = 7          # joints (the Panda, xArm7 have 7)
ARM_S_TOL = 1e-9       # |J_u s - 1| allowed: s must move the TCP 1 m along u per metre
DBL_MIN = 2.0 ** -1022   # the smallest normal double (C's DBL_MIN): a divisor is refused below it


def arm_cholesky(n: int, M: list) -> tuple[list, int]:
    """(L, k): the lower Cholesky factor of the n x n matrix ``M`` (flat, row-major; M = L L^T) and k = -1, or the
    first joint k whose pivot is not > 0 (M not positive definite; L then partial)."""
    L = [0.0] * (n * n)
    for j in range(n):
        d = M[j * n + j]
        for k in range(j):
            d -= L[j * n + k] * L[j * n + k]
        if not d > 0.0:
            return L, j
        ljj = math.sqrt(d)
        L[j * n + j] = ljj
        for i in range(j + 1, n):
            a = M[i * n + j]
            for k in range(j):
                a -= L[i * n + k] * L[j * n + k]
            L[i * n + j] = a / ljj
    return L, -1


def arm_solve(n: int, L: list, b: list) -> list:
    """x with L L^T x = b (forward, then back substitution)."""
    y = [0.0] * n
    for i in range(n):
        a = b[i]
        for k in range(i):
            a -= L[i * n + k] * y[k]
        y[i] = a / L[i * n + i]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        a = y[i]
        for k in range(i + 1, n):
            a -= L[k * n + i] * x[k]
        x[i] = a / L[i * n + i]
    return x


def arm_inverse(n: int, L: list) -> list:
    """M^-1 (flat, row-major) from M's Cholesky factor ``L``, column by column."""
    inv = [0.0] * (n * n)
    for j in range(n):
        col = arm_solve(n, L, [1.0 if i == j else 0.0 for i in range(n)])
        for i in range(n):
            inv[i * n + j] = col[i]
    return inv


def arm_tool_inertia(n: int, M: list, Ju: list, m_t: float) -> list:
    """(R0) M + m_t J_u^T J_u: the tool as a point mass moving with the TCP along u."""
    return [M[i * n + j] + m_t * Ju[i] * Ju[j] for i in range(n) for j in range(n)]


def arm_effective_mass(n: int, Minv: list, Ju: list) -> float:
    """(R3) m_u = 1 / (J_u M^-1 J_u^T) [kg]."""
    g = 0.0
    for i in range(n):
        r = 0.0
        for j in range(n):
            r += Minv[i * n + j] * Ju[j]
        g += Ju[i] * r
    return 1.0 / g


def arm_along(n: int, gains: list, Ju: list) -> float:
    """(R3) 1 / (sum_i J_u,i^2 / g_i): diagonal joint gains seen along u (k_u of K, c_u of D); 0 when a joint
    that moves the TCP along u (J_u,i != 0) has a zero gain (the path along u is free)."""
    acc = 0.0
    for i in range(n):
        if Ju[i] != 0.0:
            if gains[i] == 0.0:
                return 0.0
            acc += Ju[i] * Ju[i] / gains[i]
    return 1.0 / acc


def arm_frequency_scale(n: int, Minv: list, K: list) -> float:
    """(R5) W = sqrt(max_i (M^-1)_ii K_i) [rad/s], the velocity unit of the balanced state matrix."""
    w2 = 0.0
    for i in range(n):
        x = Minv[i * n + i] * K[i]
        if x > w2:
            w2 = x
    return math.sqrt(w2)


def arm_state_matrix(n: int, Minv: list, K: list, D: list, W: float) -> list:
    """(R5) A (2n x 2n, flat, row-major) of y = (e - e*, e' / W): [[0, W I], [-M^-1 K / W, -M^-1 D]]."""
    m = 2 * n
    A = [0.0] * (m * m)
    for i in range(n):
        A[i * m + n + i] = W
        for j in range(n):
            A[(n + i) * m + j] = -(Minv[i * n + j] * K[j]) / W
            A[(n + i) * m + n + j] = -(Minv[i * n + j] * D[j])
    return A


def arm_equilibrium(n: int, K: list, Ju: list, Ms: list, F: float, acc: float) -> list:
    """(R4) e* = -K^-1 (J_u^T F + M s acc) [rad] (``Ms`` = M s)."""
    return [-(Ju[i] * F + Ms[i] * acc) / K[i] for i in range(n)]


def arm_propagate(n: int, P: list, s: list, e_star: list, W: float, x_c0: float, v_c0: float, x_c1: float,
                  v_c1: float, dq: list, dqd: list) -> tuple[list, list]:
    """(R6) dq, dq' at the end of a piece whose transition matrix is ``P`` = exp(A span) (flat, 2n x 2n), from
    dq, dq' at its start; the command (x_c0, v_c0) at the start and (x_c1, v_c1) at the end."""
    m = 2 * n
    y = [dq[i] - s[i] * x_c0 - e_star[i] for i in range(n)] + [(dqd[i] - s[i] * v_c0) / W for i in range(n)]
    q_out, qd_out = [0.0] * n, [0.0] * n
    for i in range(n):
        a = P[i * m] * y[0]
        b = P[(n + i) * m] * y[0]
        for k in range(1, m):
            a += P[i * m + k] * y[k]
            b += P[(n + i) * m + k] * y[k]
        q_out[i] = s[i] * x_c1 + e_star[i] + a
        qd_out[i] = s[i] * v_c1 + W * b
    return q_out, qd_out


def arm_dot(n: int, a: list, b: list) -> float:
    """sum_i a_i b_i, accumulated from i = 0 up ((R2): x_r = J_u dq, v_r = J_u dq')."""
    acc = 0.0
    for i in range(n):
        acc += a[i] * b[i]
    return acc


def arm_acceleration(n: int, Minv: list, K: list, D: list, Ju: list, s: list, dq: list, dqd: list, x_c: float,
                     v_c: float, F: float) -> float:
    """(R1), (R2) a_r = J_u M^-1 (K (s x_c - dq) + D (s v_c - dq') - J_u^T F) [m/s^2]."""
    tau = [K[i] * (s[i] * x_c - dq[i]) + D[i] * (s[i] * v_c - dqd[i]) - Ju[i] * F for i in range(n)]
    a = 0.0
    for i in range(n):
        r = 0.0
        for j in range(n):
            r += Minv[i * n + j] * tau[j]
        a += Ju[i] * r
    return a


def arm_check(n: float, M: list, K: list, D: list, Ju: list, s: list, m_t: float) -> str | None:
    """The RobotArm FMU's parameters (``M`` flat with row length :data:`ARM_N_MAX`, the others of that length;
    entries beyond n are ignored): None, or the message naming the first bad variable. Refused: n not a whole
    number in 1..ARM_N_MAX, an M that is not symmetric or (with the tool, (R0)) not positive definite, a
    stiffness K_i <= 0 (every joint must be held: K^-1 in (R4)), a damping D_i < 0, a tool mass < 0, J_u = 0 (the
    TCP cannot move along u: a singular direction) or so small that the largest J_u_i or J_u M^-1 J_u^T is
    subnormal (they divide: (R3), (R7)), J_u s != 1 (s does not move the TCP along u)."""
    N = ARM_N_MAX
    if not (n == int(n) and 1 <= n <= N):
        return f"Variable n: expected the number of joints, a whole number from 1 to {N}, but was {n!r}"
    n = int(n)
    for i in range(n):
        for j in range(i + 1, n):
            if M[i * N + j] != M[j * N + i]:
                return (f"Variables M_{i}_{j}, M_{j}_{i}: expected a symmetric joint-space inertia but M_{i}_{j} = "
                        f"{M[i * N + j]!r} and M_{j}_{i} = {M[j * N + i]!r}")
    for i in range(n):
        if not K[i] > 0.0:
            return (f"Variable K_{i}: expected a joint stiffness > 0 N.m/rad (the joint controller holds every "
                    f"joint) but was {K[i]!r}")
    for i in range(n):
        if not D[i] >= 0.0:
            return f"Variable D_{i}: expected a joint damping >= 0 N.m.s/rad but was {D[i]!r}"
    if not m_t >= 0.0:
        return f"Variable m_t: expected a tool mass >= 0 kg but was {m_t!r}"
    moving = 0
    for i in range(n):
        if Ju[i] != 0.0:
            moving = 1
    if not moving:
        return ("Variables J_u_*: expected the TCP to move along u with some joint but J_u = 0 (a singular "
                "direction: the mount, not the arm, takes the impact)")
    Mn = [M[i * N + j] for i in range(n) for j in range(n)]
    L, k = arm_cholesky(n, arm_tool_inertia(n, Mn, Ju, m_t))
    if k >= 0:
        return (f"Variables M_*: expected a positive definite joint-space inertia but its pivot at joint {k} is not "
                f"> 0 (zero or missing inertia, or M_{k}_{k} = {M[k * N + k]!r} too small)")
    r = arm_pivot(n, Ju)                       # the divisors of m_u (R3) and of T^-1 (R7)
    g = arm_dot(n, Ju, arm_solve(n, L, Ju))
    if not (abs(Ju[r]) >= DBL_MIN and DBL_MIN <= g < math.inf):
        return (f"Variable J_u_{r}: expected the TCP to move along u (its largest J_u_i and J_u M^-1 J_u^T = 1 / m_u "
                f"normal numbers > 0) but J_u_{r} = {Ju[r]!r} and J_u M^-1 J_u^T = {g!r} (a nearly singular "
                "direction)")
    js = arm_dot(n, Ju, s)
    if not abs(js - 1.0) <= ARM_S_TOL:
        return (f"Variables s_*, J_u_*: expected a joint motion s that moves the TCP 1 m along u per metre (J_u s = "
                f"1 within {ARM_S_TOL!r}) but J_u s = {js!r}")
    return None


# ---------------------------------------------------------------------------------- the interface model (R7)-(R9)
def arm_pivot(n: int, Ju: list) -> int:
    """(R7) r: the joint with the largest |J_u,r| (the first of equals)."""
    r = 0
    for i in range(1, n):
        if abs(Ju[i]) > abs(Ju[r]):
            r = i
    return r


def arm_to_flange(n: int, Ju: list, r: int, dq: list) -> list:
    """(R7) p = T dq [m]: p_0 = J_u dq, then J_u,r dq_j for the joints j != r in order."""
    p = [arm_dot(n, Ju, dq)]
    for j in range(n):
        if j != r:
            p.append(Ju[r] * dq[j])
    return p


def arm_from_flange(n: int, Ju: list, r: int, p: list) -> list:
    """(R7) dq = T^-1 p [rad]."""
    dq = [0.0] * n
    acc = p[0]
    k = 1
    for j in range(n):
        if j != r:
            dq[j] = p[k] / Ju[r]
            acc -= Ju[j] * dq[j]
            k += 1
    dq[r] = acc / Ju[r]
    return dq


def arm_flange_rate(n: int, Minv: list, Ju: list, r: int, tau: list) -> list:
    """(R8) G tau = T M^-1 tau: the acceleration of p under the joint torques ``tau``."""
    a = [0.0] * n
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += Minv[i * n + j] * tau[j]
        a[i] = acc
    return arm_to_flange(n, Ju, r, a)


def arm_interface_model(n: int, Minv: list, K: list, D: list, Ju: list, s: list, r: int) -> tuple[list, list, list]:
    """(R9) (A, B, b) of the 2n states z = (p_0, p_0', ..., p_{n-1}, p_{n-1}'): A flat 2n x 2n, B flat 2n x 2 (column
    0: x_c, 1: v_c), b 2n (per N of F_robot), row-major."""
    m = 2 * n
    A = [0.0] * (m * m)
    B = [0.0] * (m * 2)
    b = [0.0] * m
    for k in range(n):
        A[2 * k * m + 2 * k + 1] = 1.0
    for j in range(n):
        e = [0.0] * n
        e[j] = 1.0
        u = arm_from_flange(n, Ju, r, e)           # column j of T^-1
        gk = arm_flange_rate(n, Minv, Ju, r, [K[i] * u[i] for i in range(n)])
        gd = arm_flange_rate(n, Minv, Ju, r, [D[i] * u[i] for i in range(n)])
        for k in range(n):
            A[(2 * k + 1) * m + 2 * j] = -gk[k]
            A[(2 * k + 1) * m + 2 * j + 1] = -gd[k]
    gk = arm_flange_rate(n, Minv, Ju, r, [K[i] * s[i] for i in range(n)])
    gd = arm_flange_rate(n, Minv, Ju, r, [D[i] * s[i] for i in range(n)])
    gf = arm_flange_rate(n, Minv, Ju, r, Ju)
    for k in range(n):
        B[(2 * k + 1) * 2] = gk[k]
        B[(2 * k + 1) * 2 + 1] = gd[k]
        b[2 * k + 1] = -gf[k]
    return A, B, b
