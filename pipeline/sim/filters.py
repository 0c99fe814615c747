"""Structural filters on the measured rates (issue 24 §2, docs/simulation.md "Structural
filtering").

A rigid-body loop that feeds back a rate feeds back every elastic mode that moves the
sensor at its own frequency too: TTC's yaw-rate gain commands differential forward thrust
on the outriggers, which bends the hull, which the yaw rate reads back (q2y at 3.45 Hz on
the reference vehicle, unstable in closed loop). The filters cut the loop at the elastic
frequencies: one notch per elastic mode, placed at the free-free frequency of the fitted
modal stiffness against the whole mass matrix (added mass and rigid-elastic coupling
included: the q2y of the reference vehicle rings at 3.45 Hz in flight, 2.39 Hz in vacuo;
never a typed number), and an optional
second-order low-pass roll-off. They act on the measured rigid-body rates the
computed-torque law's derivative terms use (X_dot[0:6]); the positions and angles are left
alone (their gains act far below the modes).

Designed with :func:`scipy.signal.iirnotch` and :func:`scipy.signal.butter` at the
controller's sample rate, as second-order sections; run by the compiled controller
(:func:`pipeline.sim.control.filter_into`) in transposed direct form II.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.codes import N_RIGID
from ..core.parts import Filter
from ..options import FilterOptions

CHANNELS = np.arange(N_RIGID)
"""The filtered measured rates: the rigid body's six (inertial velocity, Euler rates)."""
NYQUIST_FRACTION = 0.9
"""A notch is placed only below this fraction of the Nyquist frequency (a mode above it
is beyond what the sampled loop can see as such; it aliases and the roll-off is what
cuts it)."""


def coupled_frequencies(M: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The free-free elastic frequencies (Hz, ascending) of the vehicle: the generalised
    eigenproblem of the modal stiffness K (nq, nq) against the whole mass matrix M
    (6 + nq, with the added mass and the rigid-elastic coupling: the frequencies the
    flying vehicle rings at, not the in-vacuo sqrt(K_ii)), and the eigenvectors (6 + nq,
    nq). A frequency of a direction without positive stiffness is 0."""
    import scipy.linalg as sla

    nq = K.shape[0]
    if nq == 0:
        return np.zeros(0), np.zeros((M.shape[0], 0))
    Kf = np.zeros_like(M)
    Kf[N_RIGID:, N_RIGID:] = K
    w2, V = sla.eigh(Kf, M)
    k = np.argsort(w2)[-nq:]
    return np.sqrt(np.maximum(w2[k], 0.0)) / (2 * math.pi), V[:, k]


def no_filter() -> Filter:
    """The part of a controller without structural filters."""
    return Filter(sos=np.zeros((0, 6)), channels=np.zeros(0, dtype=np.int64))


def design(M: np.ndarray, K: np.ndarray, Ts: float, opts: FilterOptions) -> Filter:
    """The filters of ``opts`` for a vehicle of mass matrix M and modal stiffness K at
    sample time Ts (s): a notch of quality factor ``notch_q`` at each free-free elastic
    frequency (:func:`coupled_frequencies`) above 0 and below NYQUIST_FRACTION of the
    Nyquist frequency, then the roll-off (module docstring)."""
    from scipy import signal

    if not opts.active:
        return no_filter()
    fs = 1.0 / Ts
    sections = []
    if opts.notch:
        for f in coupled_frequencies(M, K)[0]:
            if 0 < f < NYQUIST_FRACTION * fs / 2:
                b, a = signal.iirnotch(f, opts.notch_q, fs=fs)
                sections.append(np.concatenate([b, a]))
    if opts.rolloff_hz is not None:
        fc = min(float(opts.rolloff_hz), NYQUIST_FRACTION * fs / 2)
        sections.extend(signal.butter(2, fc, fs=fs, output="sos"))
    sos = np.array(sections, float).reshape(-1, 6)
    sos[:, :3] /= sos[:, 3:4]
    sos[:, 3:] /= sos[:, 3:4]
    return Filter(sos=np.ascontiguousarray(sos), channels=CHANNELS.copy())


def separated_rate_gains(KD: np.ndarray, M: np.ndarray, K: np.ndarray,
                         opts: FilterOptions) -> np.ndarray:
    """The rate gains K_D (6 + nq) with the frequency-separation rule of ``opts`` applied:
    each rigid-body one at most omega_1 / separation, omega_1 (rad/s) the first free-free
    elastic frequency (:func:`coupled_frequencies`); unchanged without the rule or without
    an elastic mode."""
    out = np.array(KD, float)
    if opts.separation is None:  # every case without the rule: no eigenproblem at setup
        return out
    f = coupled_frequencies(M, K)[0]
    f = f[f > 0]
    if not f.size:
        return out
    cap = 2 * math.pi * float(f.min()) / float(opts.separation)
    out[:N_RIGID] = np.minimum(out[:N_RIGID], cap)
    return out


def n_filter_states(f: Filter) -> int:
    """Rows of the controller state's ``filt`` (2 values each) for the filter part f."""
    return int(f.sos.shape[0] * f.channels.size)
