"""The compiled core of the robot: kinematics and rigid-body dynamics of one sample (numba).

One implementation serves the Python API (through the `*_many` loops over samples)
and sim_bus' plant kernel (which calls `mass_bias` every plant step). Every function
reads the robot from the flat parameter vector `Robot.params` (layout in robot.model).

Kinematics. Elbow i: E_i = r0 d_i + r1 (cos psi d_i - sin psi y), psi = theta_i + beta.
The lower arm L_i = p + r3 d_i - E_i has length r2: the constraint |L_i|^2 = r2^2.
Its time derivative L_i . (p' - E_i' theta_i') = 0 gives A p' = B theta' with A's rows
L_i and B = diag(b_i), b_i = L_i . E_i'; hence dp/dtheta = A^-1 B and dtheta/dp = B^-1 A.
Its second derivative, L_i . L_i'' + |L_i'|^2 = 0, gives the plate acceleration
A p'' = B theta'' + c with c_i = L_i . E_i'' theta_i'^2 - |L_i'|^2.

Dynamics (thesis 2.3, Newton-Euler per body, projected by virtual work). Every body
term is a "point" x(q) with a mass m: a real centre of mass (gravity acts on it) or,
for a body's rotation, a direction whose velocity is the angular velocity (a slender
body's rotational energy is 1/2 I |omega|^2 = 1/2 (I / r^2) |r'|^2 for its axis vector
r). Each point's acceleration is x'' = J q'' + a (J = dx/dq, a = J' q', the velocity
product); d'Alembert's principle gives the joint torques tau = sum m J^T (x'' - g),
i.e. M = sum m J^T J and bias = sum m J^T (a - g). This equals Lagrange's equations
for the same bodies (ideal joints, no friction), so the power tau . q' is the rate of
change of the bodies' kinetic plus potential energy (robot.energy checks it).
The bodies: the upper arms (rotation about their axes, gravity at their centre of
mass), the lower-arm pairs (one rigid body each: centre of mass at com_fraction
between elbow and plate, rotation through L_i), the plate with the payload (it only
translates), the telescopic middle axis (its top part swings about the top joint,
its bottom part rides on the plate, both along n = (p - top joint) / l_m; l_m varies)
and the rotational axis itself (a constant inertia: the cardan joints' non-homokinetic
coupling between plate motion and tool angle is neglected).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from robot.model import (ARM_ANGLES_RAD, BETA, GRAV, LA_C, LA_I, LA_M, MB_I, MB_L, MB_M, MT_I, MT_L, MT_M, PL_M,
                         R0, R1, R2, R3, ROT_I, TOP_Y, UA_GAMMA, UA_I, UA_LC, UA_M)

# d_i: the horizontal unit vector from the centre toward axis i (rotation about y).
DIRECTIONS = np.array([[math.cos(a), 0.0, -math.sin(a)] for a in ARM_ANGLES_RAD])

# ik status: 0 ok, else code + 10 * arm (arm 0..2)
IK_OK, IK_SIDEWAYS, IK_TOO_FAR, IK_TOO_NEAR = 0, 1, 2, 3
FK_OK, FK_NO_INTERSECTION = 0, 1


@njit(cache=True)
def dot3(a, b):
    """a . b of 3-vectors (no BLAS call: this runs in the plant's inner loop)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def matvec3(m, v):
    """m v for a 3x3 matrix m."""
    out = np.empty(3)
    matvec3_into(m, v, out)
    return out


@njit(cache=True)
def matvec3_into(m, v, out):
    """out = m v (into the caller's array, see `elbow`)."""
    for r in range(3):
        out[r] = m[r, 0] * v[0] + m[r, 1] * v[1] + m[r, 2] * v[2]


@njit(cache=True)
def elbow(par, i, th, e):
    """Fill e's rows: E_i, dE_i/dtheta_i, d2E_i/dtheta_i^2 (m, m/rad, m/rad^2) of arm i at joint angle th
    (into the caller's array: the dynamics run per sample, and small arrays cost more than the arithmetic)."""
    psi = th + par[BETA]
    c = math.cos(psi)
    s = math.sin(psi)
    r1 = par[R1]
    d = DIRECTIONS[i]
    e[0, 0] = (par[R0] + r1 * c) * d[0]
    e[0, 1] = -r1 * s
    e[0, 2] = (par[R0] + r1 * c) * d[2]
    e[1, 0] = -r1 * s * d[0]
    e[1, 1] = -r1 * c
    e[1, 2] = -r1 * s * d[2]
    e[2, 0] = -r1 * c * d[0]
    e[2, 1] = r1 * s
    e[2, 2] = -r1 * c * d[2]


@njit(cache=True)
def ik_point(par, p, theta):
    """Thesis Eq. 2.1-2.4 per arm, elbow out; fills theta[0:3] (rad) and returns the status.

    In arm i's plane (x along d_i, z across it) the plate's attachment lies l1 from the
    axis at phi1 below the horizontal; the lower arm projects to l2 = sqrt(r2^2 - z^2).
    The cosine theorem in the triangle axis-elbow-attachment gives the angle phi2 at
    the axis: cos phi2 = (r1^2 + l1^2 - l2^2) / (2 r1 l1) (the printed Eq. 2.3 is its
    negative, the other branch: DESIGN.md errata). The elbow-out branch turns the
    upper arm up from the attachment's direction: theta = phi1 - phi2 - beta.
    """
    r0, r1, r2, r3 = par[R0], par[R1], par[R2], par[R3]
    status = IK_OK
    for i in range(3):
        d = DIRECTIONS[i]
        x = p[0] * d[0] + p[2] * d[2] + r3 - r0
        z = -p[0] * d[2] + p[2] * d[0]
        y = p[1]
        if z * z >= r2 * r2:
            theta[i] = np.nan
            status = IK_SIDEWAYS + 10 * i if status == IK_OK else status
            continue
        l1 = math.sqrt(x * x + y * y)
        l2 = math.sqrt(r2 * r2 - z * z)
        cos_phi2 = (r1 * r1 + l1 * l1 - l2 * l2) / (2.0 * r1 * l1)
        if cos_phi2 > 1.0 or cos_phi2 < -1.0:
            theta[i] = np.nan
            if status == IK_OK:
                status = (IK_TOO_FAR if l1 > l2 else IK_TOO_NEAR) + 10 * i
            continue
        phi1 = math.atan2(-y, x)
        theta[i] = phi1 - math.acos(cos_phi2) - par[BETA]
    return status


@njit(cache=True)
def elbows_into(par, theta, elbows):
    """Fill elbows (3, 3, 3): every arm's rows of `elbow`."""
    for i in range(3):
        elbow(par, i, theta[i], elbows[i])


@njit(cache=True)
def fk_into(par, theta, p, work, elbows):
    """The plate position p (m) as the lower of the two intersections of the three spheres
    of radius r2 about the elbows moved in by r3; returns the status. work: scratch rows (6, 3: the
    three sphere centres, ex, ey, ez); fills elbows (`elbows_into`) on the way, for `constraint_into`
    at the same pose."""
    r2, r3 = par[R2], par[R3]
    c, ex, ey, ez = work[0:3], work[3], work[4], work[5]
    elbows_into(par, theta, elbows)
    for i in range(3):
        for k in range(3):
            c[i, k] = elbows[i, 0, k] - r3 * DIRECTIONS[i, k]
    for k in range(3):
        ex[k] = c[1, k] - c[0, k]
    dist = math.sqrt(dot3(ex, ex))
    for k in range(3):
        ex[k] = ex[k] / dist
        ey[k] = c[2, k] - c[0, k]        # t, the third centre from the first
    a = dot3(ex, ey)
    for k in range(3):
        ey[k] = ey[k] - a * ex[k]
    j = math.sqrt(dot3(ey, ey))
    for k in range(3):
        ey[k] = ey[k] / j
    ez[0] = ex[1] * ey[2] - ex[2] * ey[1]
    ez[1] = ex[2] * ey[0] - ex[0] * ey[2]
    ez[2] = ex[0] * ey[1] - ex[1] * ey[0]
    u = 0.5 * dist
    v = (a * a + j * j - 2.0 * a * u) / (2.0 * j)
    w2 = r2 * r2 - u * u - v * v
    if w2 < 0.0:
        p[:] = np.nan
        return FK_NO_INTERSECTION
    w = math.sqrt(w2)
    if ez[1] > 0.0:                      # the solution below the base: the one of lower y
        w = -w
    for k in range(3):
        p[k] = c[0, k] + u * ex[k] + v * ey[k] + w * ez[k]
    return FK_OK


@njit(cache=True)
def inverse3(a):
    """The inverse of a 3x3 matrix by cofactors (no LAPACK call in the plant's inner loop)."""
    inv = np.empty((3, 3))
    inverse3_into(a, inv)
    return inv


@njit(cache=True)
def inverse3_into(a, inv):
    """inv = a^-1 (into the caller's array, see `elbow`)."""
    inv[0, 0] = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    inv[0, 1] = a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]
    inv[0, 2] = a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]
    inv[1, 0] = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    inv[1, 1] = a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]
    inv[1, 2] = a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]
    inv[2, 0] = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    inv[2, 1] = a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]
    inv[2, 2] = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    det = a[0, 0] * inv[0, 0] + a[0, 1] * inv[1, 0] + a[0, 2] * inv[2, 0]
    for r in range(3):
        for c in range(3):
            inv[r, c] = inv[r, c] / det


