"""The result of one simulated case, in the manner of python-control's TimeResponseData.

:class:`SimulationResult` holds what a run gives a Python caller: whether it succeeded,
its status and the message a person reads, the time, states, inputs and outputs, the
metrics by name, the controller's final state, the case's attributes; and
:meth:`SimulationResult.to_xarray`, the Dataset the ``sim`` stage writes (every history at
the controller rate, with units: :func:`history_dataset`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from ..core.layout import MODES, QUAT, RATE, VEL
from .run_metrics import names as metric_names


@dataclass
class SimulationResult:
    """One simulated case (pipeline.sim.simulate.simulate).

    Attributes
    ----------
    name : str
        The case's name.
    success : bool
        The run reached its planned end (``status == "ok"``).
    status : str
        Why it ended (pipeline.sim.loop.STATUS, or the setup's failure).
    message : str
        The stop reason for a person ("ok" when it ran to the end): what, when, the state,
        what to try.
    time : ndarray (N,)
        Sample times (s), at the controller's rate.
    states : ndarray (N, 13 + 2 nq)
        The plant state at each sample (pipeline.core.layout).
    inputs : ndarray (N, 2 n_prop)
        The applied thrust T_xz (N): the x components, then the z components.
    outputs : ndarray (N, 6 + nq)
        The measured channels X = [x y z phi theta psi q...] (m, rad, m kg^1/2).
    metrics : dict
        The loop's metrics by name (pipeline.sim.run_metrics.METRICS and per mount and
        mode).
    controller_state : ControllerState or None
        The controller's state when the run ended (None when the setup failed).
    attrs : dict
        The case's attributes (its options, what they resolved to, the plant's statics).
    """

    name: str
    success: bool
    status: str
    message: str
    time: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    outputs: np.ndarray
    metrics: dict
    controller_state: object
    attrs: dict
    history: object = field(repr=False)
    """The loop's histories (pipeline.sim.loop.History), the first len(time) rows."""
    mount_phi: np.ndarray = field(repr=False)
    modes: list = field(repr=False)
    propellers: list = field(repr=False)
    extra: dict = field(default_factory=dict, repr=False)
    """Further Dataset variables: name -> (dims, values, attributes)."""

    def to_xarray(self) -> xr.Dataset:
        """The Dataset of the run (what ``sim/<case>.nc`` holds): every history at the
        controller rate with units and long names, the loop's metrics as
        ``loop_metrics``, the case's attributes."""
        k = self.time.size
        Ts = float(self.attrs["Ts_s"])
        ds = history_dataset(self.history, k, Ts, self.mount_phi, self.modes, self.propellers)
        for name, (dims, values, attrs) in self.extra.items():
            ds[name] = (dims, values, attrs)
        if self.metrics:  # (a setup that failed ran no loop)
            names = metric_names(self.propellers, self.modes)
            ds["loop_metrics"] = (("metric",), np.array([self.metrics[n] for n in names]), {
                "units_note": "mixed (in the names)", "long_name": "metrics the compiled loop "
                "accumulated at every sample (pipeline.sim.run_metrics; the batch computes "
                "the same)"})
            ds.coords["metric"] = names
        ds.attrs.update(self.attrs)
        return ds


