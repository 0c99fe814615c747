"""The named parts the compiled simulation is made of (plant and controller).

A part is a named tuple of SI arrays and scalars, built once per case in Python
(pipeline.sim.build) and read by the kernels: the plant is (inertia, gravity,
structure, aero, mounts, wind, fault), the controller (model, reference, law,
allocator, observer, limits). Parts are never written by a kernel, so they can be
shared between the cases of a batch and its threads; what a kernel writes lives in
scratch (pipeline.sim.scratch) and what a controller carries from sample to sample in
its state (pipeline.sim.scratch.ControllerState). Sizes come from the data:
``nq = structure.K.shape[0]`` modal coordinates, ``n_prop = mounts.r.shape[0]``
propellers. The kernel codes the parts carry (a law's ``kind``, a thrust ``model``) are
those of pipeline.core.codes; the state layout is pipeline.core.layout.
"""

from __future__ import annotations

from collections import namedtuple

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
                           "phi_st", "ae_on", "ae_Fs", "ae_Fd"])
"""on (0/1); density rho (kg/m^3), reference area S (m^2) and length l (m); the tabulated
coefficients over the axes V (m/s), alpha, beta (rad): table (nV, na, nb, 6); the hull
stations st_x (ns, m) and the axis shapes there phi_st (ns, 3, nq) for Q_A; ae_on (0/1):
the quasi-steady aeroelastic coupling (pipeline.analysis.aeroelastic), the generalised
forces of the deformation q_dyn ae_Fs q + (q_dyn / V) ae_Fd q_dot ((6 + nq, nq) each, on
the rigid body and the modes; zero and unread when ae_on is 0)."""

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
                         "T_trim", "e_clip", "speeds", "i_clip",
                         "clip_channel"])
"""The control law: kind (OPEN_LOOP, COMPUTED_TORQUE, LQR). Open loop: the constant thrust
trim_T (n_prop, 2). Computed torque (MODEL.md §4, Eq. 15-18): gains KP, KD (6 + nq) and
the terms of F_com (a pipeline.core.codes.FEEDFORWARD mask). LQR (pipeline.sim.lqr): gains K (ns,
2 n_prop, 2 (6 + nq) + 3: the state error, then the integral of the position error),
trims z_trim (ns, 2 (6 + nq)), T_trim (ns, 2 n_prop) at the schedule speeds (ns,), the
error limited by e_clip (2 (6 + nq)): scaled back as a whole into it (clip_channel 0), or
each component saturated at its own (clip_channel 1; inf: never limited), the integral
held within i_clip (3; 0: no integral action)."""

Allocator = namedtuple("Allocator", ["kind", "deformed", "rows", "B0_pinv", "W", "qp_iter",
                                     "qp_tol", "damping"])
"""Thrust allocation: kind (PINV, PRIORITIZED, CONSTRAINED); deformed (0/1): with B at the
current deformation (SEC, Eq. 16b) or the undeformed B0 (TTC, Eq. 16a) whose
pseudo-inverse B0_pinv (2 n_prop, 6 + nq) is computed once (of the rows served); rows:
the rows of B served, 6 + nq (all) or N_RIGID (the rigid-body rows only); W (6 + nq):
row weights of the constrained least squares; qp_iter, qp_tol: its iteration limit and
tolerance; damping: the direct allocation's (pipeline.sim.allocation.direct_into)."""

Observer = namedtuple("Observer", ["kind", "Lam", "L"])
"""The disturbance observer (Eq. 19-23): kind (NO_OBSERVER, PAPER_OBSERVER, ESO); Lambda
(6 + nq, 6 + nq) of the paper's; the ESO's gains L (3,) (bandwidth w: 3w, 3w^2, w^3)."""

Limits = namedtuple("Limits", ["f_min", "f_max", "mu_min", "mu_max", "full_circle",
                               "mu_rate_max", "tau_f"])
"""What a propeller can give (pipeline.vehicle.ThrustLimits): thrust in [f_min, f_max] N,
vectoring angle in [mu_min, mu_max] rad (full_circle 1: any angle); and how fast: the
vectoring angle turns at most mu_rate_max rad/s (inf: at once), the thrust magnitude
follows its command with the first-order lag tau_f s (0: at once)."""

Filter = namedtuple("Filter", ["sos", "channels"])
"""Structural filters on measured rates: the cascade of second-order sections sos
(ns, 6: b0 b1 b2 a0 a1 a2, a0 = 1) applied to each measured rate X_dot[c] for c in
channels (int array); their states are the controller state's ``filt`` (channels.size
ns, 2), the section k of channel i at row i ns + k (transposed direct form II)."""

MPC = namedtuple("MPC", ["H", "F", "G", "L", "horizon", "hold", "max_iter", "tol", "lag",
                         "half_step", "start", "shift"])
"""The constrained MPC's condensed QPs (pipeline.sim.mpc), one per schedule speed of the
law (``law.speeds``; the nearest is used): 0.5 U' H U + (F s + G D)' U over the plan U
(horizon N times 2 n_prop), H (ns, N m, N m), F (ns, N m, n_s) on the error state s
(2 (6 + nq) + 3, then the actuators' thrust minus the trim (2 n_prop) when ``lag`` is 1),
G (ns, N m, 6 + nq) on the observer's estimate D, L (ns,) their largest eigenvalues; a
new plan every ``hold`` loop samples (the first move held in between), the solver's
max_iter and tol (N); half_step: the vectoring angle's largest turn per MPC sample (rad;
inf: no rate limit); start (horizon,): the MPC sample each move of the plan begins at
(move blocking), shift 1: the warm start is the previous plan one move on (moves of one
sample each), 0: the previous plan. Size 0 (H (1, 0, 0)) for the other laws."""

Controller = namedtuple("Controller", ["model", "reference", "law", "allocator", "observer",
                                       "limits", "filter", "mpc"])
"""The sampled controller: its model of the plant (a Plant: F_com, B and the observer's
model forces come from it), the reference, the law, the allocator, the observer, the
thrust limits (the constraint set of the allocation and of the saturation), the
structural filters on its measured rates and the MPC's QPs (pipeline.sim.mpc)."""


def sizes(plant) -> tuple[int, int]:
    """(nq, n_prop) of a Plant."""
    return plant.structure.K.shape[0], plant.mounts.r.shape[0]
