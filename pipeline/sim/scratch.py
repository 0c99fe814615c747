"""What the kernels write: scratch, one set per run (pipeline.sim.loop).

Scratch is reused memory and nothing else: nothing in it is read before a kernel of the
same sample wrote it. What the controller carries from one sample to the next is its
state (:data:`ControllerState`), passed in and returned by the loop.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from ..core.codes import N_RIGID
from ..core.jit import wrapper
from ..core.layout import N_KINEMATIC

# --- scratch, one set per run -------------------------------------------------------

PlantScratch = namedtuple("PlantScratch", ["R", "c6", "wa", "Qa", "wt", "Qt", "eps", "F",
                                           "acc", "k", "xs"])
"""What the plant kernels write: R (3, 3) the attitude, c6 (6) coefficients, wa/wt (6)
aerodynamic and thrust wrenches, Qa/Qt (nq) their generalised forces, eps (n_prop)
lateral slopes, F and acc (6 + nq) forces and accelerations, k (4, nx) RK4 stages,
xs (nx) the stage state."""

ControlScratch = namedtuple("ControlScratch", [
    "R", "T", "Td", "X", "Xd", "Xc", "Xcd", "Xca", "a", "nud", "U", "Fcom", "Fc", "D",
    "B", "z", "zr", "e", "Tl", "Tt", "Tcmd", "Tv", "sat", "nu", "Mnu", "ps"])
"""What the controller writes: attitude R, Euler-rate matrix T and its rate Td (3, 3);
measured X, X_dot, reference X_c and its rates (6 + nq); the law's a_d, nu_dot_d, U,
F_com, F_c; the observer's D; B (6 + nq, 2 n_prop) allocated with; the LQR's z, z_ref,
error (2 (6 + nq)) and thrusts Tl, Tt (2 n_prop); the command Tcmd (2 n_prop), the
applied thrust Tv (n_prop, 2) and saturation flags sat (n_prop) of this sample; nu, Mnu
(6 + nq); the plant scratch ps its model's forces use."""

AllocScratch = namedtuple("AllocScratch", [
    "G", "sig", "act", "qa", "qp", "qb", "qy", "status",
    "Vp", "Gr", "sr", "ar", "N", "Bm", "Vm", "Gm", "sm", "am", "Tr", "res",
    "WB", "H", "pv", "pw", "WF", "g0", "x", "y", "xn", "T0"])
"""The allocators' scratch. Pseudo-inverse: G (2 n_prop, n), sig, act (n) of the Jacobi
SVD (its right singular vectors, the warm start, are the controller's state); the QR's qa
(n 2 n_prop), qp, qb, qy (n); status (1) the last SVD's; the rigid rows' G, sig: Gr, sr,
ar (6). Prioritized: the rigid rows' vectors Vp (6, 6, from the identity each sample),
the null-space projector N (2 n_prop, 2 n_prop), the modal rows Bm and their projected
factors Vm, Gm, sm, am (nq), Tr (2 n_prop), res (n).
Constrained: WB, H, pv, pw, WF, g0, x, y, xn, T0 of the projected-gradient QP."""

ObserverScratch = namedtuple("ObserverScratch", ["Fo", "Fm", "Ft", "nu", "Mnu", "s"])
"""What the observer writes: the plant's modelled forces at the sample Fo (also the first
RK4 stage's), the controller's model's Fm (when it is not the plant), F + B T Ft, nu,
M nu and s (6 + nq)."""


@wrapper
def plant_scratch(nq, n_prop):
    """The plant's work arrays (PlantScratch) for nq modes and n_prop propellers."""
    n = N_RIGID + nq
    nx = N_KINEMATIC + 2 * nq
    return PlantScratch(np.zeros((3, 3)), np.zeros(6), np.zeros(N_RIGID), np.zeros(nq),
                        np.zeros(N_RIGID), np.zeros(nq), np.zeros(n_prop), np.zeros(n),
                        np.zeros(n), np.zeros((4, nx)), np.zeros(nx))


