"""The named parts the compiled simulation is made of, and the state layout.

A part is a named tuple of SI arrays and scalars, built once per case in Python
(pipeline.sim.build) and read by the kernels: the plant is (inertia, gravity,
structure, aero, mounts, wind, fault), the controller (model, reference, law,
allocator, observer, limits). What a kernel writes lives in a scratch tuple made
per run (``*_scratch``), so parts can be shared between the cases of a batch and
its threads. Sizes come from the data: ``nq = structure.K.shape[0]`` modal
coordinates, ``n_prop = mounts.r.shape[0]`` propellers; ``N_RIGID`` names the six
rigid-body degrees of freedom, so no literal stands for two things.

State of the plant x (MODEL.md §2): position p (3, inertial, m) at ``POS``, unit
quaternion [w x y z] at ``QUAT``, body velocity v (3, m/s) at ``VEL``, body rates
omega (3, rad/s) at ``RATE``, then q (nq) at ``MODES`` and q_dot (nq) after them
(:func:`mode_rates`). ``nu = [v, omega, q_dot]`` (6 + nq) is the generalised velocity.
Thrust is a vector T_xz (2 n_prop): the n_prop x components, then the n_prop z
components (MODEL.md §4), or per propeller [T_x, T_z] rows (n_prop, 2).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from ..options import Allocation, Feedforward, LawKind, ObserverKind, ThrustModel
from ..vehicle import N_RIGID
from .jit import wrapper

POS, QUAT, VEL, RATE, MODES = 0, 3, 7, 10, 13
"""Offsets into the plant state x."""
N_KINEMATIC = 13
"""Entries of x before the modal coordinates: p (3), quaternion (4), v (3), omega (3)."""


def n_state(nq: int) -> int:
    """Length of the plant state: 13 + 2 nq."""
    return N_KINEMATIC + 2 * nq


def mode_rates(nq: int) -> int:
    """Offset of q_dot in x."""
    return MODES + nq


# kernel integers, from the option enums (pipeline.options): one numbering
PAPER_THRUST, FULL_THRUST = ThrustModel.PAPER.code, ThrustModel.FULL.code
PINV, PRIORITIZED, CONSTRAINED = (Allocation.PINV.code, Allocation.PRIORITIZED.code,
                                  Allocation.CONSTRAINED.code)
OPEN_LOOP, COMPUTED_TORQUE, LQR = (LawKind.OPEN_LOOP.code, LawKind.COMPUTED_TORQUE.code,
                                   LawKind.LQR.code)
NO_OBSERVER, PAPER_OBSERVER, ESO = (ObserverKind.NONE.code, ObserverKind.PAPER.code,
                                    ObserverKind.ESO.code)

# the terms of MODEL.md §3 the generalised force sums (pipeline.sim.forces), as bits
INERTIAL = 1
"""F_I: rigid-body and rigid-elastic Coriolis and centripetal terms (Kirchhoff)."""
GRAVITY_LOADS = 2
"""F_G + F_B: the net weight-minus-buoyancy force and the modal loads Q_G + Q_B."""
GRAVITY_MOMENTS = 4
"""F_G + F_B: the restoring (pendulum) moments of weight and buoyancy."""
STRUCTURAL = 8
"""F_S: -K q - C q_dot."""
AERODYNAMIC = 16
"""F_A: the tabulated coefficients at the air-relative velocity, Q_A at the centre of pressure."""
THRUST = 32
"""F_T: the applied thrust through the thrust model."""
FAULT = 64
"""An injected generalised force F_fault cos(w t) (observer studies)."""
MODELLED = INERTIAL | GRAVITY_LOADS | GRAVITY_MOMENTS | STRUCTURAL | AERODYNAMIC
"""Every term but the thrust and the injected fault: the observer's and the ``paper``
feedforward's model, the first stage the loop hands to RK4."""
TRUTH = MODELLED | THRUST | FAULT
"""The plant's right-hand side."""
FEEDFORWARD_TERMS = {Feedforward.PAPER: MODELLED,
                     Feedforward.KEEP_RESTORING: INERTIAL | GRAVITY_LOADS | AERODYNAMIC}
"""F_com of each feedforward policy (MODEL.md §4): ``keep_restoring`` leaves out F_S and
the pendulum moments, so the channels without gain keep their natural restoring."""

# --- the plant --------------------------------------------------------------------

Inertia = namedtuple("Inertia", ["M", "Minv", "m", "rG", "I0", "Mre", "Ma_cor"])
"""M_sys (MODEL.md §3): M (n, n) = [[M_RB + M_A, M_re], [M_re^T, M_ee]] and its inverse,
n = 6 + nq; mass m (kg), centre of gravity rG (3, m), rigid inertia I0 (3, 3) about the
body origin; M_re (6, nq); Ma_cor (6, 6): the added mass whose Coriolis terms are
included (zero by default: the FSI tables hold the Munk moment; MODEL.md §3)."""

