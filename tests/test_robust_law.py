"""The robust servo-elastic law (issue 24 §3-4; pipeline/sim/lqr.py, docs/simulation.md
"The robust servo-elastic law"): the two-time-scale design, thruster biasing in the
allocation's null space, the vectoring weight, and what they do from starts the designed
LQR (``sec_lqr``) loses.

Physics checks: the singular-perturbation reduction against a system whose quasi-static
reduction is known in closed form, and its error shrinking in proportion to the time-scale
ratio (convergence under refinement); the bias produces no wrench in the model (its
residual at machine precision relative to the bias, at 1e-160 and 1e160 scales too); the
ablation: the same start, the same plant, the full-model design loses the track and the
residualised one holds it (the mechanism, not a tuned outcome).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.errors import ConfigError
from pipeline.options import CaseOptions, LQRWeights, resolve
from pipeline.sim.lqr import null_space_bias, residualize, vectoring_weight

ROBUST = {"controller": "lqr", "allocation": "direct", "feedforward": "keep_restoring",
          "lqr": {"design_model": "residualized", "thrust_bias": 0.5, "clip_mode": "channel",
                  "position_m": 2.0, "rate_rad_s": 0.1, "integral_time_s": 15.0,
                  "integral_clip": 10.0},
          "actuators": {"mu_rate_max_deg_s": 20.0, "thrust_time_constant_s": 0.25}}
"""config.yaml's sec_robust (tested equal below)."""


def test_the_shipped_case_is_the_one_tested_here():
    import yaml

    from conftest import REPO

    cases = yaml.safe_load((REPO / "config.yaml").read_text())["cases"]
    assert cases["sec_robust"] == ROBUST
    rest = dict(cases["sec_robust_rest"])
    assert rest.pop("initial") == "rest" and rest.pop("duration_s") == 500.0
    assert rest.pop("guidance") == {"type": "line_of_sight"}
    assert rest == ROBUST


# ---------------------------------------------------------------------------- residualize
def _two_scale(eps: float):
    """A slow mass on a soft spring carrying a stiff fast mode (1/eps faster):
    x = [y, y', q, q'], y'' = -y + q - 0.1 y' + u, eps^2 q'' = -(q - 0.5 y) - eps q';
    quasi-statically q = 0.5 y, so y'' = -0.5 y - 0.1 y' + u exactly."""
    A = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-1.0, -0.1, 1.0, 0.0],
                  [0.0, 0.0, 0.0, 1.0],
                  [0.5 / eps**2, 0.0, -1.0 / eps**2, -1.0 / eps]])
    B = np.array([[0.0], [1.0], [0.0], [0.0]])
    return A, B


def test_residualize_gives_the_quasi_static_reduction_of_a_two_scale_system():
    A, B = _two_scale(0.01)
    Ar, Br, slow = residualize(A, B, np.array([2, 3]))
    assert list(slow) == [0, 1]
    np.testing.assert_allclose(Ar, [[0.0, 1.0], [-0.5, -0.1]], atol=1e-12)
    np.testing.assert_allclose(Br, [[0.0], [1.0]], atol=1e-12)


def test_the_full_systems_slow_eigenvalues_converge_on_the_residualized_ones():
    """Singular perturbation: the slow eigenvalues of the full system approach those of the
    reduced one as the fast mode stiffens, the error shrinking with the scale ratio
    (Kokotovic et al.: O(eps) here, the fast mode's damping 1/eps)."""
    errs = []
    for eps in (0.1, 0.03, 0.01, 0.003):
        A, B = _two_scale(eps)
        Ar, _, _ = residualize(A, B, np.array([2, 3]))
        slow_full = sorted(np.linalg.eigvals(A), key=abs)[:2]
        slow_red = sorted(np.linalg.eigvals(Ar), key=lambda z: z.imag)
        slow_full = sorted(slow_full, key=lambda z: z.imag)
        errs.append(max(abs(a - b) for a, b in zip(slow_full, slow_red)))
    ratios = [errs[i] / errs[i + 1] for i in range(3)]
    assert errs[-1] < 1e-2
    for r, k in zip(ratios, (0.1 / 0.03, 0.03 / 0.01, 0.01 / 0.003)):
        assert r > 0.7 * k, (errs, ratios)  # first order in eps (measured 0.98-1.0 x k)