@njit(cache=True)
def constraint(par, theta, p):
    """A (rows L_i, m), b (b_i = L_i . E_i', m^2/rad) and the elbows' rows (3, 3, 3) at a pose."""
    a = np.empty((3, 3))
    b = np.empty(3)
    elbows = np.empty((3, 3, 3))
    elbows_into(par, theta, elbows)
    constraint_into(par, p, a, b, elbows)
    return a, b, elbows


@njit(cache=True)
def constraint_into(par, p, a, b, elbows):
    """`constraint`'s A and b into the caller's arrays (see `elbow`), from the pose's elbows (`elbows_into`)."""
    for i in range(3):
        e = elbows[i]
        for k in range(3):
            a[i, k] = p[k] + par[R3] * DIRECTIONS[i, k] - e[0, k]
        b[i] = dot3(a[i], e[1])


@njit(cache=True)
def plate_jacobian(par, theta, p):
    """dp/dtheta = A^-1 B (3x3, m/rad)."""
    a, b, _ = constraint(par, theta, p)
    return inverse3(a) * b           # scales column j by b_j


@njit(cache=True)
def joint_jacobian(par, theta, p):
    """dtheta/dp = B^-1 A (3x3, rad/m)."""
    a, b, _ = constraint(par, theta, p)
    return a / b.reshape(3, 1)