Gravity = namedtuple("Gravity", ["W", "B", "g", "grav_f", "buoy_f"])
"""Weight W and buoyancy B (N), gravity g (m/s^2); grav_f (3, nq): mass-weighted shape
sum (kg^1/2), Q_G = g e_b . grav_f; buoy_f (3, nq): volume-weighted mean axis shape
(kg^-1/2), Q_B = -B e_b . buoy_f (e_b: inertial down in body axes)."""

Structure = namedtuple("Structure", ["K", "C"])
"""Generalised stiffness K and damping C (nq, nq): F_S = -K q - C q_dot."""

Aero = namedtuple("Aero", ["on", "rho", "S", "l", "V", "alpha", "beta", "table", "st_x",
                           "phi_st"])
"""on (0/1); density rho (kg/m^3), reference area S (m^2) and length l (m); the tabulated
coefficients over the axes V (m/s), alpha, beta (rad): table (nV, na, nb, 6); the hull
stations st_x (ns, m) and the axis shapes there phi_st (ns, 3, nq) for Q_A."""

Mounts = namedtuple("Mounts", ["r", "phi", "slope", "model"])
"""The propeller mounts: positions r (n_prop, 3, m, body), shapes phi (n_prop, 3, nq,
kg^-1/2) and their x-slopes slope (n_prop, 3, nq); the thrust model (PAPER_THRUST or
FULL_THRUST) through which the mount's rotation acts on the thrust."""

Wind = namedtuple("Wind", ["t", "v"])
"""Inertial wind v (nw, 3, m/s) at times t (nw, s), linear in between, held outside."""

Fault = namedtuple("Fault", ["F", "w"])
"""An injected generalised force F (6 + nq) cos(w t), w in rad/s (zero by default)."""

Plant = namedtuple("Plant", ["inertia", "gravity", "structure", "aero", "mounts", "wind",
                             "fault"])
"""The flexible airship (MODEL.md §3): M_sys nu_dot = F_S + F_I + F_G + F_B + F_A + F_T."""

# --- the controller ---------------------------------------------------------------

Reference = namedtuple("Reference", ["p0", "v", "psi", "guided", "G", "Ts"])
"""The track p0 + v t (m, m/s) at heading psi (rad); guided (0/1): track instead the
sampled guidance command G (N, 12; pipeline.sim.guidance.G_COLUMNS), sampled at the
controller's sample time Ts (s)."""

Law = namedtuple("Law", ["kind", "KP", "KD", "feedforward", "trim_T", "K", "z_trim",
                         "T_trim", "e_clip", "speeds", "i_clip"])
"""The control law: kind (OPEN_LOOP, COMPUTED_TORQUE, LQR). Open loop: the constant thrust
trim_T (n_prop, 2). Computed torque (MODEL.md §4, Eq. 15-18): gains KP, KD (6 + nq) and
the terms of F_com (a FEEDFORWARD_TERMS mask). LQR (pipeline.sim.lqr): gains K (ns,
2 n_prop, 2 (6 + nq) + 3: the state error, then the integral of the position error),
trims z_trim (ns, 2 (6 + nq)), T_trim (ns, 2 n_prop) at the schedule speeds (ns,), the
error scaled into e_clip (2 (6 + nq)), the integral held within i_clip (3; 0: no
integral action)."""

Allocator = namedtuple("Allocator", ["kind", "deformed", "rows", "B0_pinv", "W", "qp_iter",
                                     "qp_tol"])
"""Thrust allocation: kind (PINV, PRIORITIZED, CONSTRAINED); deformed (0/1): with B at the
current deformation (SEC, Eq. 16b) or the undeformed B0 (TTC, Eq. 16a) whose
pseudo-inverse B0_pinv (2 n_prop, 6 + nq) is computed once (of the rows served); rows:
the rows of B served, 6 + nq (all) or N_RIGID (the rigid-body rows only); W (6 + nq):
row weights of the constrained least squares; qp_iter, qp_tol: its iteration limit and
tolerance."""

Observer = namedtuple("Observer", ["kind", "Lam", "L"])
"""The disturbance observer (Eq. 19-23): kind (NO_OBSERVER, PAPER_OBSERVER, ESO); Lambda
(6 + nq, 6 + nq) of the paper's; the ESO's gains L (3,) (bandwidth w: 3w, 3w^2, w^3)."""

Limits = namedtuple("Limits", ["f_min", "f_max", "mu_min", "mu_max", "full_circle",
                               "mu_rate_max", "tau_f"])
"""What a propeller can give (pipeline.vehicle.ThrustLimits): thrust in [f_min, f_max] N,
vectoring angle in [mu_min, mu_max] rad (full_circle 1: any angle); and how fast: the
vectoring angle turns at most mu_rate_max rad/s (inf: at once), the thrust magnitude
follows its command with the first-order lag tau_f s (0: at once)."""

Controller = namedtuple("Controller", ["model", "reference", "law", "allocator", "observer",
                                       "limits"])
"""The sampled controller: its model of the plant (a Plant: F_com, B and the observer's
model forces come from it), the reference, the law, the allocator, the observer and the
thrust limits (the constraint set of the allocation and of the saturation)."""

# --- scratch, one set per run -------------------------------------------------------

PlantScratch = namedtuple("PlantScratch", ["R", "c6", "wa", "Qa", "wt", "Qt", "eps", "F",
                                           "acc", "k", "xs"])
