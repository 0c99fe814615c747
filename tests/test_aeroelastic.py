"""The quasi-steady aeroelastic coupling, divergence and flutter (issue 28 §3-4;
pipeline/strip.py, pipeline/analysis/aeroelastic.py): the strip model against slender-body
theory's closed forms, the sweep against analytic one- and two-mode crossings, the
calibration against the dataset's table, and the compiled plant's coupling against the
analysis's matrices."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from pipeline.analysis.aeroelastic import (
    aeroelastic,
    coupling_matrix,
    static_divergence,
    sweep,
    system_matrix,
)
from pipeline.errors import ConfigError
from pipeline.options import CaseOptions
from pipeline.strip import Hull, factor_profile, generalized_forces, model_of, rigid_slopes

A, B = 25.0, 5.0  # a prolate spheroid's semi-axes (m): the reference hull's length, radius


def spheroid(n: int = 401, modes=None) -> Hull:
    """A prolate spheroid on n stations, S = pi B^2 (1 - (x/A)^2); ``modes``: functions
    (phi(x), phi'(x)) of the vertical axis shapes (none lateral)."""
    x = np.linspace(-A, A, n)
    S = math.pi * B * B * (1 - (x / A) ** 2)
    modes = modes or [(lambda x: 0 * x, lambda x: 0 * x)]
    phi = np.column_stack([f(x) for f, _ in modes])
    slope = np.column_stack([d(x) for _, d in modes])
    return Hull(x=x, S=S, phi={"y": np.zeros_like(phi), "z": phi},
                slope={"y": np.zeros_like(slope), "z": slope})


def test_undeformed_spheroid_gives_munks_moment_and_no_lift():
    """Munk (1924): a closed body of revolution in potential flow carries no net lift and
    the moment 2 q alpha (k2 - k1) Vol (nose up for positive incidence)."""
    h = spheroid()
    k = 0.8
    F, M = rigid_slopes(h, factor_profile(h, k, k))
    vol = 4 / 3 * math.pi * A * B * B
    assert abs(F) < 1e-3 * 2 * k * math.pi * B * B
    assert M == pytest.approx(2 * k * vol, rel=1e-3)


def test_nose_only_lift_is_twice_the_largest_section():
    """Hopkins (1951) / Jorgensen: the potential crossflow lift acting on the nose only
    (lost aft of the largest section) is 2 q alpha k S_max, upward (body z negative)."""
    h = spheroid()
    k = 0.8
    F, _ = rigid_slopes(h, factor_profile(h, k, 0.0))
    assert F == pytest.approx(-2 * k * math.pi * B * B, rel=1e-3)


def _bending(x):
    """A smooth free-free-like shape and its slope (kg^-1/2 m per unit coordinate)."""
    c = math.pi / (2 * A)
    return 0.02 * np.cos(2 * c * x), -0.04 * c * np.sin(2 * c * x)


def test_uniform_munk_stiffness_is_the_slope_energy_integral():
    """With g uniform and S = 0 at both ends, A_s = 2 g int S phi'^2 dx (integration by
    parts of -2 g int phi (S phi')' dx): destabilising, and the quasi-steady damping
    matrix is antisymmetric (gyroscopic: no dissipation from a closed body's potential
    flow)."""
    k = 0.8
    h = spheroid(modes=[(lambda x: _bending(x)[0], lambda x: _bending(x)[1]),
                        (lambda x: 0.01 * x / A, lambda x: 0.01 / A + 0 * x)])
    gen = generalized_forces(h, {p: factor_profile(h, k, k) for p in ("y", "z")})
    exact = 2 * k * quad(lambda x: math.pi * B * B * (1 - (x / A) ** 2)
                         * _bending(np.array([x]))[1][0] ** 2, -A, A)[0]
    assert gen.A_s[0, 0] == pytest.approx(exact, rel=2e-3)
    assert gen.A_s[0, 0] > 0
    assert np.allclose(gen.A_d, -gen.A_d.T, atol=1e-3 * np.abs(gen.A_d).max())


def test_one_mode_divergence_is_stiffness_over_aerodynamic_stiffness():
    """One mode: M q'' + C q' + (K - q A_s) q = 0 diverges at exactly q_D = K / A_s,
    whatever its damping; the sweep's bisection finds it to 1e-5."""
    M, K, C = np.eye(1), np.array([[21.8]]), np.array([[0.19]])
    A_s, A_d = np.array([[0.0123]]), np.array([[-1e-4]])
    q_D = 21.8 / 0.0123
    res = sweep(M, C, K, A_s, A_d, rho=0.0889, q_max=3 * q_D)
    assert res["divergence"].status == "found"
    assert res["divergence"].q_Pa == pytest.approx(q_D, rel=1e-5)
    assert res["divergence"].speed_m_s == pytest.approx(math.sqrt(2 * q_D / 0.0889), rel=1e-5)
    assert static_divergence(K, A_s) == pytest.approx(q_D, rel=1e-9)
    assert res["flutter"].status == "none below q_max"


def test_two_mode_circulatory_coupling_flutters_where_the_frequencies_merge():
    """K = diag(1, 4), A_s = [[0, a], [-a, 0]] (a circulatory, non-conservative load):
    the undamped frequencies omega^2 = 2.5 +- sqrt(2.25 - (q a)^2) merge at q a = 1.5 and
    a pair leaves into the right half plane there (flutter at omega^2 = 2.5); light damping
    equal on both modes moves it a little later (unequal damping can lower it: Ziegler's
    paradox, measured here at 141 instead of 150 with zeta = 0.002 on each mode). No
    divergence: det(K - q A_s) = 4 + (q a)^2 > 0."""
    a = 0.01
    M, K = np.eye(2), np.diag([1.0, 4.0])
    C = 0.004 * np.eye(2)
    A_s = np.array([[0.0, a], [-a, 0.0]])
    res = sweep(M, C, K, A_s, np.zeros((2, 2)), rho=1.0, q_max=1000.0)
    f = res["flutter"]
    assert f.status == "found"
    assert 1.5 / a <= f.q_Pa <= 1.05 * 1.5 / a
    assert f.frequency_hz == pytest.approx(math.sqrt(2.5) / (2 * math.pi), rel=0.05)
    assert res["divergence"].status == "none below q_max"
    assert math.isnan(static_divergence(K, A_s))


def test_at_zero_q_the_eigenvalues_are_the_structures_and_the_terms_scale_with_q():
    """q = 0: the roots -zeta omega +- i omega sqrt(1 - zeta^2); the stiffness block changes
    in proportion to q, the damping block to q / V = sqrt(rho q / 2)."""
    w, z = np.array([4.6, 15.0]), 0.02
    M, K, C = np.eye(2), np.diag(w ** 2), np.diag(2 * z * w)
    A_s = np.array([[1e-3, 2e-4], [3e-4, 3e-2]])
    A_d = np.array([[-5e-6, 1e-5], [-1e-5, -3e-4]])
    lam = np.sort_complex(np.linalg.eigvals(system_matrix(M, C, K, A_s, A_d, 0.0, 0.09)))
    want = np.sort_complex(np.concatenate([-z * w + 1j * w * math.sqrt(1 - z * z),
                                           -z * w - 1j * w * math.sqrt(1 - z * z)]))
    assert np.allclose(lam, want, rtol=1e-12)
    S0, S1, S4 = (system_matrix(M, C, K, A_s, A_d, q, 0.09) for q in (0.0, 100.0, 400.0))
    assert np.allclose((S4 - S0)[2:, :2], 4 * (S1 - S0)[2:, :2], rtol=1e-12)
    assert np.allclose((S4 - S0)[2:, 2:], 2 * (S1 - S0)[2:, 2:], rtol=1e-12)


@pytest.mark.parametrize("scale", [1e-160, 1e160])
def test_the_crossing_does_not_depend_on_the_units_of_the_modal_coordinates(scale):
    """M, C, K, A_s, A_d all times one factor (a modal coordinate in other units): the
    same divergence dynamic pressure, finite at 1e-160 and 1e160."""
    M, K, C = np.eye(1), np.array([[21.8]]), np.array([[0.19]])
    A_s, A_d = np.array([[0.0123]]), np.array([[-1e-4]])
    base = sweep(M, C, K, A_s, A_d, 0.0889, 5000.0)["divergence"].q_Pa
    got = sweep(scale * M, scale * C, scale * K, scale * A_s, scale * A_d, 0.0889,
                5000.0)["divergence"].q_Pa
    assert math.isfinite(got) and got == pytest.approx(base, rel=1e-5)


def test_no_crossing_and_no_stiffness_are_reported_not_raised():
    M, K, C = np.eye(1), np.array([[21.8]]), np.array([[0.19]])
    res = sweep(M, C, K, np.array([[0.0123]]), np.zeros((1, 1)), 0.0889, 100.0)
    assert {c.status for c in res.values()} == {"none below q_max"}
    res = sweep(M, np.zeros((1, 1)), np.zeros((1, 1)), np.array([[0.0123]]),
                np.zeros((1, 1)), 0.0889, 100.0)
    assert all(c.status.startswith("not stable at q = 0") for c in res.values())


def test_bad_inputs_say_what_was_expected():
    x = np.linspace(-1, 1, 5)
    z = np.zeros((5, 1))
    with pytest.raises(ValueError, match="station_x must increase"):
        Hull(x=x[::-1], S=np.ones(5), phi={"y": z, "z": z}, slope={"y": z, "z": z})
    with pytest.raises(ValueError, match="section_area"):
        Hull(x=x, S=-np.ones(5), phi={"y": z, "z": z}, slope={"y": z, "z": z})
    with pytest.raises(ValueError, match="density"):
        sweep(np.eye(1), np.eye(1), np.eye(1), np.eye(1), np.eye(1), 0.0, 10.0)
    with pytest.raises(ConfigError, match="aeroelastic"):
        CaseOptions.from_dict({"aeroelastic": {"couplng": True}}, where="cases.x")


@pytest.fixture(scope="module", params=["reference", "skyship_b", "lowalt_a"])
def dataset(request):
    return request.param, request.getfixturevalue(f"{request.param}_data")


def test_the_undeformed_strip_model_reproduces_the_tables_rigid_slopes(dataset):
    """The calibrated strip model's force and moment slopes are the table's (FSI) within
    5 % at every speed of both planes (measured: at most 3.7 %, lowalt_a), and the nose
    factor is slender-body theory's k2 - k1 within 25 % (measured 0.90 to 1.00 times it)."""
    name, (_, table, basis) = dataset
    _, cal, _ = model_of(basis, table)
    for p in ("y", "z"):
        assert cal.residual[p] < 0.05, (name, p, cal.residual[p])
        assert 0.75 < cal.g_fore[p] / cal.munk_k < 1.25, (name, p)
        assert np.all(np.sign(cal.model[p]) == np.sign(cal.targets[p])), (name, p)


def test_the_compiled_plants_coupling_is_the_analysiss_matrix(reference_data):
    """With ``aeroelastic: {coupling: true}`` the plant's Jacobian (central differences of
    the compiled right-hand side) changes by exactly the analysis's dA (about 1e-11 of it
    measured, at 5 and 40 m/s); with the option off the plant is built as before (the
    flag off, zero matrices)."""
    from pipeline.analysis import model as mdl

    vehicle, table, basis = reference_data
    _, _, gen = model_of(basis, table)
    case = {"controller": "lqr", "reference_speed_m_s": 5.0}
    co = CaseOptions.from_dict(case)
    con = CaseOptions.from_dict({**case, "aeroelastic": {"coupling": True}})
    cache: dict = {}
    for v in (5.0, 40.0):
        op = mdl.operating_point(vehicle, table, basis, co, v, "redesign", cache)
        op2 = mdl.operating_point(vehicle, table, basis, con, v, "redesign", cache)
        assert op.plant.aero.ae_on == 0 and not np.any(op.plant.aero.ae_Fs)
        assert op2.plant.aero.ae_on == 1
        A1 = mdl.plant_jacobians(op, op.x_trim, op.T_trim, 1e-6)[0]
        A2 = mdl.plant_jacobians(op2, op.x_trim, op.T_trim, 1e-6)[0]
        dA = coupling_matrix(op, gen, vehicle.atmosphere.density_kg_m3, op.x_trim)
        assert np.abs(dA).max() > 0
        assert np.abs(A2 - A1 - dA).max() < 1e-6 * np.abs(dA).max()


def test_the_table_names_divergence_and_flutter_and_says_none_honestly(reference_data):
    """analysis/aeroelastic.parquet's frame: the restrained modes' row and one per
    controller, the searched range, and at 20 km no restrained crossing below Mach 0.3
    (the stiff envelope's divergence, det(K - q A_s) = 0, lies far above it)."""
    vehicle, table, basis = reference_data
    df, _ = aeroelastic(vehicle, table, basis,
                        {"sec_lqr": {"controller": "lqr", "reference_speed_m_s": 5.0}},
                        [2.0, 5.0], 0.3, 1e-3, check=False)
    assert {"divergence_q_Pa", "divergence_speed_m_s", "flutter_q_Pa", "flutter_speed_m_s",
            "flutter_frequency_hz", "searched_q_max_Pa", "status"} <= set(df.columns)
    assert list(df.controller) == ["open_loop", "lqr"]
    r = df.iloc[0]
    assert r.analysis == "restrained_modes" and r.status == "none below q_max"
    assert r.searched_q_max_Pa == pytest.approx(
        0.5 * vehicle.atmosphere.density_kg_m3 * (0.3 * math.sqrt(1.4 * 287.05 * 216.65)) ** 2,
        rel=1e-3)
    assert r.divergence_q_static_Pa > r.searched_q_max_Pa
    assert r.altitude_m == 20000.0 and r.density_kg_m3 == vehicle.atmosphere.density_kg_m3
    assert df.iloc[1].searched_speed_max_m_s > 5.0


def test_a_basis_without_hull_stations_names_the_file_and_the_variable(reference_data):
    from pipeline.errors import InputError

    _, table, basis = reference_data
    with pytest.raises(InputError, match=r"fit/modal_basis.nc.*slope_station.*rerun the fit"):
        model_of(basis.drop_vars("slope_station"), table)
    with pytest.raises(InputError, match=r"fit/aero_table.nc.*cm"):
        model_of(basis, table.drop_vars("cm"))


def test_the_stage_writes_the_table_with_its_provenance(reference_processed, tmp_path):
    """``python -m pipeline aeroelastic`` (the rule's command): the parquet with the
    restrained row and a row per controller, the inputs recorded; the nonlinear check
    switched off by the analysis option."""
    import json

    import pandas as pd

    from pipeline.__main__ import main
    from pipeline.io import read_parquet_meta

    out = tmp_path / "analysis" / "aeroelastic.parquet"
    cases = {"sec_lqr": {"controller": "lqr", "reference_speed_m_s": 5.0},
             "open_loop_low": {"controller": "open_loop", "initial_speed_m_s": 5.0}}
    rc = main(["aeroelastic", "--ingest-dir", str(reference_processed / "ingest"),
               "--fit-dir", str(reference_processed / "fit"), "--cases", json.dumps(cases),
               "--options", json.dumps({"speeds_m_s": [5.0],
                                        "aeroelastic_nonlinear_check": False}),
               "--out", str(out)])
    assert rc == 0
    df = pd.read_parquet(out)
    assert sorted(df.controller) == ["lqr", "open_loop", "open_loop"]
    assert df.nonlinear_check.str.startswith("not run").all()
    meta = read_parquet_meta(out)
    assert meta["stage"] == "analysis" and meta["cases"] == sorted(cases)


def test_the_kernels_branch_is_off_unless_the_flag_says_on(reference_data):
    """The compiled right-hand side ignores the coupling's matrices while ae_on is 0 (the
    default: bit for bit), and with the flag on and zero matrices it is bit for bit the
    same as off; at zero airspeed the coupled kernel adds nothing (the V > 0 guard)."""
    from pipeline.sim.build import build_plant, with_coupling
    from pipeline.sim.plant import rhs

    vehicle, table, basis = reference_data
    plant, _ = build_plant(vehicle, table, basis)
    on = with_coupling(plant, basis, table)
    n = on.aero.ae_Fs.shape[0]
    rng = np.random.default_rng(28)
    x = np.zeros(13 + 2 * (n - 6))
    x[3] = 1.0  # unit quaternion
    x[7:10] = [5.0, 0.1, 0.2]
    x[13:] = 0.01 * rng.standard_normal(2 * (n - 6))
    Tv = np.column_stack([np.full(6, 50.0), np.zeros(6)])
    off = rhs(plant, 0.0, x, Tv)
    ignored = plant._replace(aero=on.aero._replace(ae_on=0))
    zero = plant._replace(aero=on.aero._replace(ae_Fs=0 * on.aero.ae_Fs,
                                                ae_Fd=0 * on.aero.ae_Fd))
    assert np.array_equal(rhs(ignored, 0.0, x, Tv), off)
    assert np.array_equal(rhs(zero, 0.0, x, Tv), off)
    assert not np.array_equal(rhs(on, 0.0, x, Tv), off)
    x0 = x.copy()
    x0[7:10] = 0.0
    assert np.array_equal(rhs(on, 0.0, x0, Tv), rhs(plant, 0.0, x0, Tv))