@njit(cache=True)
def singularity(par, theta, p):
    """(inverse distance, its arm, forward distance), each in [0, 1].

    Inverse (an arm stretched or folded, dtheta/dp unbounded): |cos| of the angle
    between the lower arm and the elbow's path, |L_i . E_i'| / (r2 r1). Forward (the
    three lower arms coplanar, dp/dtheta unbounded): |det| of their unit vectors.
    """
    a, b, _ = constraint(par, theta, p)
    worst = 2.0
    arm = 0
    for i in range(3):
        s = abs(b[i]) / (par[R2] * par[R1])
        if s < worst:
            worst = s
            arm = i
    u = a / par[R2]
    det = (u[0, 0] * (u[1, 1] * u[2, 2] - u[1, 2] * u[2, 1]) - u[0, 1] * (u[1, 0] * u[2, 2] - u[1, 2] * u[2, 0])
           + u[0, 2] * (u[1, 0] * u[2, 1] - u[1, 1] * u[2, 0]))
    return worst, arm, abs(det)


@njit(cache=True)
def joint_rates(par, theta, p, v, acc):
    """theta' (rad/s) and theta'' (rad/s^2) of a plate velocity v (m/s) and acceleration acc (m/s^2)."""
    a, b, elbows = constraint(par, theta, p)
    thd = matvec3(a, v) / b
    thdd = np.empty(3)
    for i in range(3):
        ld = v - elbows[i, 1] * thd[i]
        thdd[i] = (dot3(a[i], acc) - dot3(a[i], elbows[i, 2]) * thd[i] * thd[i] + dot3(ld, ld)) / b[i]
    return thd, thdd


@njit(cache=True)
def _add_point(m_mat, bias, grav, mass, jac, acc, g, weighed, full):
    """Add a point of mass `mass` with x'' = jac q'' + acc: M += m J^T J, bias += m J^T (acc - g).

    full False: only M's diagonal and the gravity (`mass_bias_into`, at rest)."""
    for r in range(3):
        if full:
            bias[r] += mass * (jac[0, r] * acc[0] + jac[1, r] * acc[1] + jac[2, r] * acc[2])
        if weighed:                      # -g = (0, G, 0): J^T (-g) = G J[1]
            if full:
                bias[r] += mass * g * jac[1, r]
            grav[r] += mass * g * jac[1, r]
        for c in range(r, 3 if full else r + 1):
            term = mass * (jac[0, r] * jac[0, c] + jac[1, r] * jac[1, c] + jac[2, r] * jac[2, c])
            m_mat[r, c] += term
            if c != r:
                m_mat[c, r] += term