# ---------------------------------------------------------------------- null-space bias
def _symmetric_allocation(scale: float = 1.0) -> np.ndarray:
    """The 6 rigid rows of four propellers at (+-10, +-5, 0) thrusting in their x-z
    planes: columns [T_x of each, then T_z of each]."""
    pos = np.array([[10.0, 5.0, 0.0], [10.0, -5.0, 0.0], [-10.0, 5.0, 0.0],
                    [-10.0, -5.0, 0.0]])
    B = np.zeros((6, 8))
    for i, r in enumerate(pos):
        for k, d in ((i, np.array([1.0, 0.0, 0.0])), (4 + i, np.array([0.0, 0.0, 1.0]))):
            B[:3, k] = d
            B[3:, k] = np.cross(r, d)
    return B * scale


@pytest.mark.parametrize("scale", [1.0, 1e-160, 1e160])
def test_the_bias_is_in_the_null_space_and_as_even_as_it_allows(scale):
    B = _symmetric_allocation(scale)
    T, ratio = null_space_bias(B, 250.0)
    mag = np.hypot(T[:4], T[4:])
    assert np.max(mag) == pytest.approx(250.0, rel=1e-12)
    # no force, no moment: the residual at rounding level of the largest column's wrench
    assert np.max(np.abs(B @ T)) <= 1e-10 * 250.0 * np.max(np.abs(B))
    # four propellers at the corners of a rectangle: an even pattern exists (e.g. the
    # front pair forward, the rear pair back, and the vertical twin), and is found
    assert ratio == pytest.approx(1.0, abs=1e-6)
    assert np.min(mag) == pytest.approx(250.0, rel=1e-6)


def test_the_bias_is_refused_when_the_allocation_has_no_null_space():
    B = np.eye(6)
    with pytest.raises(ValueError, match="no null space"):
        null_space_bias(B, 100.0)
    # a null space that leaves a propeller idle: two propellers (columns T1x, T2x, T1z,
    # T2z), rows that see the first one's two components alone
    B = np.zeros((2, 4))
    B[0, 0], B[1, 2] = 1.0, 1.0
    with pytest.raises(ValueError, match="moves every propeller"):
        null_space_bias(B, 100.0)


def test_the_vectoring_weight_penalises_the_thrust_square_to_the_bias():
    bias = np.array([3.0, 0.0, 4.0, -1.0])  # propeller 1 (3, 4), propeller 2 (0, -1)
    R = vectoring_weight(bias, 100.0, 0.2)
    assert np.allclose(R, R.T) and np.all(np.linalg.eigvalsh(R) > 0)
    along = np.array([0.6, 0.0, 0.8, 0.0])  # propeller 1 along its bias
    square = np.array([-0.8, 0.0, 0.6, 0.0])  # turned a right angle from it
    assert along @ R @ along == pytest.approx(1.0 / 100.0**2)
    assert square @ R @ square == pytest.approx(1.0 / 20.0**2)
    np.testing.assert_allclose(vectoring_weight(bias, 100.0, 1.0), np.eye(4) / 100.0**2,
                               rtol=1e-12, atol=1e-16)


# ------------------------------------------------------------------------------- options
@pytest.mark.parametrize("lqr,key", [
    ({"design_model": "reduced"}, "cases.lqr.design_model"),
    ({"thrust_bias": 1.0}, "cases.lqr.thrust_bias"),
    ({"thrust_bias": -0.1}, "cases.lqr.thrust_bias"),
    ({"vectoring_horizon_s": 0.0}, "cases.lqr.vectoring_horizon_s"),
    ({"integral_clip": 0.0}, "cases.lqr.integral_clip"),
])
def test_bad_robust_options_are_refused_naming_the_key(lqr, key):
    with pytest.raises(ConfigError) as e:
        resolve(CaseOptions.from_dict({"controller": "lqr", "lqr": lqr}), 4)
    assert e.value.column == key


