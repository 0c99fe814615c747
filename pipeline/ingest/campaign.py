"""The FSI campaign's conditions as a whole (issue 26, class 4).

A condition's ``alpha_deg`` and ``beta_deg`` are degrees. A campaign written in radians
(``alpha_deg: 0.0873`` for 5 degrees) passes every per-entry check, gives a table over
less than 2 degrees of incidence, and every simulation then flies outside it.
:func:`check_angle_units` refuses a campaign whose every angle lies within
+-pi/2 degrees while some are not zero, naming the manifest line and what the values
would be as radians.
"""

from __future__ import annotations

import math

from ..errors import InputError

RADIAN_LIMIT_DEG = math.pi / 2
"""A campaign whose largest |angle| stays below this many degrees reads as radians (an
airship's FSI table spans tens of degrees of incidence: the shipped ones 15 to 30)."""


def check_angle_units(m) -> None:
    """InputError naming ``aero.conditions`` when its angles look like radians.

    Parameters
    ----------
    m : pipeline.manifest.Manifest
    """
    conds = m.data["aero"]["conditions"]
    vals = [(i, k, float(c[k])) for i, c in enumerate(conds) for k in ("alpha_deg", "beta_deg")]
    nonzero = [v for v in vals if v[2] != 0.0]
    if not nonzero or max(abs(v[2]) for v in nonzero) >= RADIAN_LIMIT_DEG:
        return
    i, k, v = max(nonzero, key=lambda x: abs(x[2]))
    levels = sorted({abs(x[2]) for x in nonzero})[:6]
    as_deg = ", ".join(f"{a:g} -> {math.degrees(a):.4g} deg" for a in levels)
    key = ("aero", "conditions", i, k)
    raise InputError(
        f"aero.conditions: every angle of attack and sideslip lies within +-{v:g} deg (the "
        f"largest, aero.conditions[{i}].{k} = {v:g}): a table over less than "
        f"{RADIAN_LIMIT_DEG:.3g} degrees, and read as radians the values are whole degrees "
        f"({as_deg}); expected the angles in degrees", m.path, m.line(key),
        f"aero.conditions[{i}].{k}",
        hint="write alpha_deg and beta_deg in degrees (x 180 / pi)")
