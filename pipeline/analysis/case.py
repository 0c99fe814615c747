"""The linear analysis of one case over the analysis speeds -> an xarray Dataset
(``analysis/<case>.nc``; docs/analysis.md lists its variables).

For each speed (pipeline.analysis.model): the operating point and the linear loop;
the discrete closed-loop eigenvalues with their continuous equivalents, frequency,
damping ratio and participation (pipeline.analysis.linear); the margins at the
plant input; singular values of the closed loop's responses from the gust velocity to
the mount displacements and from a thrust disturbance at the plant input to the modal
coordinates (and of the open plant's thrust to modes); the allocation's conditioning.
A speed whose setup fails (no trim, no LQR design) is NaN with its reason in
``speed_status``.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import asdict, dataclass

import numpy as np
import xarray as xr

from ..core.codes import N_RIGID
from ..errors import NumericalError
from ..options import AnalysisOptions, CaseOptions, resolve
from ..sim.filters import coupled_frequencies as free_free
from . import linear as lin
from . import model as mdl

log = logging.getLogger(__name__)


def case_speed(case: CaseOptions, nq: int) -> float:
    """The speed a case flies at (its reference speed; the open loop's initial speed)."""
    return float(resolve(case, nq).speed_m_s)


def _labels_index(op: mdl.Operating) -> tuple[list[str], np.ndarray]:
    labels = mdl.labels_of(op.modes)
    plant = [*mdl.RIGID_LABELS, *op.modes]
    idx = [labels.index(k) for k in plant + plant]
    idx += [labels.index(k) for k in op.layout.labels]
    return labels, np.asarray(idx)


@dataclass
class SpeedResult:
    """Everything one speed contributes to the Dataset (arrays in their final shapes)."""

    lm: mdl.LinearModel
    modes: lin.Modes
    status: str
    margins: lin.LoopMargins
    sigma_gust: np.ndarray
    sigma_thrust: np.ndarray
    sigma_plant: np.ndarray
    sigma_S: np.ndarray
    alloc0: dict
    alloc_eq: dict
    attribution: np.ndarray


def analyse_speed(op: mdl.Operating, opts: AnalysisOptions, omega: np.ndarray) -> SpeedResult:
    """The linear analysis of one operating point: the closed loop's discrete modes, their
    stability class, the loop margins and the frequency responses over ``omega`` (rad/s)."""
    lm = mdl.linearize(op, opts.fd_step)
    loop = lm.loop
    Acl = loop.closed_loop()
    labels, idx = _labels_index(op)
    modes = lin.discrete_modes(Acl, op.Ts, idx, labels)
    status = lin.classify(float(modes.growth[0]), opts.neutral_growth_1_s)
    margins = lin.loop_margins(loop, Acl, status != "unstable")
    nq = op.nq
    Bw = np.vstack([lm.Bwd, np.zeros((loop.nc, 3))])
    sg = lin.sigma_response(Acl, Bw, loop.plant_states(lm.C_mount), omega, op.Ts, 3)
    st = lin.sigma_response(Acl, loop.plant_input(), loop.plant_states(lm.C_modes), omega,
                            op.Ts, nq)
    sp = lin.sigma_response(loop.Ad, loop.Bd, lm.C_modes, omega, op.Ts, nq)
    A, B, C = loop.open_loop()
    G = lin.frequency_response(A, B, C, lin.unit_circle(omega, op.Ts))
    S = np.linalg.inv(np.eye(loop.m)[None] - G)
    sS = np.linalg.svd(S, compute_uv=False)[:, 0]
    a0 = mdl.allocation_conditioning(lm.B_alloc_0, lm.W_alloc)
    aq = mdl.allocation_conditioning(lm.B_alloc_eq, lm.W_alloc)
    return SpeedResult(lm, modes, status, margins, sg, st, sp, sS, a0, aq,
                       lin.feedback_attribution(loop))


MARGIN_KEYS = {
    "gain_margin_upper_db": ("gm_upper_db", "dB", "gain margin, loop gain increased (loop at a "
                             "time at the plant input, the other channels closed)"),
    "gain_margin_lower_db": ("gm_lower_db", "dB", "gain margin, loop gain decreased (negative: "
                             "the factor it may shrink by; -inf: to zero)"),
    "phase_margin_deg": ("pm_deg", "degree", "phase margin (loop at a time at the plant input)"),
    "disk_margin": ("disk_alpha", "1", "balanced disk margin alpha = 1 / max |S_ii - 1/2| (loop "
                    "at a time at the plant input)"),
    "disk_gain_margin_db": ("disk_gm_db", "dB", "gain margin the disk margin guarantees"),
    "disk_phase_margin_deg": ("disk_pm_deg", "degree", "phase margin the disk margin guarantees"),
}


def analyse_case(vehicle, table, basis, name: str, case: dict, opts: AnalysisOptions,
                 cache: dict | None = None) -> xr.Dataset:
    """The linear analysis of one case (module docstring)."""
    cache = {} if cache is None else cache
    t0 = time.perf_counter()
    co = CaseOptions.from_dict(case, where=f"cases.{name}")
    nq = int(basis.sizes["mode"])
    own = case_speed(co, nq)
    speeds = sorted({float(v) for v in opts.speeds_m_s} | {own})
    Ts = float(co.Ts_s)
    f = np.geomspace(opts.f_min_hz, 0.5 / Ts, opts.frequencies)
    omega = 2 * math.pi * f
    results: list[SpeedResult | None] = []
    reasons = []
    for v in speeds:
        try:
            op = mdl.operating_point(vehicle, table, basis, co, v, opts.lqr, cache)
            results.append(analyse_speed(op, opts, omega))
            reasons.append("ok")
        except (NumericalError, np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
            log.warning("case %s at %g m/s: %s", name, v, exc)
            results.append(None)
            reasons.append(f"failed: {exc}")
    ok = [r for r in results if r is not None]
    if not ok:
        raise NumericalError(f"case {name}: the linear analysis failed at every speed "
                             f"({reasons[0]})")
    ds = _dataset(name, co, speeds, results, reasons, f, opts, basis)
    ds.attrs["wall_time_s"] = time.perf_counter() - t0
    return ds


def _nan(shape, dtype=float):
    return np.full(shape, np.nan, dtype=dtype)


def crossing(speeds: np.ndarray, growth: np.ndarray, neutral: float) -> tuple[float, str]:
    """The first speed at which the worst growth rate exceeds ``neutral`` (1/s), linearly
    interpolated from the last speed below it, and a note ('' when stable at every speed;
    'unstable at the lowest speed' when the first analysed speed is already unstable)."""
    for k, g in enumerate(growth):
        if np.isfinite(g) and g > neutral:
            if k == 0:
                return float(speeds[0]), "unstable from the lowest analysed speed"
            g0 = growth[k - 1]
            if not np.isfinite(g0):
                return float(speeds[k]), "unstable; the speed below failed"
            a = (neutral - g0) / (g - g0)
            return float(speeds[k - 1] + a * (speeds[k] - speeds[k - 1])), ""
    return math.nan, "stable or neutral at every analysed speed"


def _dataset(name, co: CaseOptions, speeds, results, reasons, f, opts: AnalysisOptions,
             basis) -> xr.Dataset:
    ok = next(r for r in results if r is not None)
    op0 = ok.lm.op
    ns, N = len(speeds), ok.modes.eig.size
    nq, n_prop = op0.nq, op0.n_prop
    nf = f.size
    labels = mdl.labels_of(op0.modes)
    states = mdl.z_names(op0.modes)
    n = len(states)
    inputs = [f"T{i + 1}{a}" for a in "xz" for i in range(n_prop)]
    m = len(inputs)
    n_alloc = N_RIGID + nq
    eig = _nan((ns, N), complex)
    s = _nan((ns, N), complex)
    fr, zeta = _nan((ns, N)), _nan((ns, N))
    lab = np.full((ns, N), "", dtype=object)
    part = _nan((ns, N, len(labels)))
    stab = np.full(ns, "failed", dtype=object)
    margins = {k: _nan((ns, m)) for k in MARGIN_KEYS}
    mimo = {k: _nan(ns) for k in ("disk_alpha", "disk_gm_db", "disk_pm_deg")}
    sg, st, sp, sS = _nan((ns, nf, 3)), _nan((ns, nf, nq)), _nan((ns, nf, nq)), _nan((ns, nf))
    alloc = {k: _nan((ns, n_alloc)) for k in ("sv0", "sveq")}
    allocs = {k: _nan(ns) for k in ("gain0", "gaineq", "rank0", "rankeq", "cond0", "condeq")}
    eq_state, eq_drift, attr = _nan((ns, n)), _nan((ns, n)), _nan((ns, n))
    eq_conv, eq_res, fd, cons = _nan(ns), _nan(ns), _nan(ns), _nan(ns)
    thrust, satf = _nan((ns, n_prop)), _nan((ns, n_prop))
    trim_thrust = _nan((ns, n_prop))
    for k, r in enumerate(results):
        if r is None:
            continue
        md = r.modes
        eig[k], s[k], fr[k], zeta[k] = md.eig, md.s, md.frequency_hz, md.damping
        lab[k] = md.label
        part[k] = md.participation
        stab[k] = r.status
        for key, (src, _, _) in MARGIN_KEYS.items():
            margins[key][k] = [c[src] for c in r.margins.channel]
        mimo["disk_alpha"][k] = r.margins.mimo_alpha
        mimo["disk_gm_db"][k] = r.margins.mimo_gm_db
        mimo["disk_pm_deg"][k] = r.margins.mimo_pm_deg
        sg[k], st[k], sp[k], sS[k] = r.sigma_gust, r.sigma_thrust, r.sigma_plant, r.sigma_S
        for tag, a in (("0", r.alloc0), ("eq", r.alloc_eq)):
            sv = a["sv"]
            alloc[f"sv{tag}"][k, :sv.size] = sv
            allocs[f"gain{tag}"][k] = a["pinv_gain"]
            allocs[f"rank{tag}"][k] = a["rank"]
            allocs[f"cond{tag}"][k] = a.get("cond_weighted", math.nan)
        lm = r.lm
        P = mdl.track_rotation(lm.op, n)
        eq_state[k] = P @ lm.eq.e
        eq_drift[k] = P @ lm.eq.drift[:n]
        attr[k] = r.attribution
        eq_conv[k] = float(lm.eq.converged)
        eq_res[k] = lm.eq.residual
        fd[k] = lm.fd_consistency
        Acl = lm.loop.closed_loop()
        cons[k] = float(np.linalg.norm(lm.J_map - Acl) / max(np.linalg.norm(Acl), 1e-300))
        thrust[k] = np.hypot(lm.eq.u[:n_prop], lm.eq.u[n_prop:])
        satf[k] = lm.eq.sat
        trim_thrust[k] = np.hypot(lm.op.T_trim[:n_prop], lm.op.T_trim[n_prop:])
    growth_max = np.where(np.isfinite(s[:, 0].real), s[:, 0].real, np.nan)
    cross, note = crossing(np.asarray(speeds), growth_max, opts.neutral_growth_1_s)
    worst = {key: np.array([_worst(margins[key][k]) for k in range(ns)]) for key in MARGIN_KEYS}
    P = op0.plant
    Mee = np.diag(P.inertia.M[N_RIGID:, N_RIGID:])
    f_modes = np.sqrt(np.maximum(np.diag(P.structure.K), 0) / Mee) / (2 * math.pi)
    f_coupled, coupled_of = coupled_frequencies(P, op0.modes)

    def v(dims, data, units, long_name, **kw):
        return (dims, data, {"units": units, "long_name": long_name, **kw})

    def mixed(dims, data, component_units, long_name):
        # entries of different units: no ``units``; each UNIT of "UNIT (entries); ..." is a
        # UDUNITS string (docs/modal_basis.md, §7a)
        return (dims, data, {"component_units": component_units, "long_name": long_name})

    def unitless(dims, data, note, long_name):
        # no unit of its own (singular values of a matrix of mixed rows): ``units_note``
        return (dims, data, {"units_note": note, "long_name": long_name})

    E = ("speed", "eigenvalue")
    data = {
        "eigenvalue_real": v(E, eig.real, "1", "discrete closed-loop eigenvalue, real part"),
        "eigenvalue_imag": v(E, eig.imag, "1", "discrete closed-loop eigenvalue, imaginary part"),
        "growth_rate": v(E, s.real, "s-1", "continuous-equivalent growth rate Re(ln(eig) / Ts)"),
        "angular_frequency": v(E, s.imag, "rad s-1", "continuous-equivalent angular frequency "
                               "Im(ln(eig) / Ts)"),
        "eigen_frequency": v(E, fr, "Hz", "frequency of the eigenvalue |Im(ln eig)| / (2 pi Ts)"),
        "damping_ratio": v(E, zeta, "1", "damping ratio -Re(s) / |s| (1: a real decay, -1: a "
                           "real growth)"),
        "eigen_label": v(E, lab.astype(str), "1", "the state the eigenvalue moves most "
                         "(participation): rigid axis of the track frame, mode, or controller "
                         "state"),
        "participation": v((*E, "label"), part, "1", "participation factor |w_k v_k| summed "
                           "per label, normalised over the states"),
        "stability": v(("speed",), stab.astype(str), "1", "stable, neutral, unstable, or failed"),
        "max_growth_rate": v(("speed",), growth_max, "s-1", "largest growth rate of the closed "
                             "loop"),
        "spectral_radius": v(("speed",), np.nanmax(np.abs(eig), axis=1, initial=0.0)
                             if np.isfinite(eig).any() else _nan(ns), "1",
                             "largest |eigenvalue| of the discrete closed loop"),
        "speed_status": v(("speed",), np.asarray(reasons, dtype=str), "1",
                          "ok, or why the setup failed at that speed"),
        **{key: v(("speed", "input"), margins[key], u, ln)
           for key, (_, u, ln) in MARGIN_KEYS.items()},
        **{f"min_{key}": v(("speed",), worst[key], u, f"smallest |{ln.split(' (')[0]}| over the "
                           "input channels") for key, (_, u, ln) in MARGIN_KEYS.items()},
        "mimo_disk_margin": v(("speed",), mimo["disk_alpha"], "1", "MIMO disk margin at the plant "
                              "input, 1 / max sigma_max(S - I/2) (one full complex perturbation: "
                              "a lower bound of the multi-loop disk margin)"),
        "mimo_disk_gain_margin_db": v(("speed",), mimo["disk_gm_db"], "dB",
                                      "gain margin the MIMO disk margin guarantees"),
        "mimo_disk_phase_margin_deg": v(("speed",), mimo["disk_pm_deg"], "degree",
                                        "phase margin the MIMO disk margin guarantees"),
        "sigma_gust_mount": v(("speed", "frequency", "sv_gust"), sg, "m s m-1",
                              "singular values, closed loop: inertial gust velocity to the "
                              "propeller mount displacements"),
        "sigma_thrust_modal": v(("speed", "frequency", "sv_modal"), st, "m N-1",
                                "singular values, closed loop: thrust disturbance at the plant "
                                "input (T_xz) to the modal coordinates"),
        "sigma_thrust_modal_plant": v(("speed", "frequency", "sv_modal"), sp, "m N-1",
                                      "singular values, open plant: thrust T_xz to the modal "
                                      "coordinates"),
        "sensitivity_sv_max": v(("speed", "frequency"), sS, "1", "largest singular value of the "
                                "input sensitivity S = (I + L)^-1"),
        "allocation_sv_undeformed": unitless(("speed", "alloc_sv"), alloc["sv0"],
                                             "mixed (N, N m, modal force per N)",
                                             "singular values of the controller's allocation "
                                             "matrix B, undeformed (rows served)"),
        "allocation_sv_equilibrium": unitless(("speed", "alloc_sv"), alloc["sveq"], "mixed",
                                       "singular values of the B the controller allocates with "
                                       "at the operating point (deformed for SEC)"),
        "pinv_gain_undeformed": unitless(("speed",), allocs["gain0"], "mixed (N per unit demand)",
                                  "|B^+|_2 of the undeformed B (1 / smallest singular value the "
                                  "pseudo-inverse keeps)"),
        "pinv_gain_equilibrium": unitless(("speed",), allocs["gaineq"],
                                          "mixed (N per unit demand)",
                                   "|B^+|_2 of the B allocated with at the operating point"),
        "allocation_rank_undeformed": v(("speed",), allocs["rank0"], "1",
                                        "rank of B at MATLAB's pinv tolerance"),
        "allocation_rank_equilibrium": v(("speed",), allocs["rankeq"], "1",
                                         "rank of B at the operating point"),
        "allocation_cond_weighted_undeformed": v(("speed",), allocs["cond0"], "1",
                                                 "condition number of the row-weighted B"),
        "allocation_cond_weighted_equilibrium": v(("speed",), allocs["condeq"], "1",
                                                  "condition number of the row-weighted B at "
                                                  "the operating point"),
        "equilibrium_state": mixed(("speed", "state"), eq_state,
                                   "m (x, y, z); rad (phi, theta, psi); m (modal q); "
                                   "m s-1 (u, v, w); rad s-1 (p, q, r); m s-1 (modal rates)",
                               "operating point minus the trim (track-frame positions)"),
        "equilibrium_drift": mixed(("speed", "state"), eq_drift,
                                   "m s-1 (x, y, z); rad s-1 (phi, theta, psi); m s-1 (modal q); "
                                   "m s-2 (u, v, w); rad s-2 (p, q, r); m s-2 (modal rates)",
                               "state rate left at the operating point (0 at an equilibrium)"),
        "growth_without_feedback": v(("speed", "state"), attr, "s-1", "largest growth rate of "
                                     "the closed loop when the controller ignores this plant "
                                     "state (its feedback columns zeroed)"),
        "equilibrium_converged": v(("speed",), eq_conv, "1",
                                   "1: the operating point is an equilibrium of the sampled "
                                   "closed loop (in its non-neutral directions)"),
        "equilibrium_residual": v(("speed",), eq_res, "1", "equilibrated one-sample residual in "
                                  "the non-neutral directions"),
        "thrust_at_equilibrium": v(("speed", "propeller"), thrust, "N", "applied thrust at the "
                                   "operating point"),
        "saturated_at_equilibrium": v(("speed", "propeller"), satf, "1",
                                      "propeller at a limit at the operating point (1)"),
        "trim_thrust": v(("speed", "propeller"), trim_thrust, "N", "thrust of the plant's trim"),
        "fd_step_consistency": v(("speed",), fd, "1", "|Acl(h) - Acl(10 h)| / |Acl(h)| of the "
                                 "controller's central differences (large: not smooth at this "
                                 "scale, e.g. a rate limit)"),
        "model_consistency": v(("speed",), cons, "1", "|J - Acl| / |Acl|: the monolithic Jacobian "
                               "of the nonlinear one-sample loop (RK4 plant) against the "
                               "assembled linear loop (ZOH plant)"),
        "mode_frequency_hz": v(("mode",), f_modes, "Hz", "in-vacuo frequency of each modal "
                               "coordinate sqrt(K_jj / M_ee,jj) / (2 pi) (hull clamped)"),
        "coupled_frequency_hz": v(("coupled_mode",), f_coupled, "Hz", "free-free elastic "
                                  "frequencies of the plant (M_sys with the added mass, rigid "
                                  "body free): what the loop's elastic poles start from"),
        "coupled_mode_label": v(("coupled_mode",), np.asarray(coupled_of, dtype=str), "1",
                                "the modal coordinate each free-free mode moves most"),
    }
    coords = {
        "speed": ("speed", np.asarray(speeds, float), {
            "units": "m s-1", "long_name": "airspeed of the analysis",
            "standard_name": "platform_speed_wrt_air"}),
        "eigenvalue": ("eigenvalue", np.arange(N), {"units": "1", "long_name": "eigenvalue "
                                                     "index, largest growth rate first"}),
        "frequency": ("frequency", f, {"units": "Hz", "long_name": "frequency of the responses"}),
        "input": ("input", inputs, {"long_name": "plant input channel T_xz"}),
        "label": ("label", labels, {"long_name": "participation label"}),
        "state": ("state", states, {"long_name": "plant linear state (track-frame positions)"}),
        "propeller": ("propeller", [f"T{i + 1}" for i in range(n_prop)]),
        "mode": ("mode", op0.modes),
        "sv_gust": ("sv_gust", np.arange(3)), "sv_modal": ("sv_modal", np.arange(nq)),
        "coupled_mode": ("coupled_mode", np.arange(nq)),
        "alloc_sv": ("alloc_sv", np.arange(n_alloc)),
    }
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update({
        "title": f"linear closed-loop analysis of case {name}",
        "case": name, "case_options": json.dumps(co.to_dict(), sort_keys=True),
        "controller": str(co.controller), "law": op0.law,
        "observer_states": op0.layout.n_obs, "integral_states": op0.layout.n_int,
        "actuator_states": op0.layout.n_act, "Ts_s": float(co.Ts_s),
        "case_speed_m_s": case_speed(co, nq), "heading_rad": op0.psi,
        "guided": int(str(co.guidance.type) != "none"),
        "lqr_gains": ("schedule (as configured)" if str(co.guidance.type) != "none"
                      else opts.lqr) if str(co.controller) == "lqr" else "none",
        "crossing_speed_m_s": cross, "crossing_note": note,
        "neutral_growth_1_s": opts.neutral_growth_1_s,
        "analysis_options": json.dumps(asdict(opts), sort_keys=True),
        "operating_point": "the equilibrium of the sampled closed loop nearest the plant's "
                           "trim (equilibrium_converged), else the best point found",
        "margins_method": "on a frequency grid up to Nyquist densified at the loop's poles; "
                          "loop at a time L_i = 1/S_ii - 1; disk margins balanced (skew 0); "
                          "MIMO: unstructured bound 1/max sigma_max(S - I/2); NaN when the "
                          "closed loop is unstable",
        "rigid_labels": "track frame: x along the track, y across to starboard, z down",
        "thrust_model": str(co.thrust_model), "mount_shapes": str(co.mount_shapes),
    })
    return ds


def coupled_frequencies(plant, modes: list[str]) -> tuple[np.ndarray, list[str]]:
    """Free-free elastic frequencies (Hz) of the plant's M_sys and K (rigid body free) and the
    modal coordinate each moves most."""
    if not modes:
        return np.zeros(0), []
    f, V = free_free(plant.inertia.M, plant.structure.K)
    lab = [modes[int(np.argmax(np.abs(V[N_RIGID:, j])))] for j in range(len(modes))]
    return f, lab


def _worst(vals: np.ndarray) -> float:
    a = np.abs(vals[~np.isnan(vals)])
    return float(a.min()) if a.size else math.nan