def test_the_residualized_mpc_refuses_a_weight_on_states_it_does_not_have():
    """The residualised prediction has no modal states: a mount-displacement weight on
    them is refused naming the key; without it the same options resolve."""
    case = {"controller": "mpc", "lqr": {"design_model": "residualized", "thrust_bias": 0.5}}
    assert resolve(CaseOptions.from_dict(case), 4).lqr.design_model == "residualized"
    with pytest.raises(ConfigError) as e:
        resolve(CaseOptions.from_dict({**case, "mpc": {"mount_displacement_m": 0.05}}), 4)
    assert e.value.column == "cases.mpc.mount_displacement_m"


def test_the_defaults_are_todays_design():
    w = LQRWeights()
    assert (w.design_model, w.thrust_bias) == ("full", 0.0)


# ------------------------------------------------------------------ the designed law
def _design(data, case):
    from pipeline.sim.simulate import prepare

    v, t, b = data
    return prepare(v, t, b, CaseOptions.from_dict({"outside_table": "flag", **case}))


def test_the_residualized_design_gives_the_modes_no_gain_and_biases_in_the_null_space(
        reference_data):
    s = _design(reference_data, ROBUST)
    d = s.design
    nq = s.plant.structure.K.shape[0]
    n = d.A.shape[0] // 2
    modal = np.r_[6:6 + nq, n + 6:n + 6 + nq]
    assert d.design_model == "residualized" and np.all(d.K[:, modal] == 0.0)
    assert np.max(d.closed_loop_eigs.real) < 0 and d.spillover_max_real < 0
    # the bias: no acceleration of the model (rigid and modal rows), the largest at half
    # f_max, none idle
    f_max = reference_data[0].thrust_limits.f_max_N
    acc = d.B @ d.bias
    assert np.max(np.abs(acc)) <= 1e-9 * np.max(np.abs(d.B)) * f_max
    n_prop = d.bias.size // 2
    mag = np.hypot(d.bias[:n_prop], d.bias[n_prop:])
    assert np.max(mag) == pytest.approx(0.5 * f_max) and d.bias_ratio > 0.3


def _starts(v, t, b, cases):
    from pipeline.sim.batch import run_batch

    opts = [CaseOptions.from_dict({"outside_table": "flag", "duration_s": 300.0, **c})
            for c in cases]
    return run_batch(v, t, b, opts, [f"c{i}" for i in range(len(opts))], threads=2)


def test_the_issues_starts_lost_by_the_designed_lqr_are_held_by_the_robust_law(
        reference_data):
    """The issue's measurements on the reference: sec_lqr loses the track from a 2 deg
    heading offset and from a 1 m lateral offset; the robust law, with the slower
    actuators on top, holds both and the box's corner (5 deg, 5 m, 2 m, 5 deg)."""
    v, t, b = reference_data
    lqr = {"controller": "lqr", "allocation": "constrained", "feedforward": "keep_restoring"}
    lat = [-0.8, 0.6, 0.0]  # square to the track (3, 4, 0)
    starts = [{"initial_rotation_rad": [0, 0, math.radians(2.0)]},
              {"initial_offset_m": lat},
              {"initial_rotation_rad": [0, 0, math.radians(5.0)],
               "initial_offset_m": [5 * lat[0], 5 * lat[1], 2.0],
               "initial_sideslip_rad": math.radians(5.0)}]
    df = _starts(v, t, b, [{**lqr, **s} for s in starts[:2]]
                 + [{**ROBUST, **s} for s in starts])
    rms = df["rms_position_error_last100s_m"].to_numpy()
    assert np.all(rms[:2] > 10.0), rms  # lost (measured 500-530 m)
    assert np.all(df["status"].to_numpy()[2:] == "ok")
    assert np.all(rms[2:] < 1.0), rms  # held (measured below 0.1 m)


