"""The numeric tests again, on this machine made to round like another CPU (issue 22 §2).

The README's test command runs every test here; this one runs the tests marked
``numeric`` (they compare floats with stored or independently computed numbers) a second
time, in a subprocess, under the second rounding configuration of tests/other_cpu.py:
other OpenBLAS kernels, numpy without its wider SIMD paths, numba compiled for a generic
x86-64 in its own cache folder. Both runs must pass (docs/testing.md). It also shows that
the configuration changes results: the largest difference it causes on a stored metric
(tests/test_behaviour_kept.py prints it) must be non-zero, and is printed in the log.

The fitted datasets and the compiled loop it needs are prepared under that configuration
before the workers start, on the other core beside the first configuration's compile
(tests/conftest.py, other_cpu_prepared). A hard wall-clock guard kills the subprocess's
whole group if it hangs.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys

import other_cpu
import pytest

from conftest import PREPARED_ENV, REPO

GUARD_S = 600


@pytest.mark.slow
def test_numeric_tests_pass_where_rounding_differs(other_cpu_prepared):
    if os.environ.get(other_cpu.MARK):
        pytest.skip("already under the second configuration")
    env = other_cpu.environment()
    if other_cpu_prepared is not None:
        # the datasets fitted and the loop compiled under this configuration, on the other
        # core while the first configuration's compile ran (tests/conftest.py)
        env[PREPARED_ENV] = str(other_cpu_prepared)
    cmd = [sys.executable, "-m", "pytest", "-m", "numeric", "-p", "no:cacheprovider",
           "-n", "0", "-q", "-s", "-rfE", "--no-header"]
    p = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        out, _ = p.communicate(timeout=GUARD_S)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, _ = p.communicate()
        pytest.fail(f"the numeric tests under the second configuration exceeded {GUARD_S} s:\n"
                    f"{out[-3000:]}")
    print(f"second configuration: {other_cpu.describe(env)}")
    diffs = re.findall(r"(\w+): \d+ metrics of \d+ cases compared; largest relative "
                       r"difference from the stored reference (\S+) \(([^)]*)\)", out, re.M)
    for ds, d, where in diffs:
        print(f"  {ds}: largest relative difference it causes on a stored metric {d} ({where})")
    tail = out.strip().splitlines()[-1] if out.strip() else ""
    print(f"  {tail}")
    assert p.returncode == 0, out[-6000:]
    assert diffs, "the behaviour test did not run under the second configuration"
    assert max(float(d) for _, d, _ in diffs) > 0.0, (
        "the second configuration changed no stored metric: it emulates nothing")
