"""Any number of propellers (issue 15 §2): the count comes from the vehicle, never a literal.

Generated vehicles: the reference dataset with its six propellers replaced by 3 (the
ZLT-NT layout: two lateral and one aft, here under the tail), 4 and 8, through the whole chain
(ingest of the edited manifest, the modal basis fitted for those mounts, the reference
aerodynamic table) and every case of config.yaml for a few seconds of simulated time:
no exception, no numerical failure, every array sized by the count. A count the
manifest cannot describe (none) is refused at ingest naming the key.
"""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
import yaml

from pipeline.config import dataset_config, load_config
from pipeline.errors import InputError
from pipeline.fit.stage import run_modal
from pipeline.ingest.stage import run as run_ingest
from pipeline.options import CaseOptions, modal_basis_options
from pipeline.sim.build import build_plant
from pipeline.sim.forces import thrust_wrench
from pipeline.sim.loop import NUMERICAL, STATUS
from pipeline.sim.simulate import SETUP_FAILED, simulate
from pipeline.sim.trim import trim

from conftest import REPO, _load

CFG = load_config(REPO / "config.yaml")
LAYOUTS = {
    # the aft unit under the tail, outside the envelope (radius 3.05 m there): on the axis
    # it would be in the gas, which ingest refuses (issue 26)
    3: [[12.0, 8.0, 0.0], [12.0, -8.0, 0.0], [-20.0, 0.0, 4.0]],
    4: [[15.0, 8.0, 0.0], [-12.0, 8.0, 0.0], [15.0, -8.0, 0.0], [-12.0, -8.0, 0.0]],
    8: [[x, y, 0.0] for y in (8.0, -8.0) for x in (17.0, 6.0, -6.0, -17.0)],
}
FAILED = {STATUS[s] for s in NUMERICAL} | {SETUP_FAILED}


def _dataset(tmp_path, positions) -> tuple:
    raw = tmp_path / "raw"
    shutil.copytree(REPO / "data" / "raw" / "reference", raw)
    man = yaml.safe_load((raw / "manifest.yaml").read_text())
    man["vehicle"]["propellers"] = [{"name": f"P{i + 1}", "position_m": p}
                                    for i, p in enumerate(positions)]
    (raw / "manifest.yaml").write_text(yaml.safe_dump(man, sort_keys=False))
    return raw, man


@pytest.fixture(scope="module", params=sorted(LAYOUTS), ids=lambda n: f"{n}_propellers")
def vehicle_data(request, tmp_path_factory, reference_processed):
    tmp = tmp_path_factory.mktemp(f"props{request.param}")
    raw, _ = _dataset(tmp, LAYOUTS[request.param])
    root = tmp / "processed"
    run_ingest(raw, root / "ingest")
    opts = dataset_config(CFG, "reference").get("fit", {}).get("modal_basis")
    run_modal(root / "ingest", root / "fit", modal_basis_options(opts))
    shutil.copy(reference_processed / "fit" / "aero_table.nc", root / "fit" / "aero_table.nc")
    return request.param, _load(root, "generated")


def test_the_vehicle_and_basis_have_the_count(vehicle_data):
    n, (vehicle, _, basis) = vehicle_data
    assert vehicle.n_propellers == n
    assert basis.sizes["thrust"] == 2 * n
    assert [str(p) for p in basis["point"].values[:n]] == vehicle.propeller_names


SAME_ARITHMETIC = 1e-11
"""One formula evaluated twice in another order (docs/testing.md, policy 2)."""
USED = 0.05
"""A propeller is used when its largest thrust is at least this fraction of the largest
propeller's. Measured 2026-12-24: the least-norm trim at 5 m/s gives every propeller of
each layout at least 0.98 of the largest's thrust, and in every case of config.yaml
over 3 s each propeller's peak is at least 0.20 of the largest peak (3 propellers,
ttc_rigid; 8 propellers, sec_lqr: 0.33); 0.05 is four times below that, and a
propeller that never thrusts gives 0."""


def test_every_propeller_thrusts(vehicle_data):
    """Each propeller's thrust reaches the plant and is used: its unit thrust along the
    mount's x and z gives the generalised force of its definition at the position the
    layout gives it (F = T, M = r x T, Q = Phi_i^T T at q = 0), and the trim at 5 m/s
    gives each propeller a share of the thrust (the least-norm solution gives a
    propeller the plant does not feel none)."""
    n, (vehicle, table, basis) = vehicle_data
    P, _ = build_plant(vehicle, table, basis)
    nq = basis.sizes["mode"]
    phi = P.mounts.phi
    for i, r in enumerate(LAYOUTS[n]):
        for axis, unit in ((0, [1.0, 0.0, 0.0]), (1, [0.0, 0.0, 1.0])):
            Tv = np.zeros((n, 2))
            Tv[i, axis] = 1.0
            w, Q, _ = thrust_wrench(P, np.zeros(nq), Tv)
            want = np.concatenate([unit, np.cross(r, unit), phi[i].T @ unit])
            np.testing.assert_allclose(np.concatenate([w, Q]), want, rtol=SAME_ARITHMETIC,
                                       atol=SAME_ARITHMETIC * np.abs(want).max(),
                                       err_msg=f"propeller {i + 1} of {n}, axis {axis}")
    tr = trim(P, 5.0, math.atan2(4.0, 3.0))
    f = np.hypot(tr.Tv[:, 0], tr.Tv[:, 1])
    assert f.min() >= USED * f.max(), f


REFUSED = {3: (("sec_robust", "sec_mpc"), "destabilises the modes")}
"""Propeller counts whose vehicle a controller refuses at setup with a stated reason (case
prefix, reason): with three propellers (six thrust components for six rigid degrees of
freedom) there is no internal thrust to bias, and the residualised design's gains at the
track's speed destabilise the modes (docs/simulation.md, the robust law; the MPC predicts
on the same residualised design)."""


@pytest.mark.parametrize("case", sorted(CFG["cases"]))
def test_every_controller_runs(vehicle_data, case):
    n, (vehicle, table, basis) = vehicle_data
    opts = CaseOptions.from_dict({**CFG["cases"][case], "duration_s": 3.0})
    ds = simulate(vehicle, table, basis, opts, name=case).to_xarray()
    if n in REFUSED and case.startswith(REFUSED[n][0]):
        assert ds.attrs["status"] == SETUP_FAILED, ds.attrs["status"]
        assert REFUSED[n][1] in ds.attrs["stop_reason"], ds.attrs["stop_reason"]
        return
    assert ds.attrs["status"] not in FAILED, ds.attrs["stop_reason"]
    assert ds.sizes["propeller"] == n and ds["f"].shape[1] == n
    for name, v in ds.data_vars.items():
        assert np.isfinite(v.values).all(), name
    # the limits hold whatever the count (the applied thrust never exceeds f_max)
    assert float(ds["f"].max()) <= vehicle.thrust_limits.f_max_N * (1 + 1e-9)
    # every propeller's thrust is used (USED): none sits idle while the others work
    peak = ds["f"].values.max(axis=0)
    assert peak.min() >= USED * peak.max(), peak


def test_no_propeller_is_refused_naming_the_key(tmp_path):
    raw, _ = _dataset(tmp_path, [])
    with pytest.raises(InputError) as e:
        run_ingest(raw, tmp_path / "out")
    assert "vehicle.propellers" in str(e.value)
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())