@wrapper
def control_scratch(nq, n_prop):
    """The controller's work arrays (ControlScratch) for nq modes and n_prop propellers."""
    n = N_RIGID + nq
    m = 2 * n_prop
    return ControlScratch(
        np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(n), np.zeros(n),
        np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
        np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((n, m)), np.zeros(2 * n),
        np.zeros(2 * n), np.zeros(2 * n), np.zeros(m), np.zeros(m), np.zeros(m),
        np.zeros((n_prop, 2)), np.zeros(n_prop), np.zeros(n), np.zeros(n),
        plant_scratch(nq, n_prop))


@wrapper
def alloc_scratch(nq, n_prop):
    """The allocation's work arrays (AllocScratch) for nq modes and n_prop propellers."""
    n = N_RIGID + nq
    m = 2 * n_prop
    return AllocScratch(
        np.zeros((m, n)), np.zeros(n), np.zeros(n), np.zeros(n * m), np.zeros(n),
        np.zeros(n), np.zeros(n), np.zeros(1),
        np.eye(N_RIGID), np.zeros((m, N_RIGID)), np.zeros(N_RIGID), np.zeros(N_RIGID),
        np.zeros((m, m)), np.zeros((nq, m)), np.eye(nq), np.zeros((m, nq)), np.zeros(nq),
        np.zeros(nq), np.zeros(m), np.zeros(n),
        np.zeros((n, m)), np.zeros((m, m)), np.zeros(m), np.zeros(m), np.zeros(n),
        np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m))


@wrapper
def observer_scratch(nq):
    """The observer's work arrays (ObserverScratch) for nq modes."""
    n = N_RIGID + nq
    return ObserverScratch(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
                           np.zeros(n))


# --- the controller's state, carried from sample to sample --------------------------------

ControllerState = namedtuple("ControllerState", ["xi", "zi", "Ta", "T", "sat", "V", "Vr",
                                                 "filt", "mpc_U", "mpc_u", "mpc_info",
                                                 "mpc_work"])
"""What the sampled controller carries from one sample to the next, and nothing else:
xi (3 (6 + nq)) the observer's state (pipeline.sim.observer); zi (3) the LQR's integral of
the position error (m s); Ta (n_prop, 2) the actuators' thrust [T_x, T_z] (N, their state
when they have dynamics); T (n_prop, 2) the applied thrust of the previous sample (the
constrained allocation's warm start); sat (n_prop) its saturation flags (the LQR's
conditional integration); V (6 + nq, 6 + nq) and Vr (6, 6) the right singular vectors of
the last Jacobi SVD of B and of its rigid rows (the pseudo-inverses' warm starts); filt
(n_sections, 2) the structural filters' states; the MPC's (pipeline.sim.mpc): its plan
mpc_U (N 2 n_prop, the next solve's warm start), the held first move mpc_u (2 n_prop),
mpc_info (4: the last solve's iterations, the most, their total, the solves) and its
work rows mpc_work (5, max(N 2 n_prop, n_s)): s, f, and the solver's three (size 0 for
the other laws). The loop (pipeline.sim.loop) creates it at t = 0, updates it in place
and returns it with the run; a linearisation or a restart sets it, never the scratch."""


@wrapper
def controller_state(xi, nq, n_prop, n_sections, n_plan=0, n_err=0):
    """The controller's state at t = 0 with the observer state ``xi`` (pipeline.sim.observer
    .observer_init): no integral, no thrust, no saturation, identity warm starts; an MPC's
    plan of n_plan values on an error state of n_err (pipeline.sim.mpc.sizes) at zero."""
    n = N_RIGID + nq
    return ControllerState(xi.copy(), np.zeros(3), np.zeros((n_prop, 2)), np.zeros((n_prop, 2)),
                           np.zeros(n_prop), np.eye(n), np.eye(N_RIGID),
                           np.zeros((n_sections, 2)), np.zeros(n_plan), np.zeros(2 * n_prop),
                           np.zeros(4), np.zeros((5, max(n_plan, n_err))))
