"""Every NetCDF artifact is CF: ``Conventions``, and units that UDUNITS reads as they are
meant (issue 27 §4; docs/modal_basis.md, §7a).

Each kind is built here by the stage that writes it (fit/aero_table.nc and
fit/modal_basis.nc of the reference dataset, sim/<case>.nc of a 1 s case,
analysis/<case>.nc of it) and every variable and coordinate read with cfunits, the
Python interface to UDUNITS-2 (the C library comes from scripts/system-deps.sh).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import xarray as xr
from cfunits import Units

from pipeline.analysis.stage import run_stage
from pipeline.io import CF_CONVENTIONS
from pipeline.sim.stage import run_case

CASE = {"controller": "sec", "duration_s": 1.0}

STANDARD_NAMES = {"platform_speed_wrt_air": "m s-1"}
"""The CF standard names the artifacts use, with their canonical units (CF standard name
table): a standard name outside this list fails the test until it is checked there."""

SCALED = {"degree"}
"""Units that UDUNITS rightly reads with a factor (degree = pi/180 rad)."""


@pytest.fixture(scope="module")
def artifacts(reference_processed, tmp_path_factory):
    """Every NetCDF kind: fit (shared, read-only), a sim case and its analysis."""
    out = tmp_path_factory.mktemp("cf")
    ingest, fit = reference_processed / "ingest", reference_processed / "fit"
    sim = run_case(ingest, fit, "sec", CASE, out / "sim" / "sec.nc")
    (analysis,) = run_stage(ingest, fit, {"sec": CASE}, None, out / "analysis")
    return {"aero_table": fit / "aero_table.nc", "modal_basis": fit / "modal_basis.nc",
            "sim": sim, "analysis": analysis}


def read_as_meant(units: str) -> str | None:
    """Why UDUNITS would misread ``units`` (None: it reads them as written): not a unit,
    or a unit read with a factor nobody wrote (``kg1/2`` is 0.5 kg)."""
    u = Units(units)
    if not u.isvalid:
        return f"not a UDUNITS unit ({u.reason_notvalid})"
    lead = re.match(r"[-+0-9.eE]+(?=[ .]|$)", u.formatted())
    if lead and units not in SCALED and float(lead.group()) != 1.0:
        return f"read as {u.formatted()!r}"
    return None


def component_units(text: str) -> list[str]:
    """The UDUNITS strings of a ``component_units`` attribute, "UNIT (entries); ..."."""
    parts = [re.sub(r"\s*\([^)]*\)\s*$", "", p.strip()) for p in text.split(";")]
    assert all(parts), text
    return parts


def problems(ds: xr.Dataset) -> list[str]:
    out = []
    if ds.attrs.get("Conventions") != CF_CONVENTIONS:
        out.append(f"Conventions = {ds.attrs.get('Conventions')!r}")
    for name, v in ds.variables.items():
        a = v.attrs
        if v.dtype.kind in "OSU":
            if "units" in a:
                out.append(f"{name}: units on strings")
            continue
        if "flag_values" in a:
            continue
        if "units" in a:
            units = [a["units"]]
        elif "component_units" in a:
            units = component_units(a["component_units"])
        elif "units_note" in a:
            continue
        elif name in ds.dims and np.issubdtype(v.dtype, np.integer):
            continue  # an index coordinate (0, 1, ...): a count, no unit
        else:
            out.append(f"{name}: no units")
            continue
        out += [f"{name}: {u!r} {why}" for u in units if (why := read_as_meant(u))]
        if "standard_name" in a:
            sn = a["standard_name"]
            if sn not in STANDARD_NAMES:
                out.append(f"{name}: standard_name {sn!r} not checked against the table")
            elif not Units(a.get("units", "")).equivalent(Units(STANDARD_NAMES[sn])):
                out.append(f"{name}: {a.get('units')!r} not convertible to {sn}'s units")
    return out


def test_udunits_reads_the_old_modal_units_wrongly():
    """Why the files no longer write kg1/2: UDUNITS has no fractional powers and reads
    "1/2" as a factor 0.5 (issue 27)."""
    assert Units("m kg1/2").equals(Units("0.5 m kg"))
    assert Units("kg-1/2").equals(Units("0.5 kg-1"))
    assert Units("N kg-1/2").equals(Units("0.5 m s-2"))
    for u in ("m kg1/2", "kg-1/2", "N kg-1/2"):
        assert read_as_meant(u)
    assert not Units("kg^(1/2)").isvalid and not Units("sqrt(kg)").isvalid


@pytest.mark.parametrize("kind", ["aero_table", "modal_basis", "sim", "analysis"])
def test_every_artifact_is_cf_with_units_udunits_reads(artifacts, kind):
    with xr.open_dataset(artifacts[kind], decode_times=False) as ds:
        assert problems(ds) == []


def test_modal_units_follow_the_1_kg_normalisation(artifacts):
    """Shapes of generalised mass 1 kg: shapes dimensionless, coordinates in metres,
    generalised mass in kg, modal forces in newtons; the same numbers as kg^-1/2 and
    m kg^1/2 (docs/modal_basis.md)."""
    with xr.open_dataset(artifacts["modal_basis"]) as b:
        assert b["phi_alloc"].attrs["units"] == "1"
        assert b["generalized_mass"].attrs["units"] == "kg"
        assert Units(b["stiffness"].attrs["units"]).equivalent(Units("N m-1"))
        assert b["q_trim"].attrs["units"] == "m"
    with xr.open_dataset(artifacts["sim"]) as s:
        assert s["q"].attrs["units"] == "m" and s["q_dot"].attrs["units"] == "m s-1"
        assert component_units(s["F_c"].attrs["component_units"]) == ["N", "N m", "N"]
        # elapsed seconds: CF's standard name "time" wants "s since <date>" (cf-checker 4.4)
        assert "standard_name" not in s["time"].attrs