@njit(cache=True)
def mass_bias(par, q, qd, m_mat, bias, grav):
    """Fill M(q) (4x4, kg m^2), bias(q, q') (4, N m) and its gravity part (4, N m), arm side.

    tau = M q'' + bias; bias = Coriolis and centrifugal + gravity. q = (theta_1..3, phi).
    Returns the plate position's status (FK_OK or FK_NO_INTERSECTION: then all NaN).
    """
    return mass_bias_into(par, q, qd, m_mat, bias, grav, workspace(), True)


@njit(cache=True)
def workspace():
    """Scratch arrays of one `mass_bias_into` pass, allocated once for a loop over samples (small arrays cost
    more than the arithmetic, see `elbow`): 3-vectors (9, 3), 3x3 matrices (6, 3, 3), elbows (3, 3, 3) and
    `fk_into`'s rows (6, 3)."""
    return np.empty((9, 3)), np.empty((6, 3, 3)), np.empty((3, 3, 3)), np.empty((6, 3))


@njit(cache=True)
def mass_bias_into(par, q, qd, m_mat, bias, grav, work, full):
    """`mass_bias` with its scratch arrays given (`workspace`).

    full False, for a robot at rest (qd = 0): only M's diagonal (the rest of m_mat 0) and the
    gravity (bias: 0) are filled, the same floats as the full pass gives (every term left out is off the
    diagonal, or a velocity product that is 0 at rest).
    """
    vectors, matrices, elbows, fk_rows = work
    p, b, pd, c, ap, acc, n, nd, an = (vectors[0], vectors[1], vectors[2], vectors[3], vectors[4], vectors[5],
                                       vectors[6], vectors[7], vectors[8])
    a, a_inv, jp, jac, proj, jn = matrices[0], matrices[1], matrices[2], matrices[3], matrices[4], matrices[5]
    m_mat[:] = 0.0
    bias[:] = 0.0
    grav[:] = 0.0
    theta = q[:3]
    thd = qd[:3]
    if fk_into(par, theta, p, fk_rows, elbows) != FK_OK:
        m_mat[:] = np.nan
        bias[:] = np.nan
        grav[:] = np.nan
        return FK_NO_INTERSECTION
    g = par[GRAV]
    constraint_into(par, p, a, b, elbows)
    inverse3_into(a, a_inv)
    for r in range(3):
        for col in range(3):
            jp[r, col] = a_inv[r, col] * b[col]
    if full:
        matvec3_into(jp, thd, pd)
        for i in range(3):
            # |L_i'|^2 with L_i' = p' - E_i' theta_i', element by element (no temporaries: this runs per sample)
            ld2 = 0.0
            for r in range(3):
                ld = pd[r] - elbows[i, 1, r] * thd[i]
                ld2 += ld * ld
            c[i] = dot3(a[i], elbows[i, 2]) * thd[i] * thd[i] - ld2
        matvec3_into(a_inv, c, ap)
    else:
        pd[:] = 0.0      # the plate's velocity and velocity product at rest
        ap[:] = 0.0
    _add_point(m_mat, bias, grav, par[PL_M], jp, ap, g, True, full)
    frac = par[LA_C]
    rod_rotation = par[LA_I] / (par[R2] * par[R2])
    # jac, acc: one point's J and a, refilled per point
    for i in range(3):
        # the elbow's J has one column, E_i' in column i; its a = E_i'' theta_i'^2
        rate2 = thd[i] * thd[i]
        for r in range(3):
            for col in range(3):
                jac[r, col] = frac * jp[r, col] + (1.0 - frac) * (elbows[i, 1, r] if col == i else 0.0)
            acc[r] = frac * ap[r] + (1.0 - frac) * (elbows[i, 2, r] * rate2)
        _add_point(m_mat, bias, grav, par[LA_M], jac, acc, g, True, full)
        for r in range(3):
            for col in range(3):
                jac[r, col] = jp[r, col] - (elbows[i, 1, r] if col == i else 0.0)
            acc[r] = ap[r] - elbows[i, 2, r] * rate2
        _add_point(m_mat, bias, grav, rod_rotation, jac, acc, g, False, full)
        m_mat[i, i] += par[UA_I]
        arm_lift = -par[UA_M] * g * par[UA_LC] * math.cos(theta[i] + par[UA_GAMMA])   # dV/dtheta_i
        if full:
            bias[i] += arm_lift
        grav[i] += arm_lift
    # telescopic middle axis along n = (p - U) / l_m
    n[0], n[1], n[2] = p[0], p[1] - par[TOP_Y], p[2]
    length = math.sqrt(dot3(n, n))
    for r in range(3):
        n[r] = n[r] / length
    for r in range(3):
        for col in range(3):
            proj[r, col] = ((1.0 if r == col else 0.0) - n[r] * n[col]) / length
    for col in range(3):
        for r in range(3):
            jn[r, col] = proj[r, 0] * jp[0, col] + proj[r, 1] * jp[1, col] + proj[r, 2] * jp[2, col]
    ld = dot3(n, pd)
    for r in range(3):
        nd[r] = (pd[r] - ld * n[r]) / length
    nd_pd = dot3(nd, pd)
    matvec3_into(proj, ap, an)
    for r in range(3):
        an[r] = an[r] - (nd_pd * n[r] + 2.0 * ld * nd[r]) / length
    for r in range(3):
        for col in range(3):
            jac[r, col] = par[MT_L] * jn[r, col]
        acc[r] = par[MT_L] * an[r]
    _add_point(m_mat, bias, grav, par[MT_M], jac, acc, g, True, full)
    for r in range(3):
        for col in range(3):
            jac[r, col] = jp[r, col] - par[MB_L] * jn[r, col]
        acc[r] = ap[r] - par[MB_L] * an[r]
    _add_point(m_mat, bias, grav, par[MB_M], jac, acc, g, True, full)
    _add_point(m_mat, bias, grav, par[MT_I] + par[MB_I], jn, an, g, False, full)
    m_mat[3, 3] = par[ROT_I]
    return FK_OK