def history_dataset(H, k: int, Ts: float, mount_phi: np.ndarray, modes: list[str],
                    propellers: list[str]) -> xr.Dataset:
    """The Dataset of the first k samples of the histories H (pipeline.sim.loop.History)
    sampled at Ts (s); mount_phi (n_prop, 3, nq): the plant's mount shapes (the mount
    displacements d = phi q), modes and propellers the coordinate labels."""
    n_prop, _, nq = mount_phi.shape
    X = H.X[:k]
    t = np.arange(k) * Ts
    channels = ["x", "y", "z", "phi", "theta", "psi", *modes]
    rows = ["Fx", "Fy", "Fz", "L", "M", "N", *modes]
    q = X[:, MODES:MODES + nq]
    d = np.einsum("iam,km->kia", mount_phi, q)
    Tcmd, Tsat = H.T_cmd[:k], H.T_applied[:k]
    f_cmd = np.hypot(Tcmd[:, :n_prop], Tcmd[:, n_prop:])
    mu_cmd = np.arctan2(Tcmd[:, n_prop:], Tcmd[:, :n_prop])
    f = np.hypot(Tsat[:, :n_prop], Tsat[:, n_prop:])
    mu = np.arctan2(Tsat[:, n_prop:], Tsat[:, :n_prop])
    aero = H.air[:k]

    def v(data, dims, units, long_name, **kw):
        return (dims, data, {"units": units, "long_name": long_name, **kw})

    def mixed(data, dims, component_units, long_name):
        # entries of different units: no ``units``; each UNIT of "UNIT (entries); ..." is
        # a UDUNITS string (docs/modal_basis.md, §7a)
        return (dims, data, {"component_units": component_units, "long_name": long_name})

    # modal coordinates in m kg^1/2, stored as m (shapes of generalised mass 1 kg: the same
    # numbers; UDUNITS has no fractional powers); modal forces N kg^-1/2 stored as N
    qu = "m"
    wr = "N (Fx, Fy, Fz); N m (L, M, N); N (modal)"
    ch = "m (x, y, z); rad (phi, theta, psi); m (modal)"
    return xr.Dataset(
        {
            "position": v(X[:, :3], ("time", "axis"), "m", "position, inertial (north, east, "
                          "down)"),
            "quaternion": v(X[:, QUAT:QUAT + 4], ("time", "quat"), "1",
                            "attitude quaternion [w x y z], body to inertial"),
            "velocity": v(X[:, VEL:VEL + 3], ("time", "axis"), "m s-1",
                          "body velocity [u v w]"),
            "angular_rate": v(X[:, RATE:RATE + 3], ("time", "axis"), "rad s-1",
                              "body rates [p q r]"),
            "q": v(q, ("time", "mode"), qu, "modal coordinates"),
            "q_dot": v(X[:, MODES + nq:], ("time", "mode"), "m s-1",
                       "modal velocities"),
            "X": mixed(H.X_meas[:k], ("time", "channel"), ch,
                       "tracked channels [x y z phi theta psi q...]"),
            "X_ref": mixed(H.X_ref[:k], ("time", "channel"), ch, "reference X_c"),
            "f_cmd": v(f_cmd, ("time", "propeller"), "N", "commanded thrust magnitude"),
            "mu_cmd": v(mu_cmd, ("time", "propeller"), "rad", "commanded vectoring angle"),
            "f": v(f, ("time", "propeller"), "N", "applied (saturated) thrust magnitude"),
            "mu": v(mu, ("time", "propeller"), "rad", "applied vectoring angle"),
            "saturated": v(H.saturated[:k].astype(np.int8), ("time", "propeller"), "1",
                           "thrust limit active (1)"),
            "F_c": mixed(H.F_c[:k], ("time", "wrench"), wr, "control demand F_c = U - F_com - D"),
            "applied_wrench": mixed(H.applied_wrench[:k], ("time", "wrench"), wr,
                                "thrust wrench and generalised force the plant receives"),
            "D": mixed(H.D[:k], ("time", "wrench"), wr, "disturbance-observer estimate"),
            "fault_theory": mixed(H.fault[:k], ("time", "wrench"), wr,
                              "theoretical thrust fault: actual - B T_sat"),
            "servo_elastic_correction": mixed(H.servo_elastic_correction[:k], ("time", "wrench"),
                                          wr, "thrust wrench without deformation minus with"),
            "mount_displacement": v(d, ("time", "propeller", "axis"), "m",
                                    "elastic displacement d_i at the mounts"),
            "mount_slope": v(H.mount_slope[:k], ("time", "propeller"), "rad",
                             "lateral bending slope eps_i at the mounts"),
            "airspeed": v(aero[:, 0], ("time",), "m s-1", "air-relative speed",
                          standard_name="platform_speed_wrt_air"),
            "alpha": v(aero[:, 1], ("time",), "rad", "angle of attack"),
            "beta": v(aero[:, 2], ("time",), "rad", "sideslip angle"),
            "x_cp": v(aero[:, 3], ("time",), "m", "centre of pressure on the hull axis"),
        },
        coords={"time": ("time", t, {"units": "s", "long_name": "simulation time"}),
                "axis": ["x", "y", "z"], "quat": ["w", "x", "y", "z"], "mode": modes,
                "channel": channels, "wrench": rows, "propeller": list(propellers)},
    )