@pytest.mark.parametrize("which", ["skyship_b", "lowalt_a"])
def test_the_robust_law_holds_the_box_corner_on_the_other_datasets(which, request):
    v, t, b = request.getfixturevalue(f"{which}_data")
    lat = [-0.8, 0.6, 0.0]
    corners = [{"initial_rotation_rad": [0, 0, math.radians(sp * 5.0)],
                "initial_offset_m": [sl * 5 * lat[0], sl * 5 * lat[1], 2.0 * sl],
                "initial_sideslip_rad": math.radians(sb * 5.0)}
               for sp, sl, sb in ((1, 1, 1), (-1, 1, -1), (1, -1, -1))]
    df = _starts(v, t, b, [{**ROBUST, **c} for c in corners])
    assert np.all(df["status"] == "ok")
    assert np.all(df["rms_position_error_last100s_m"] < 1.0), df[
        "rms_position_error_last100s_m"].tolist()
    assert np.all(df["saturation_fraction"] < 0.25)


def test_the_robust_law_holds_a_drawn_vehicle_of_another_size_and_propeller_count(tmp_path):
    """The generator's vehicle of seed 3 (40 m, 8 propellers of 220 N, 1 km; the shipped
    ones are 50-56 m with 6): four corners of the box."""
    from airship_datasets.vehicles import describe, draw, write
    from pipeline.fit.modal import build_modal_basis
    from pipeline.fit.stage import aero_table
    from pipeline.ingest.stage import ingest
    from pipeline.options import AeroOptions, ModalBasisOptions, SteadyOptions

    spec = draw(3, small=True)
    assert len(spec.propellers) == 8, describe(spec)
    root = write(spec, tmp_path / spec.name)
    res = ingest(root)
    basis = build_modal_basis(res.mode_shapes, res.modes, res.vehicle, ModalBasisOptions())
    _, _, table = aero_table(res.coefficient_histories, res.conditions.set_index("condition"),
                             res.vehicle, SteadyOptions(non_converged="stop"),
                             AeroOptions(method=spec.fit_method), root.joinpath)
    lat = [-0.8, 0.6, 0.0]
    corners = [{"initial_rotation_rad": [0, 0, math.radians(sp * 5.0)],
                "initial_offset_m": [sl * 5 * lat[0], sl * 5 * lat[1], 2.0 * sl],
                "initial_sideslip_rad": math.radians(sb * 5.0)}
               for sp, sl, sb in ((1, 1, 1), (-1, 1, -1), (1, -1, -1), (-1, -1, 1))]
    df = _starts(res.vehicle, table, basis, [{**ROBUST, **c} for c in corners])
    assert np.all(df["status"] == "ok"), describe(spec)
    assert np.all(df["rms_position_error_last100s_m"] < 1.0), df[
        "rms_position_error_last100s_m"].tolist()


def test_the_linear_analysis_finds_the_biased_laws_equilibrium(reference_data):
    """The actuators start at the law's trim thrust with its bias (pipeline.analysis.model
    _initial_c): the equilibrium converges, and the sampled closed loop's slowest pole is
    the residualised design's (the slow model the gains were designed on: the modes,
    faster, settle under it). Before the bias was in the actuators' start, the servos sat
    in their rate limit (no derivative) and the analysis reported +0.39 1/s, no
    equilibrium. Measured: -0.0255 + 0.038j against the design's -0.0256 + 0.0375j."""
    from pipeline.analysis.model import linearize, operating_point

    v, t, b = reference_data
    op = operating_point(v, t, b, CaseOptions.from_dict(ROBUST), 5.0, "redesign", {})
    lm = linearize(op)
    assert lm.eq.converged
    s = np.log(np.linalg.eigvals(lm.J_map).astype(complex)) / op.Ts
    slow = s[np.argmax(s.real)]
    d = _design(reference_data, ROBUST).design
    design = d.closed_loop_eigs[np.argmax(d.closed_loop_eigs.real)]
    assert slow.real < 0
    assert abs(slow.real - design.real) < 0.1 * abs(design)
    assert abs(abs(slow.imag) - abs(design.imag)) < 0.1 * abs(design)
