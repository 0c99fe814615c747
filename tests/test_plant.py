"""Physics checks of the plant and the sampled-data loop (issue 4 §5)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from scipy.integrate import solve_ivp

from pipeline.config import AeroOptions, SteadyOptions
from pipeline.fit.modal import ModalBasisOptions
from pipeline.fit.stage import run_aero, run_modal
from pipeline.ingest.stage import run as run_ingest
from pipeline.manifest import load_manifest
from pipeline.sim.control import allocation_matrix
from pipeline.sim.model import PlantOptions, build_plant
from pipeline.sim.plant import energy, rhs, rk4_step, thrust_wrench
from pipeline.sim.rigid import euler_to_quat, quat_to_R

from conftest import REPO

REF = REPO / "data" / "raw" / "reference"


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory):
    root = tmp_path_factory.mktemp("ref")
    run_ingest(REF, root / "ingest")
    run_aero(root / "ingest", root / "fit", SteadyOptions(), AeroOptions(), dataset_dir=REF)
    run_modal(root / "ingest", root / "fit", ModalBasisOptions())
    m = load_manifest(REF)
    table = xr.open_dataset(root / "fit" / "aero_table.nc").load()
    basis = xr.open_dataset(root / "fit" / "modal_basis.nc").load()
    return m, table, basis


def _state(P, p=(0, 0, 0), euler=(0, 0, 0), nu=(0,) * 6, q=None, qd=None):
    x = np.zeros(13 + 2 * P.nq)
    x[:3] = p
    x[3:7] = euler_to_quat(*euler)
    x[7:13] = nu
    if q is not None:
        x[13:13 + P.nq] = q
    if qd is not None:
        x[13 + P.nq:] = qd
    return x


def _integrate(P, x, Tv, t_end, h):
    t = 0.0
    while t < t_end - 1e-12:
        x = rk4_step(P, t, x, Tv, h)
        t += h
    return x


def test_mass_matrix_needs_the_added_mass_on_this_dataset(artifacts):
    """Table 1's Izz is smaller than the FE model's: without M_A the coupling from the
    participation factors makes M_sys indefinite, and the plant says so."""
    from pipeline.errors import ConfigError

    m, table, basis = artifacts
    with pytest.raises(ConfigError, match="not positive definite"):
        build_plant(m, table, basis, PlantOptions(added_mass=False))


def test_energy_conserved_without_thrust_aero_damping(artifacts):
    m, table, basis = artifacts
    P, _ = build_plant(m, table, basis, PlantOptions(aero=False, damping=False,
                                                      added_mass_coriolis=True))
    x0 = _state(P, euler=(0.3, -0.2, 1.0), nu=(1.0, -0.5, 0.3, 0.05, -0.04, 0.08),
                q=0.02 * np.ones(P.nq), qd=0.05 * np.ones(P.nq))
    e0 = energy(P, x0)
    x = _integrate(P, x0, np.zeros((6, 2)), 20.0, 0.005)
    scale = abs(e0) + P.W * 1.0  # J; energy of order W x 1 m
    assert abs(energy(P, x) - e0) / scale < 1e-6
    # and the check can fail: with structural damping on, energy is lost, 50x the tolerance
    Pd, _ = build_plant(m, table, basis, PlantOptions(aero=False, added_mass_coriolis=True))
    xd = _integrate(Pd, x0, np.zeros((6, 2)), 20.0, 0.005)
    assert energy(Pd, xd) < e0 - 50 * 1e-6 * scale


def test_trimmed_vehicle_at_rest_stays_at_rest(artifacts):
    m, table, basis = artifacts
    P, _ = build_plant(m, table, basis, PlantOptions())
    # static elastic equilibrium under the gravity/buoyancy distribution difference
    eb = np.array([0.0, 0.0, 1.0])
    q_s = np.linalg.solve(P.K, P.g * eb @ P.grav_f - P.Bf * eb @ P.buoy_f)
    x0 = _state(P, p=(1.0, 2.0, 3.0), euler=(0.0, 0.0, 0.7), q=q_s)
    x = _integrate(P, x0, np.zeros((6, 2)), 60.0, 0.01)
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
    w, _, _ = thrust_wrench(P, np.zeros(0), Tv, 0)
    y0 = np.concatenate([x0[:3], [0.1, 0.05, 0.4], x0[7:13]])
    sol = solve_ivp(_rigid_rhs, (0, 30), y0, rtol=1e-10, atol=1e-10,
                    args=(P.M, P.m, P.rG, P.I0, P.W, P.Bf, w))
    y = sol.y[:, -1]
    np.testing.assert_allclose(x[:3], y[:3], atol=1e-5)
    np.testing.assert_allclose(x[7:13], y[6:], atol=1e-7)
    R = quat_to_R(x[3:7])
    R2 = quat_to_R(euler_to_quat(*y[3:6]))
    np.testing.assert_allclose(R, R2, atol=1e-7)


def test_symmetric_commands_give_no_lateral_force(artifacts):
    m, table, basis = artifacts
    P, _ = build_plant(m, table, basis, PlantOptions())
    rng = np.random.default_rng(0)
    q = rng.normal(0, 0.05, P.nq)
    Tv = np.zeros((6, 2))
    Tv[:3] = rng.uniform(0, 300, (3, 2))
    Tv[3:] = Tv[:3]  # T4..T6 mirror T1..T3 (port/starboard pairs)
    w, _, _ = thrust_wrench(P, q, Tv, 0)
    assert w[1] == 0.0
    w0, _, _ = thrust_wrench(P, np.zeros(P.nq), Tv, 0)
    assert abs(w0[3]) < 1e-9 and abs(w0[5]) < 1e-9  # no roll or yaw undeformed


def test_allocation_reproduces_an_achievable_wrench(artifacts):
    m, table, basis = artifacts
    P, _ = build_plant(m, table, basis, PlantOptions())
    B0 = allocation_matrix(P, np.zeros(P.nq), 0)
    np.testing.assert_allclose(B0, basis["B0"].values, atol=1e-9)
    rng = np.random.default_rng(1)
    F = B0 @ rng.normal(0, 100, 12)  # achievable by construction
    np.testing.assert_allclose(B0 @ np.linalg.pinv(B0) @ F, F, atol=1e-8 * np.abs(F).max())
    Bd = allocation_matrix(P, rng.normal(0, 0.05, P.nq), 1)
    Fd = Bd @ rng.normal(0, 100, 12)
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
