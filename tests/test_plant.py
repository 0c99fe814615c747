"""Physics checks of the plant and the sampled-data loop (issue 4 §5)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pipeline.core.geometry import allocation_matrix
from pipeline.core.layout import MODES, QUAT, VEL, n_state
from pipeline.core.parts import sizes
from pipeline.core.rigid import euler_to_quat, quat_to_R
from pipeline.options import AddedMassSource, MassSource, PlantOptions
from pipeline.sim.build import build_plant
from pipeline.sim.forces import thrust_wrench
from pipeline.sim.plant import energy, rhs, rk4_step


@pytest.fixture(scope="module")
def artifacts(reference_data):
    """(Vehicle, aero table, modal basis) of the reference dataset."""
    return reference_data


def _state(P, p=(0, 0, 0), euler=(0, 0, 0), nu=(0,) * 6, q=None, qd=None):
    nq, _ = sizes(P)
    x = np.zeros(n_state(nq))
    x[:3] = p
    x[QUAT:QUAT + 4] = euler_to_quat(*euler)
    x[VEL:VEL + 6] = nu
    if q is not None:
        x[MODES:MODES + nq] = q
    if qd is not None:
        x[MODES + nq:] = qd
    return x


def _integrate(P, x, Tv, t_end, h):
    t = 0.0
    while t < t_end - 1e-12:
        x = rk4_step(P, t, x, Tv, h)
        t += h
    return x


LEGACY = {"mass_model": MassSource.TABLE1, "added_mass_source": AddedMassSource.MANIFEST}
"""The mass model of the first implementation (Table 1's M_RB and M_A, M_re from the
participation factors), for the tests written against its numbers."""


def test_table1_mass_matrix_needs_the_added_mass_on_this_dataset(artifacts):
    """Table 1's Izz is smaller than the FE model's: without M_A the coupling from the
    participation factors makes M_sys indefinite, and the plant says so."""
    from pipeline.errors import ConfigError

    m, table, basis = artifacts
    with pytest.raises(ConfigError, match=r"not positive definite.*mass_model table1"):
        build_plant(m, table, basis, PlantOptions(added_mass=False, **LEGACY))
    # Lamb's added mass at 20 km is 24x smaller than Table 1's: not enough either
    with pytest.raises(ConfigError, match="not positive definite"):
        build_plant(m, table, basis, PlantOptions(mass_model=MassSource.TABLE1,
                                                  added_mass_source=AddedMassSource.LAMB))


@pytest.mark.parametrize("dataset", ["reference", "skyship_b"])
def test_fe_mass_matrix_is_positive_definite_without_added_mass(dataset, reference_data,
                                                                skyship_b_data):
    """MODEL.md §8: M_RB, M_re and M_ee from one mass distribution make M_sys a Gram matrix
    of independent fields, positive definite without any added mass, on both datasets
    (where Table 1's M_RB with the participation factors is indefinite); the plant's
    matrix is the basis's, block by block, and its inverse is its inverse."""
    m, table, basis = {"reference": reference_data, "skyship_b": skyship_b_data}[dataset]
    P, _ = build_plant(m, table, basis, PlantOptions(added_mass=False))
    M = P.inertia.M
    assert np.linalg.eigvalsh(M).min() > 0
    np.testing.assert_array_equal(M[:6, :6], basis["M_RB_fe"].values)
    np.testing.assert_array_equal(M[:6, 6:], basis["M_re_fe"].transpose("dof", "mode").values)
    np.testing.assert_array_equal(M[6:, 6:], basis["M_ee_fe"].values)
    np.testing.assert_allclose(P.inertia.Minv @ M, np.eye(M.shape[0]), atol=1e-9)
    # the same pair of sources in the basis's table of eigenvalues, and the legacy one
    eig = basis["M_sys_eigenvalues"]
    np.testing.assert_allclose(eig.sel(mass_case="fe+none").values, np.linalg.eigvalsh(M),
                               rtol=1e-9, atol=1e-12)
    assert float(eig.sel(mass_case="table1+none").min()) < 0
    # the plant's rigid-body parts are those of M_RB_fe: m, r_G, I_0 and the weight
    Mrb = basis["M_RB_fe"].values
    assert P.inertia.m == Mrb[0, 0]
    np.testing.assert_allclose(np.cross(P.inertia.rG, np.eye(3)).T * P.inertia.m,
                               Mrb[3:, :3], atol=1e-9 * Mrb[0, 0])
    np.testing.assert_array_equal(P.inertia.I0, Mrb[3:, 3:])
    assert P.gravity.W == Mrb[0, 0] * m.atmosphere.gravity_m_s2


def test_added_mass_sources(artifacts):
    """added_mass: lamb puts the basis's Lamb matrix into M_sys, manifest the vehicle's,
    none nothing; the rest of M_sys is the mass source's either way."""
    m, table, basis = artifacts
    Ms = {a: build_plant(m, table, basis, PlantOptions(added_mass_source=a))[0].inertia.M
          for a in AddedMassSource}
    np.testing.assert_allclose(Ms[AddedMassSource.LAMB][:6, :6] - Ms[AddedMassSource.NONE][:6, :6],
                               basis["added_mass_lamb"].values, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(Ms[AddedMassSource.MANIFEST][:6, :6]
                               - Ms[AddedMassSource.NONE][:6, :6], m.added_mass_matrix(),
                               rtol=1e-12, atol=1e-9)
    for a in AddedMassSource:
        np.testing.assert_array_equal(Ms[a][6:], Ms[AddedMassSource.NONE][6:])


def test_energy_conserved_without_thrust_aero_damping(artifacts):
    m, table, basis = artifacts
    P, _ = build_plant(m, table, basis, PlantOptions(aero=False, damping=False,
                                                      added_mass_coriolis=True))
    x0 = _state(P, euler=(0.3, -0.2, 1.0), nu=(1.0, -0.5, 0.3, 0.05, -0.04, 0.08),
                q=0.02 * np.ones(sizes(P)[0]), qd=0.05 * np.ones(sizes(P)[0]))
    n_prop = sizes(P)[1]
    e0 = energy(P, x0)
    x = _integrate(P, x0, np.zeros((n_prop, 2)), 20.0, 0.005)
    scale = abs(e0) + P.gravity.W * 1.0  # J; energy of order W x 1 m
    assert abs(energy(P, x) - e0) / scale < 1e-6
    # and the check can fail: with structural damping on, energy is lost, 50x the tolerance
    Pd, _ = build_plant(m, table, basis, PlantOptions(aero=False, added_mass_coriolis=True))
    xd = _integrate(Pd, x0, np.zeros((n_prop, 2)), 20.0, 0.005)
    assert energy(Pd, xd) < e0 - 50 * 1e-6 * scale


@pytest.mark.parametrize("legacy", [False, True], ids=["fe", "table1"])
def test_trimmed_vehicle_at_rest_stays_at_rest(artifacts, legacy):
    m, table, basis = artifacts
    P, _ = build_plant(m, table, basis, PlantOptions(**(LEGACY if legacy else {})))
    # the CG below the centre of buoyancy: the nodal model's CG is 5e-5 m off the axis
    # of symmetry (its discretisation), so the level attitude is an equilibrium only
    # when the CG is on the vertical through the origin: phi, theta with r_G x e_b = 0
    xg, yg, zg = P.inertia.rG
    theta = np.arctan2(-xg, np.hypot(yg, zg))
    phi = np.arctan2(yg, zg)
    eb = np.array([-np.sin(theta), np.sin(phi) * np.cos(theta), np.cos(phi) * np.cos(theta)])
    # static elastic equilibrium under the gravity/buoyancy distribution difference
    G = P.gravity
    q_s = np.linalg.solve(P.structure.K, G.g * eb @ G.grav_f - G.B * eb @ G.buoy_f)
    x0 = _state(P, p=(1.0, 2.0, 3.0), euler=(phi, theta, 0.7), q=q_s)
    x = _integrate(P, x0, np.zeros((sizes(P)[1], 2)), 60.0, 0.01)
    np.testing.assert_allclose(x[:3], x0[:3], atol=1e-6)
    np.testing.assert_allclose(x[7:13], 0.0, atol=1e-8)
    np.testing.assert_allclose(x[13:], x0[13:], atol=1e-8)
    assert np.abs(q_s).max() > 0  # the offset is real (paper Fig. 10e,f)


def _rigid_rhs(t, y, Mtot, m, rG, I0, W, B, F_body):
    """An independent rigid-body model: Euler angles, Fossen's C_RB, hand-written."""
    _p, th, nu = y[:3], y[3:6], y[6:]
    phi, theta, psi = th
    R = quat_to_R(euler_to_quat(phi, theta, psi))
    T = np.array([[1, np.sin(phi) * np.tan(theta), np.cos(phi) * np.tan(theta)],
                  [0, np.cos(phi), -np.sin(phi)],
                  [0, np.sin(phi) / np.cos(theta), np.cos(phi) / np.cos(theta)]])
    v, w = nu[:3], nu[3:]
    Cnu = np.concatenate([m * (np.cross(w, v) + np.cross(w, np.cross(w, rG))),
                          np.cross(w, I0 @ w) + m * np.cross(rG, np.cross(w, v))])
    g_b = R.T @ np.array([0, 0, 1.0])
    tau = np.concatenate([(W - B) * g_b, np.cross(rG, W * g_b)]) + F_body
    return np.concatenate([R @ v, T @ w, np.linalg.solve(Mtot, tau - Cnu)])


def test_without_modes_equals_independent_rigid_body_model(artifacts):
    m, table, basis = artifacts
    P, _ = build_plant(m, table, basis, PlantOptions(aero=False, elastic=False,
                                                      heaviness_N=150.0))
    Tv = np.array([[60.0, -20.0], [40.0, 10.0], [55.0, 0.0], [30.0, -5.0], [45.0, 25.0],
                   [20.0, 0.0]])
    x0 = _state(P, euler=(0.1, 0.05, 0.4), nu=(2.0, 0.3, -0.1, 0.01, 0.02, -0.03))
    x = _integrate(P, x0, Tv, 30.0, 0.01)
    w, _, _ = thrust_wrench(P, np.zeros(0), Tv)
    y0 = np.concatenate([x0[:3], [0.1, 0.05, 0.4], x0[7:13]])
    inertia = P.inertia
    sol = solve_ivp(_rigid_rhs, (0, 30), y0, rtol=1e-10, atol=1e-10,
                    args=(inertia.M, inertia.m, inertia.rG, inertia.I0, P.gravity.W,
                          P.gravity.B, w))
    y = sol.y[:, -1]
    np.testing.assert_allclose(x[:3], y[:3], atol=1e-5)
    np.testing.assert_allclose(x[7:13], y[6:], atol=1e-7)
    R = quat_to_R(x[3:7])
    R2 = quat_to_R(euler_to_quat(*y[3:6]))
    np.testing.assert_allclose(R, R2, atol=1e-7)


def test_symmetric_commands_give_no_lateral_force(artifacts):
    """Mirror symmetry of the thrust: port/starboard pairs with equal commands give no side
    force, roll or yaw on a hull bent in its plane of symmetry (vertical modes), with
    either thrust model; the paper's model has no side force even under lateral bending
    (its Delta turns the thrust about the mount's y axis only), the full one does."""
    from pipeline.options import ThrustModel

    m, table, basis = artifacts
    rng = np.random.default_rng(0)
    lateral = np.array([str(c).endswith("y") for c in basis["mode"].values])  # q1y, q2y
    for model in (ThrustModel.PAPER, ThrustModel.FULL):
        P, _ = build_plant(m, table, basis, PlantOptions(thrust_model=model))
        nq, n_prop = sizes(P)
        q = rng.normal(0, 0.05, nq)
        Tv = np.zeros((n_prop, 2))
        half = n_prop // 2
        Tv[:half] = rng.uniform(0, 300, (half, 2))
        Tv[half:] = Tv[:half]  # T4..T6 mirror T1..T3 (port/starboard pairs)
        qv = np.where(lateral, 0.0, q)
        w, _, _ = thrust_wrench(P, qv, Tv)
        scale = np.abs(w).max()
        assert abs(w[1]) <= 1e-12 * scale
        assert abs(w[3]) <= 1e-9 * scale and abs(w[5]) <= 1e-9 * scale
        w_lat, _, _ = thrust_wrench(P, q, Tv)
        if model == ThrustModel.PAPER:
            assert w_lat[1] == 0.0
        else:  # lateral bending turns every mount the same way about z: a side force
            assert abs(w_lat[1]) > 1e-6 * scale


def test_allocation_reproduces_an_achievable_wrench(artifacts):
    from pipeline.options import MountShapes

    m, table, basis = artifacts
    # the fit's B0 is the allocation's (allocation_shapes: axis), not the plant's truth
    P, _ = build_plant(m, table, basis, PlantOptions(mount_shapes=MountShapes(
        basis.attrs["allocation_shapes"])))
    nq, n_prop = sizes(P)
    B0 = allocation_matrix(P.mounts, np.zeros(nq), 0)
    np.testing.assert_allclose(B0, basis["B0"].values, atol=1e-9)
    rng = np.random.default_rng(1)
    F = B0 @ rng.normal(0, 100, 2 * n_prop)  # achievable by construction
    np.testing.assert_allclose(B0 @ np.linalg.pinv(B0) @ F, F, atol=1e-8 * np.abs(F).max())
    Bd = allocation_matrix(P.mounts, rng.normal(0, 0.05, nq), 1)
    Fd = Bd @ rng.normal(0, 100, 2 * n_prop)
    np.testing.assert_allclose(Bd @ np.linalg.pinv(Bd) @ Fd, Fd, atol=1e-8 * np.abs(Fd).max())


def test_rk4_loop_matches_tight_solve_ivp(artifacts):
    """The integrator the loop uses against a tight-tolerance reference, same held thrust."""
    m, table, basis = artifacts
    P, _ = build_plant(m, table, basis, PlantOptions())
    Tv = np.array([[120.0, -30.0], [80.0, 40.0], [100.0, 0.0], [90.0, -10.0], [70.0, 50.0],
                   [60.0, 5.0]])
    x0 = _state(P, p=(5, 7, 0), euler=(0.0, 0.02, 0.9), nu=(5.0, 0.1, 0.05, 0.0, 0.001, 0.002))
    x = _integrate(P, x0, Tv, 20.0, 0.01)
    sol = solve_ivp(lambda t, y: rhs(P, t, y, Tv), (0, 20), x0, method="DOP853",
                    rtol=1e-11, atol=1e-12)
    y = sol.y[:, -1]
    np.testing.assert_allclose(x[:3], y[:3], atol=1e-5)
    np.testing.assert_allclose(x[7:13], y[7:13], atol=1e-6)
    np.testing.assert_allclose(x[13:], y[13:], atol=1e-5)


@pytest.mark.parametrize("scale", [0.03, 1.0, 30.0])
def test_stiffness_scale_moves_the_frequencies_by_its_root_and_keeps_the_damping_ratios(
        artifacts, scale):
    """The envelope-pressure study's knob: K times s, so every modal frequency (of the
    structure clamped to its mean axes, K against M_ee) times sqrt(s), at the same
    damping ratios."""
    import scipy.linalg

    m, table, basis = artifacts
    P1 = build_plant(m, table, basis, PlantOptions())[0]
    Ps = build_plant(m, table, basis, PlantOptions(stiffness_scale=scale))[0]
    nq = P1.structure.K.shape[0]
    Mee = P1.inertia.M[6:, 6:]
    w1 = np.sqrt(scipy.linalg.eigh(P1.structure.K, Mee, eigvals_only=True))
    ws = np.sqrt(scipy.linalg.eigh(Ps.structure.K, Mee, eigvals_only=True))
    np.testing.assert_allclose(ws, np.sqrt(scale) * w1, rtol=1e-12)
    diag = np.arange(nq)
    zeta1 = P1.structure.C[diag, diag] / (2 * np.sqrt(P1.structure.K[diag, diag] * Mee[diag, diag]))
    zetas = Ps.structure.C[diag, diag] / (2 * np.sqrt(Ps.structure.K[diag, diag] * Mee[diag, diag]))
    np.testing.assert_allclose(zetas, zeta1, rtol=1e-12)
    np.testing.assert_array_equal(Ps.inertia.M, P1.inertia.M)  # the mass is not touched


def test_reference_speed_scales_the_track_not_its_direction():
    from pipeline.errors import ConfigError
    from pipeline.options import CaseOptions, resolve
    from pipeline.sim.simulate import initial_state

    base = resolve(CaseOptions.from_dict({"controller": "ttc"}), 4)
    fast = resolve(CaseOptions.from_dict({"controller": "ttc", "reference_speed_m_s": 15.0}), 4)
    v0, v1 = np.array(base.reference_velocity_m_s), np.array(fast.reference_velocity_m_s)
    assert np.linalg.norm(v1) == pytest.approx(15.0, rel=1e-14) and fast.speed_m_s == 15.0
    np.testing.assert_allclose(v1 / 15.0, v0 / np.linalg.norm(v0), rtol=1e-14)
    assert fast.psi_ref_rad == pytest.approx(base.psi_ref_rad, abs=1e-15)
    assert initial_state(fast, 4)[VEL] == pytest.approx(15.0)  # on the track at its speed
    with pytest.raises(ConfigError, match="direction"):
        resolve(CaseOptions.from_dict({"reference_velocity_m_s": [0, 0, 0],
                                       "reference_speed_m_s": 3.0}), 4)
