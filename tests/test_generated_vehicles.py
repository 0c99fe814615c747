"""Drawn vehicles through the pipeline (issue 26): the project's generator in CI.

``airship_datasets.vehicles.draw(seed)`` draws a plausible airship other than the shipped
two (length 30-150 m, 3-8 propellers on outriggers, symmetric or not, the gas in the
volume or on the envelope, participation factors about either origin, unit systems and
export variants; docs/generated_vehicles.md) and ``write`` exports it in ANSYS's formats.
Each drawn vehicle here, in its cheap variant (``small=True``: a coarser mesh, 3 x 3 x 2
FSI conditions), runs through ingest, both fits and two seconds of TTC and of the open
loop, and must end ``ok``, or be refused for a reason listed in ``REFUSED`` (none is).

A handful per run: ``AIRSHIP_VEHICLES`` (default 3) vehicles from the seed
``AIRSHIP_VEHICLES_SEED`` (default 1) on; any number on demand, e.g.
``AIRSHIP_VEHICLES=50 .venv/bin/python -m pytest tests/test_generated_vehicles.py``.
"""

from __future__ import annotations

import os
import re

import numpy as np
import pytest

from airship_datasets.vehicles import describe, draw, write
from pipeline.errors import InputError
from pipeline.fit.modal import build_modal_basis
from pipeline.fit.stage import aero_table
from pipeline.ingest.stage import ingest
from pipeline.options import AeroOptions, CaseOptions, ModalBasisOptions, SteadyOptions
from pipeline.sim.simulate import simulate

COUNT = int(os.environ.get("AIRSHIP_VEHICLES", "3"))
FIRST = int(os.environ.get("AIRSHIP_VEHICLES_SEED", "1"))
SEEDS = list(range(FIRST, FIRST + COUNT))
REFUSED: dict[int, str] = {}
"""Seeds whose vehicle the pipeline refuses, with the regex of the reason: none."""
CASES = ({"controller": "ttc", "duration_s": 2.0},
         {"controller": "open_loop", "duration_s": 2.0})


@pytest.mark.parametrize("seed", SEEDS)
def test_a_drawn_vehicle_runs_from_its_folder_alone(seed, tmp_path):
    """The stages' own functions, in memory (the artifacts' writers are tested elsewhere):
    ingest, the modal basis, the steady values and the table, then the cases."""
    spec = draw(seed, small=True)
    root = write(spec, tmp_path / spec.name)
    try:
        res = ingest(root)
        basis = build_modal_basis(res.mode_shapes, res.modes, res.vehicle, ModalBasisOptions())
        _, _, table = aero_table(res.coefficient_histories,
                                 res.conditions.set_index("condition"), res.vehicle,
                                 SteadyOptions(non_converged="stop"),
                                 AeroOptions(method=spec.fit_method), root.joinpath)
    except InputError as exc:
        if seed in REFUSED and re.search(REFUSED[seed], str(exc)):
            return
        raise AssertionError(f"{describe(spec)}: refused: {exc}") from None
    assert seed not in REFUSED, f"{describe(spec)} ran; REFUSED expects {REFUSED[seed]!r}"
    for case in CASES:
        ds = simulate(res.vehicle, table, basis, CaseOptions.from_dict(case),
                      name=case["controller"]).to_xarray()
        assert ds.attrs["status"] == "ok", f"{describe(spec)}: {case}: {ds.attrs['stop_reason']}"
        assert float(ds["time"][-1]) == pytest.approx(2.0), describe(spec)
        assert np.isfinite(ds["position"].values).all()


def test_draws_are_plausible_vehicles():
    """What another engineer relies on when testing a controller on "a vehicle with another
    size and propeller count", over 40 draws (cheap: no files): the ranges of the issue,
    a vehicle floating within 1 % of neutral with its CG below the centre of volume
    (pendulum-stable), every propeller outside the envelope on an outrigger shorter than
    the hull's radius, no two at one place, thrust that holds the heaviness and the drag
    at the top speed of its table."""
    from airship_datasets.vehicles import G0, _drag_N

    lengths, counts, sym, gas, about = [], [], set(), set(), set()
    for seed in range(100, 140):
        s = draw(seed)
        h = s.hull
        lengths.append(h.length_m)
        counts.append(len(s.propellers))
        sym.add(s.symmetric)
        gas.add(s.gas_location)
        about.add(s.participation_about)
        assert 30.0 <= h.length_m <= 150.0 and 3.5 <= h.length_m / (2 * h.radius_m) <= 5.5
        assert abs(s.heaviness_fraction) <= 0.01 and 0 < s.cg_depth_m <= 0.15 * 2 * h.radius_m
        p = np.asarray(s.propellers)
        r_axis = np.hypot(p[:, 1], p[:, 2])
        r_hull = h.radius(p[:, 0])
        assert (r_axis > r_hull).all() and (r_axis - r_hull <= h.radius_m).all(), seed
        d = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(len(p)) * 1e9
        assert d.min() > 0.05 * h.length_m, seed
        held = len(p) * s.f_max_N
        heavy = abs(s.heaviness_fraction) * s.mass_kg * G0 / (1 + s.heaviness_fraction)
        assert held >= 2.5 * (heavy + _drag_N(s, max(s.v_levels))), seed
        assert s.v_levels[0] < 5.0 < s.v_levels[-1]  # the tracking reference flies at 5 m/s
    assert min(lengths) < 60 and max(lengths) > 120
    assert set(counts) == set(range(3, 9))
    assert sym == {True, False} and gas == {"volume", "envelope"}
    assert about == {"model_origin", "body_origin"}
    assert draw(7) == draw(7)  # deterministic for a seed
