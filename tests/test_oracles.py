"""Independent oracles of what the other tests take on trust (issue 22 §5).

- The allocation matrix B(q) of Eq. 16b, column by column against its definition: the
  wrench of a unit thrust along the mount's x (scaled by cos eps_i, the efficiency matrix
  Delta) or z at the deformed mount r_i + d_i, force, moment (r_i + d_i) x f by numpy's
  cross product, modal rows Phi_i^T f; and against the plant's own thrust wrench under the
  paper's thrust model (another code path: pipeline.sim.forces).
- The gain presets against MODEL.md §4's literal values.
- The two control laws rewritten here in numpy from MODEL.md §4: computed torque on every
  channel (roll, yaw and the modes included: the desired accelerations, their mapping to
  body and modal accelerations with the J_dot nu terms, U = M nu_dot_d, F_c = U - F_com - D,
  F_com from the numpy plant of tests/oracle_rhs.py) and the LQR's gain application
  (F_c = B (T_trim + K e) - D with K from the design).
- The linearisation's key entries against closed forms: the pendulum stiffness -m g z_G
  of roll and pitch, the added mass on the diagonal of the mass matrix (Lamb's k-factors
  of the prolate spheroid in closed form), the aerodynamic derivatives q S dc_z/dalpha / V
  and q S l dc_m/dalpha / V from the table.

Tolerances (docs/testing.md): the same arithmetic in another order (a few ulp of the
largest term, 1e-11 relative); the finite differences of the linearisation (step 1e-6:
1e-6 relative); the table's interpolants (cubic against the loop's trilinear look-up on
the refined grid: 3e-4 of a coefficient's range, so 2 % on a derivative).
"""

from __future__ import annotations

import math
import re

import numpy as np
import oracle_rhs
import pytest

from pipeline.core.geometry import allocation_matrix
from pipeline.core.layout import MODES, N_KINEMATIC, POS, QUAT, RATE, VEL
from pipeline.core.parts import sizes
from pipeline.core.rigid import euler_rate_matrix, euler_to_quat, quat_to_euler, quat_to_R
from pipeline.options import (
    GAINS,
    CaseOptions,
    Controller,
    MountShapes,
    PlantOptions,
    ThrustModel,
    resolve,
)
from pipeline.sim.build import build_plant
from pipeline.sim.control import control_step, start_state
from pipeline.sim.forces import thrust_wrench
from pipeline.sim.scratch import alloc_scratch, control_scratch
from pipeline.sim.simulate import prepare

from conftest import REPO

pytestmark = pytest.mark.numeric

SAME_ARITHMETIC = 1e-11
"""Relative tolerance of one formula evaluated twice in another order (float64)."""


def _modal_draw(mt, nq, rng, slope=0.08):
    """Modal coordinates whose largest mount slope is ``slope`` rad (a strongly deformed
    hull: ten times the reference's static deflection)."""
    q = rng.normal(size=nq)
    return q * slope / max(np.abs(mt.slope[:, 1] @ q).max(), 1e-12)


def _expected_B(mt, q, deformed: bool) -> np.ndarray:
    n_prop, _, nq = mt.phi.shape
    E = np.zeros((N_KINEMATIC - 7 + nq, 2 * n_prop))
    for i in range(n_prop):
        d = mt.phi[i] @ q if deformed else np.zeros(3)
        ce = math.cos(float(mt.slope[i, 1] @ q)) if deformed else 1.0
        r = mt.r[i] + d
        for col, f in ((i, np.array([ce, 0.0, 0.0])), (n_prop + i, np.array([0.0, 0.0, 1.0]))):
            E[:3, col] = f
            E[3:6, col] = np.cross(r, f)
            E[6:, col] = mt.phi[i].T @ f
    return E


