"""The integers the compiled kernels switch on, and the sizes every floor shares.

Each code is written here, by name, once: the option enums of :mod:`pipeline.options`
map their members to these codes through their *values* (``Allocation("pinv").code``
is ``ALLOCATION["pinv"]``), never through their position in the class, so reordering or
inserting an enum member cannot change a compiled constant. This module lives in the
compiled floor, so numba's cache is keyed by it (pipeline._numba_cache_dir hashes
every file of pipeline/core): a code changed here compiles anew.

Nothing here imports numba; every floor may import it.
"""

from __future__ import annotations

N_RIGID = 6
"""Rigid-body degrees of freedom: [Fx Fy Fz L M N], [u v w p q r], [x y z phi theta psi]."""

THRUST_MODEL = {"paper": 0, "full": 1}
"""How a mount's rotation turns the thrust (MODEL.md §3)."""
ALLOCATION = {"pinv": 0, "prioritized": 1, "constrained": 2, "direct": 3}
"""The allocators (MODEL.md §4, §7)."""
LAW = {"open_loop": 0, "computed_torque": 1, "lqr": 2, "mpc": 3}
"""The control laws the compiled controller runs."""
OBSERVER = {"none": 0, "paper": 1, "eso": 2}
"""The disturbance observers."""

CODES = {"ThrustModel": THRUST_MODEL, "Allocation": ALLOCATION, "LawKind": LAW,
         "ObserverKind": OBSERVER}
"""The code tables of the option enums that have one, by the enum's class name."""

PAPER_THRUST, FULL_THRUST = THRUST_MODEL["paper"], THRUST_MODEL["full"]
PINV, PRIORITIZED, CONSTRAINED, DIRECT = (ALLOCATION["pinv"], ALLOCATION["prioritized"],
                                          ALLOCATION["constrained"], ALLOCATION["direct"])
OPEN_LOOP, COMPUTED_TORQUE, LQR, MPC = (LAW["open_loop"], LAW["computed_torque"], LAW["lqr"],
                                        LAW["mpc"])
NO_OBSERVER, PAPER_OBSERVER, ESO = OBSERVER["none"], OBSERVER["paper"], OBSERVER["eso"]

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
KEEP_RESTORING_TERMS = INERTIAL | GRAVITY_LOADS | AERODYNAMIC
"""F_com of the ``keep_restoring`` feedforward (MODEL.md §4): without F_S and the pendulum
moments, so the channels without gain keep their natural restoring."""
FEEDFORWARD = {"paper": MODELLED, "keep_restoring": KEEP_RESTORING_TERMS}
"""The force terms of each feedforward policy, by the policy's name."""


def code(table: str, name: str) -> int:
    """The kernel code of the member ``name`` of the enum class ``table`` (KeyError names
    both when there is none)."""
    try:
        return CODES[table][name]
    except KeyError:
        raise KeyError(f"no kernel code for {table}({name!r}) in pipeline.core.codes") from None