# ---------------------------------------------------------------- loops over samples
@njit(cache=True)
def ik_many(par, points):
    theta = np.empty((points.shape[0], 3))
    status = np.empty(points.shape[0], dtype=np.int64)
    for k in range(points.shape[0]):
        status[k] = ik_point(par, points[k], theta[k])
    return theta, status


@njit(cache=True)
def fk_many(par, theta):
    points = np.empty((theta.shape[0], 3))
    status = np.empty(theta.shape[0], dtype=np.int64)
    work, elbows = np.empty((6, 3)), np.empty((3, 3, 3))     # `fk_into`'s scratch, once for every sample
    for k in range(theta.shape[0]):
        status[k] = fk_into(par, theta[k], points[k], work, elbows)
    return points, status


@njit(cache=True)
def jacobians_many(par, theta, points, joint_side):
    out = np.empty((theta.shape[0], 3, 3))
    for k in range(theta.shape[0]):
        out[k] = joint_jacobian(par, theta[k], points[k]) if joint_side else plate_jacobian(par, theta[k], points[k])
    return out


@njit(cache=True)
def singularity_many(par, theta, points):
    out = np.empty((theta.shape[0], 3))
    for k in range(theta.shape[0]):
        inv, arm, fwd = singularity(par, theta[k], points[k])
        out[k, 0], out[k, 1], out[k, 2] = inv, arm, fwd
    return out


@njit(cache=True)
def joint_rates_many(par, theta, points, v, acc):
    thd = np.empty((theta.shape[0], 3))
    thdd = np.empty((theta.shape[0], 3))
    for k in range(theta.shape[0]):
        thd[k], thdd[k] = joint_rates(par, theta[k], points[k], v[k], acc[k])
    return thd, thdd


@njit(cache=True)
def mass_bias_many(par, q, qd):
    n = q.shape[0]
    m_mat = np.empty((n, 4, 4))
    bias = np.empty((n, 4))
    grav = np.empty((n, 4))
    work = workspace()
    for k in range(n):
        mass_bias_into(par, q[k], qd[k], m_mat[k], bias[k], grav[k], work, True)
    return m_mat, bias, grav


@njit(cache=True)
def inertia_gravity_many(par, q):
    """(diag M(q), gravity(q)) (n, 4) at joints q (n, 4) at rest: each axis' own inertia (kg m^2) and the
    torque (N m) that holds the robot still, arm side; one pass of `mass_bias_into` at rest per sample."""
    n = q.shape[0]
    inertia = np.empty((n, 4))
    grav = np.empty((n, 4))
    m_mat = np.empty((4, 4))
    bias = np.empty(4)
    at_rest = np.zeros(4)
    work = workspace()
    for k in range(n):
        mass_bias_into(par, q[k], at_rest, m_mat, bias, grav[k], work, False)
        for i in range(4):
            inertia[k, i] = m_mat[i, i]
    return inertia, grav