@pytest.mark.parametrize("shapes", ["axis", "arm"])
def test_allocation_matrix_is_its_definition_column_by_column(reference_data, shapes):
    vehicle, table, basis = reference_data
    P, _ = build_plant(vehicle, table, basis, PlantOptions(mount_shapes=MountShapes(shapes),
                                                           thrust_model=ThrustModel.PAPER))
    mt = P.mounts
    nq, n_prop = sizes(P)
    rng = np.random.default_rng(2026)
    for deformed in (False, True):
        for _ in range(3):
            q = _modal_draw(mt, nq, rng)
            B = allocation_matrix(mt, q, int(deformed))
            E = _expected_B(mt, q, deformed)
            np.testing.assert_allclose(B, E, rtol=SAME_ARITHMETIC,
                                       atol=SAME_ARITHMETIC * np.abs(E).max())
            if deformed:  # the deformation is seen: B(q) is not B0
                assert np.abs(B - _expected_B(mt, q, False)).max() > 1e-3 * np.abs(E).max()
            # the plant's thrust wrench per unit thrust (paper model): B's columns again
            for c in range(2 * n_prop):
                Tv = np.zeros((n_prop, 2))
                Tv[c % n_prop, c // n_prop] = 1.0
                w, Q, _ = thrust_wrench(P, q if deformed else np.zeros(nq), Tv)
                np.testing.assert_allclose(np.concatenate([w, Q]), B[:, c],
                                           rtol=SAME_ARITHMETIC,
                                           atol=SAME_ARITHMETIC * np.abs(E).max())


MODEL_MD_GAINS = {
    Controller.TTC: ("0.2 0.1 6 10 0 2 0 0 0 0", "4 2 1 4 0 20 0 0 0 0"),
    Controller.SEC: ("0.2 0.1 6 10 0 2 0 0 70 0", "4 2 1 4 0 20 0 0 5 0"),
    Controller.SEC_PITCH: ("0.2 0.1 6 10 4 2 0 0 70 0", "4 2 1 4 5 20 0 0 5 0"),
}
"""MODEL.md §4's gains, as printed there (channels x y z phi theta psi q1y q2y q1z q2z)."""
MODEL_MD = REPO.parent / "shared" / "MODEL.md"


def _floats(s: str) -> tuple[float, ...]:
    return tuple(float(v) for v in s.split())


def test_gain_presets_are_model_md_section_4():
    for c, (kp, kd) in MODEL_MD_GAINS.items():
        assert GAINS[c] == (_floats(kp), _floats(kd)), c
        rc = resolve(CaseOptions(controller=c), 4)
        assert rc.KP == _floats(kp) and rc.KD == _floats(kd), c
    # the transcription above is the contract's own text, where the contract is at hand
    if not MODEL_MD.is_file():
        import os

        if os.environ.get("CI"):
            pytest.fail(f"{MODEL_MD} is missing on CI")
        return
    text = MODEL_MD.read_text()
    names = {Controller.TTC: "TTC", Controller.SEC: "SEC", Controller.SEC_PITCH:
             "SEC with pitch control"}
    for c, label in names.items():
        m = re.search(rf"- {re.escape(label)}: K_P = \[([^\]]*)\], K_D = \[([^\]]*)\]", text)
        assert m, label
        assert (m.group(1), m.group(2)) == MODEL_MD_GAINS[c], label


def _state_at(ctrl, x):
    """The controller's state with D = 0 at the plant state x."""
    return start_state(ctrl, x)


def _perturbed(x0, nq, rng, scale=1.0):
    x = x0.copy()
    x[:3] += rng.normal(0, 0.5, 3) * scale
    e = rng.normal(0, 0.02, 3) * scale
    from pipeline.core.rigid import quat_to_euler

    th = quat_to_euler(x0[QUAT:QUAT + 4]) + e
    x[QUAT:QUAT + 4] = euler_to_quat(*th)
    x[VEL:VEL + 3] += rng.normal(0, 0.1, 3) * scale
    x[RATE:RATE + 3] += rng.normal(0, 0.005, 3) * scale
    x[MODES:MODES + nq] += rng.normal(0, 0.01, nq) * scale
    x[MODES + nq:] += rng.normal(0, 0.01, nq) * scale
    return x


def _measured(x, nq):
    from pipeline.core.rigid import quat_to_euler

    R = quat_to_R(x[QUAT:QUAT + 4])
    th = quat_to_euler(x[QUAT:QUAT + 4])
    v, om = x[VEL:VEL + 3], x[RATE:RATE + 3]
    X = np.concatenate([x[:3], th, x[MODES:MODES + nq]])
    Xd = np.concatenate([R @ v, euler_rate_matrix(th[0], th[1]) @ om,
                         x[MODES + nq:]])
    return X, Xd, R, th, v, om


@pytest.mark.parametrize("controller", ["sec_pitch", "sec"])
def test_computed_torque_on_every_channel(reference_data, controller):
    """F_c = M nu_dot_d - F_com - D on all 10 channels (MODEL.md §4), rewritten in numpy:
    a_d = X_c_ddot + K_P X_e + K_D X_e_dot; v_dot = R^T a_p - omega x v; omega_dot =
    T^-1 (a_Theta - T_dot omega) with T_dot by a central difference of T(Theta) along
    Theta_dot; q_ddot = a_q; F_com the numpy plant's modelled forces (paper feedforward)."""
    vehicle, table, basis = reference_data
    case = CaseOptions.from_dict({"controller": controller, "duration_s": 1.0})
    s = prepare(vehicle, table, basis, case)
    ctrl, model = s.ctrl, s.ctrl.model
    nq, n_prop = sizes(model)
    rng = np.random.default_rng(11)
    KP, KD = np.array(s.resolved.KP), np.array(s.resolved.KD)
    assert (KP[[3, 5]] > 0).all() and KP[6 + 2] == 70.0  # roll, yaw and q1z are tracked
    for t in (0.0, 3.7):
        x = _perturbed(s.x0, nq, rng)
        cs, als = control_scratch(nq, n_prop), alloc_scratch(nq, n_prop)
        out = control_step(ctrl, t, x, _state_at(ctrl, x), cs, als)
        Fc, D = out.Fc, out.D
        np.testing.assert_allclose(D, 0.0, atol=1e-9 * np.abs(Fc).max())
        X, Xd, R, th, v, om = _measured(x, nq)
        ref = ctrl.reference
        Xc = np.zeros(6 + nq)
        Xcd = np.zeros(6 + nq)
        Xc[:3] = ref.p0 + ref.v * t
        Xcd[:3] = ref.v
        Xc[5] = ref.psi
        e = Xc - X
        e[5] = (e[5] + math.pi) % (2 * math.pi) - math.pi
        a = KP * e + KD * (Xcd - Xd)
        h = 1e-6
        Tdot = (euler_rate_matrix(th[0] + h * Xd[3], th[1] + h * Xd[4])
                - euler_rate_matrix(th[0] - h * Xd[3], th[1] - h * Xd[4])) / (2 * h)
        nud = np.concatenate([R.T @ a[:3] - np.cross(om, v),
                              np.linalg.solve(euler_rate_matrix(th[0], th[1]),
                                              a[3:6] - Tdot @ om), a[6:]])
        U = model.inertia.M @ nud
        Fcom = oracle_rhs.generalised_force(model, t, x, np.zeros((n_prop, 2)))
        expected = U - Fcom
        # T_dot by central differences: 1e-9 relative on the rate terms
        np.testing.assert_allclose(Fc, expected, rtol=1e-7, atol=1e-7 * np.abs(expected).max())
        # roll, yaw and q1z are driven (their desired accelerations are not negligible)
        assert np.abs(a[[3, 5, 6 + 2]]).min() > 1e-4


@pytest.mark.parametrize("mode, offset_m", [("vector", 0.0), ("vector", 10.0),
                                             ("channel", 10.0)])
def test_lqr_applies_its_designed_gain(reference_data, mode, offset_m):
    """F_c = B (T_trim + K e) - D (pipeline.sim.lqr) for an error e = z_ref - z in the
    design's heading, K, z_trim and T_trim from the design, the integral after one sample
    Ts e[:3], and B the deformed allocation matrix at the state. A small error passes
    unlimited; with a 10 m position offset, beyond the clip (3 x 1 m), ``clip_mode: vector``
    scales the whole error back so that its largest component is at its clip, and
    ``channel`` saturates each position, velocity and modal error at its own and leaves the
    attitude and rate errors (the unstable yaw axis's among them) as they are."""
    vehicle, table, basis = reference_data
    case = CaseOptions.from_dict({"controller": "lqr", "allocation": "constrained",
                                  "feedforward": "keep_restoring", "duration_s": 1.0,
                                  "lqr": {"clip_mode": mode}})
    s = prepare(vehicle, table, basis, case)
    ctrl, model, d = s.ctrl, s.ctrl.model, s.design
    nq, n_prop = sizes(model)
    n = 6 + nq
    rng = np.random.default_rng(5)
    x = _perturbed(s.x0, nq, rng, scale=0.05)  # well inside the error clip
    x[POS:POS + 3] += offset_m * np.array([0.4, -1.0, 0.6])
    if offset_m:  # and a heading error twice its clip (3 x 0.05 rad)
        phi, theta, psi = quat_to_euler(x[QUAT:QUAT + 4])
        x[QUAT:QUAT + 4] = euler_to_quat(phi, theta, psi + 0.3)
    cs, als = control_scratch(nq, n_prop), alloc_scratch(nq, n_prop)
    out = control_step(ctrl, 0.0, x, _state_at(ctrl, x), cs, als)
    Fc, B = out.Fc, out.B
    X, _, _, th, _, _ = _measured(x, nq)
    z = np.concatenate([X, x[VEL:RATE + 3], x[MODES + nq:]])
    zr = d.z_trim.copy()
    zr[:3] = ctrl.reference.p0
    e = zr - z
    e[5] = (e[5] + math.pi) % (2 * math.pi) - math.pi
    dpsi = ctrl.reference.psi - th[2]
    c, sn = math.cos(dpsi), math.sin(dpsi)
    e[0], e[1] = c * e[0] - sn * e[1], sn * e[0] + c * e[1]
    integral = ctrl.reference.Ts * e[:3]  # of the error before its limit
    over = np.abs(e) / d.e_clip
    if offset_m == 0.0:
        assert over.max() < 1.0  # the clip does not act
    elif mode == "vector":
        assert over.max() > 1.0
        e = e / over.max()
    else:
        free = np.ones(e.size, bool)
        free[3:6] = free[n + 3:n + 6] = False  # attitude and angular rates
        assert over[5] > 1.0 and over[free].max() > 1.0
        e = np.where(free, np.clip(e, -d.e_clip, d.e_clip), e)
    T = d.T_trim + d.K[:, :2 * n] @ e + d.K[:, 2 * n:] @ integral
    np.testing.assert_allclose(B, allocation_matrix(model.mounts, x[MODES:MODES + nq], 1),
                               rtol=SAME_ARITHMETIC, atol=1e-12)
    expected = B @ T
    np.testing.assert_allclose(Fc, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    assert np.abs(d.K @ np.concatenate([e, integral])).max() > 1.0  # the gain acts (N)


def test_linearisation_against_closed_forms(reference_data):
    """Key entries of the linearised plant (pipeline.sim.lqr.linearize): with the mass matrix
    M, the generalised-force Jacobian M A restricted to the rigid body holds the pendulum
    stiffness dL/dphi = dM/dtheta = -m g z_G of the weight below the centre of buoyancy
    (body origin) and, at speed V, dZ/dw = q S dc_z/dalpha / V and dM/dw =
    q S l dc_m/dalpha / V (alpha = atan2(w, u)); the added masses on M's diagonal are Lamb's
    k-factors of the prolate spheroid of the hull's length and diameter times rho Vol."""
    from pipeline.fit.aero_table import AeroInterpolant
    from pipeline.sim.lqr import linearize

    vehicle, table, basis = reference_data
    P, _ = build_plant(vehicle, table, basis, PlantOptions())
    nq, _ = sizes(P)
    n = 6 + nq
    V = 5.0
    A, _, zt, _ = linearize(P, V, 0.0)
    M = P.inertia.M
    J = M @ A[n:, :]  # d(generalised force)/dz: rows Fx..N, Q; columns z = [p Theta q v omega qd]
    m, zG, g = P.inertia.m, P.inertia.rG[2], P.gravity.g
    pend = -m * g * zG
    assert zG > 0.1  # the CG below the centre of volume (MODEL.md §1)
    # the trim pitch is small and the modes' share of the weight's moment second order
    assert J[3, 3] == pytest.approx(pend, rel=2e-2)
    # pitch: the aerodynamic moment depends on theta only through alpha at fixed w, which
    # in body axes it does not: the pendulum alone
    assert J[4, 4] == pytest.approx(pend, rel=2e-2)
    # aerodynamic derivatives from the table (cubic interpolant, central difference)
    interp = AeroInterpolant(table, method=table.attrs.get("method", "cubic"))
    h = 1e-3

    def coef(alpha):
        return interp(V, alpha, 0.0)

    alpha_t = math.atan2(zt[n + 2], zt[n])
    dc = (coef(alpha_t + h) - coef(alpha_t - h)) / (2 * h)
    q = 0.5 * P.aero.rho * V * V
    S, lref = P.aero.S, P.aero.l
    cols = {"cz": 2, "cm": 4}
    assert J[2, n + 2] == pytest.approx(q * S * dc[cols["cz"]] / V, rel=2e-2)
    assert J[4, n + 2] == pytest.approx(q * S * lref * dc[cols["cm"]] / V, rel=2e-2)
    # Lamb's k-factors (Lamb, Hydrodynamics §373; Munk) of a prolate spheroid, closed form
    L_h, D_h = vehicle.length_m, vehicle.max_diameter_m
    ecc = math.sqrt(1 - (D_h / L_h) ** 2)
    a0 = 2 * (1 - ecc**2) / ecc**3 * (0.5 * math.log((1 + ecc) / (1 - ecc)) - ecc)
    b0 = 1 / ecc**2 - (1 - ecc**2) / (2 * ecc**3) * math.log((1 + ecc) / (1 - ecc))
    k1, k2 = a0 / (2 - a0), b0 / (2 - b0)
    Ma = basis["added_mass_lamb"].transpose("dof", "dof_b").values
    vol = Ma[0, 0] / (k1 * P.aero.rho)
    # (the fit takes the spheroid of the mesh's volume: its fineness differs from L / D by
    # the surface mesh's discretisation, 2.4e-5 of k2 / k1 measured on the reference)
    assert Ma[1, 1] == pytest.approx(k2 * P.aero.rho * vol, rel=1e-4)
    assert Ma[2, 2] == pytest.approx(k2 * P.aero.rho * vol, rel=1e-4)
    # the plant's mass matrix carries them on top of the rigid body's
    Mrb = basis["M_RB_fe"].transpose("dof", "dof_b").values
    np.testing.assert_allclose(np.diag(M)[:3], np.diag(Mrb)[:3] + np.diag(Ma)[:3], rtol=1e-12)