"""What the plant kernels write: R (3, 3) the attitude, c6 (6) coefficients, wa/wt (6)
aerodynamic and thrust wrenches, Qa/Qt (nq) their generalised forces, eps (n_prop)
lateral slopes, F and acc (6 + nq) forces and accelerations, k (4, nx) RK4 stages,
xs (nx) the stage state."""

ControlScratch = namedtuple("ControlScratch", [
    "R", "T", "Td", "X", "Xd", "Xc", "Xcd", "Xca", "a", "nud", "U", "Fcom", "Fc", "D",
    "B", "z", "zr", "e", "Tl", "Tt", "Tcmd", "Tv", "sat", "nu", "Mnu", "ps", "zi", "Ta"])
"""What the controller writes: attitude R, Euler-rate matrix T and its rate Td (3, 3);
measured X, X_dot, reference X_c and its rates (6 + nq); the law's a_d, nu_dot_d, U,
F_com, F_c; the observer's D; B (6 + nq, 2 n_prop) allocated with; the LQR's z, z_ref,
error (2 (6 + nq)) and thrusts Tl, Tt (2 n_prop); the command Tcmd (2 n_prop), the
applied thrust Tv (n_prop, 2) and saturation flags sat (n_prop); nu, Mnu (6 + nq); the
plant scratch ps its model's forces use; zi (3): the LQR's integral of the position
error, carried from sample to sample; Ta (n_prop, 2): the actuators' thrust of the
previous sample (their state, when they have dynamics)."""

AllocScratch = namedtuple("AllocScratch", [
    "V", "G", "sig", "act", "qa", "qp", "qb", "qy", "status",
    "Vr", "Gr", "sr", "ar", "N", "Bm", "Vm", "Gm", "sm", "am", "Tr", "res",
    "WB", "H", "pv", "pw", "WF", "g0", "x", "y", "xn", "T0"])
"""The allocators' scratch. Pseudo-inverse: V (n, n) the right singular vectors carried
from sample to sample (the Jacobi SVD's warm start), G (2 n_prop, n), sig, act (n); the
QR's qa (n 2 n_prop), qp, qb, qy (n); status (1) the last SVD's. Prioritized: the rigid
rows' factors Vr, Gr, sr, ar (6), the null-space projector N (2 n_prop, 2 n_prop), the
modal rows Bm and their projected factors Vm, Gm, sm, am (nq), Tr (2 n_prop), res (n).
Constrained: WB, H, pv, pw, WF, g0, x, y, xn, T0 of the projected-gradient QP."""

ObserverScratch = namedtuple("ObserverScratch", ["Fo", "Fm", "Ft", "nu", "Mnu", "s"])
"""What the observer writes: the plant's modelled forces at the sample Fo (also the first
RK4 stage's), the controller's model's Fm (when it is not the plant), F + B T Ft, nu,
M nu and s (6 + nq)."""


@wrapper
def plant_scratch(nq, n_prop):
    n = N_RIGID + nq
    nx = N_KINEMATIC + 2 * nq
    return PlantScratch(np.zeros((3, 3)), np.zeros(6), np.zeros(N_RIGID), np.zeros(nq),
                        np.zeros(N_RIGID), np.zeros(nq), np.zeros(n_prop), np.zeros(n),
                        np.zeros(n), np.zeros((4, nx)), np.zeros(nx))


@wrapper
def control_scratch(nq, n_prop):
    n = N_RIGID + nq
    m = 2 * n_prop
    return ControlScratch(
        np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(n), np.zeros(n),
        np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
        np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((n, m)), np.zeros(2 * n),
        np.zeros(2 * n), np.zeros(2 * n), np.zeros(m), np.zeros(m), np.zeros(m),
        np.zeros((n_prop, 2)), np.zeros(n_prop), np.zeros(n), np.zeros(n),
        plant_scratch(nq, n_prop), np.zeros(3), np.zeros((n_prop, 2)))


@wrapper
def alloc_scratch(nq, n_prop):
    n = N_RIGID + nq
    m = 2 * n_prop
    return AllocScratch(
        np.eye(n), np.zeros((m, n)), np.zeros(n), np.zeros(n), np.zeros(n * m), np.zeros(n),
        np.zeros(n), np.zeros(n), np.zeros(1),
        np.eye(N_RIGID), np.zeros((m, N_RIGID)), np.zeros(N_RIGID), np.zeros(N_RIGID),
        np.zeros((m, m)), np.zeros((nq, m)), np.eye(nq), np.zeros((m, nq)), np.zeros(nq),
        np.zeros(nq), np.zeros(m), np.zeros(n),
        np.zeros((n, m)), np.zeros((m, m)), np.zeros(m), np.zeros(m), np.zeros(n),
        np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m))


@wrapper
def observer_scratch(nq):
    n = N_RIGID + nq
    return ObserverScratch(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
                           np.zeros(n))


def sizes(plant) -> tuple[int, int]:
    """(nq, n_prop) of a Plant."""
    return plant.structure.K.shape[0], plant.mounts.r.shape[0]
