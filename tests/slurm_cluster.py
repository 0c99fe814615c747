"""A throw-away single-node SLURM cluster on localhost, for testing the SLURM profile.

Everything lives in one temporary folder: slurm.conf, a fresh munge key, the
munge socket, state, spool, pid and log files; slurm.conf points munge clients
at the private socket through ``AuthInfo``. One file goes outside it:
``/etc/slurm/slurm.conf``, the configuration's default path, because the
executor plugin's job step strips every ``SLURM_*`` variable (``SLURM_CONF``
too) before it calls ``srun`` inside a job, exactly as on a real cluster,
where the configuration is at the default path. The harness writes that file
only when there is none or when it is a stale copy of its own (it carries a
marker line), never over a real installation's (then :meth:`start` raises
:class:`ClusterUnavailableError`), and removes it on :meth:`stop`. A lock
(``/run/lock/airship-slurm-test.lock``) keeps two clusters from sharing it.

The daemons run in the foreground (``munged -F``, ``slurmctld -D``,
``slurmd -D``) as children of this process, each in its own process group, and
every process started here carries a marker in its environment
(``AIRSHIP_SLURM_CLUSTER=<folder>``): the job steps slurmd starts, and the
snakemake that submits the jobs when it is run through :meth:`run`, inherit
it. :meth:`stop` cancels the jobs, stops the daemons' process groups (SIGTERM,
then SIGKILL), SIGKILLs any process left with the marker, and reports what it
could not kill. A watchdog thread does the same at a hard deadline, so a hung
daemon or command can never hang the caller.

Needs root, Debian's ``slurm-wlm`` and ``munge`` (``scripts/system-deps.sh``).
"""

from __future__ import annotations

import fcntl
import os
import re
import shutil
import signal
import socket
import subprocess
import tempfile
import threading
import time
from pathlib import Path

MARKER = "AIRSHIP_SLURM_CLUSTER"
ETC_CONF = Path("/etc/slurm/slurm.conf")
CONF_MARK = "# written by tests/slurm_cluster.py"
LOCK = Path("/run/lock/airship-slurm-test.lock")
DAEMONS = ("munged", "slurmctld", "slurmd")
CLIENTS = ("sbatch", "squeue", "sinfo", "scontrol", "scancel", "srun")


def missing_tools() -> list[str]:
    """The programs a cluster needs that are not installed (empty when it can start)."""
    return [t for t in (*DAEMONS, *CLIENTS) if shutil.which(t) is None]


class ClusterUnavailableError(RuntimeError):
    """The machine cannot host the test cluster (not root, tools missing, a real
    /etc/slurm/slurm.conf, another test cluster holding the lock)."""


def unavailable() -> str:
    """Why a test cluster cannot start here, or "" when it can."""
    if os.geteuid() != 0:
        return "the test cluster needs root (slurmd, munged)"
    if missing_tools():
        return f"not installed: {missing_tools()} (run scripts/system-deps.sh)"
    if ETC_CONF.exists() and not ETC_CONF.read_text(errors="replace").startswith(CONF_MARK):
        return (f"{ETC_CONF} belongs to a real SLURM installation; the test cluster does "
                "not replace it")
    return ""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def marked_pids(marker_value: str) -> list[int]:
    """Processes whose environment carries this cluster's marker."""
    needle = f"{MARKER}={marker_value}".encode() + b"\0"
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == os.getpid():
            continue
        try:
            env = (d / "environ").read_bytes()
        except OSError:
            continue
        if needle in env or env.endswith(needle[:-1]):
            out.append(int(d.name))
    return out


def _kill_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass


class SlurmCluster:
    """A single-node cluster: ``with SlurmCluster(deadline_s=240) as c: c.run([...])``.

    ``partition`` is the name of the one (default) partition; ``deadline_s`` the
    hard limit, from construction, on everything the cluster and :meth:`run` do.
    """

    def __init__(self, partition: str = "debug", deadline_s: float = 240.0,
                 cpus: int | None = None, mem_mb: int | None = None):
        self.partition = partition
        self.deadline = time.monotonic() + deadline_s
        self.cpus = cpus or os.cpu_count() or 1
        self.mem_mb = mem_mb or self._mem_mb()
        self.host = socket.gethostname()
        # short: the munge socket path must fit in sun_path (108 bytes)
        self.root = Path(tempfile.mkdtemp(prefix="slurm-"))
        self.conf = self.root / "slurm.conf"
        self.socket = self.root / "munge" / "munge.socket"
        self.env = dict(os.environ, SLURM_CONF=str(self.conf), **{MARKER: str(self.root)})
        self.procs: dict[str, subprocess.Popen] = {}
        self.children: list[subprocess.Popen] = []
        self.leftovers: list[int] = []
        self._watchdog = threading.Timer(max(1.0, deadline_s), self._on_deadline)
        self._watchdog.daemon = True
        self._deadline_hit = False
        self._stopped = False
        self._lock_fd: int | None = None
        self._wrote_etc = False

    # -- configuration -------------------------------------------------------
    @staticmethod
    def _mem_mb() -> int:
        kb = int(re.search(r"MemTotal:\s+(\d+)", Path("/proc/meminfo").read_text()).group(1))
        return max(1000, min(20000, int(kb / 1024 * 0.8)))

    def _write_config(self) -> None:
        r = self.root
        for d in ("munge", "state", "spool", "log"):
            (r / d).mkdir(mode=0o700)
        key = r / "munge" / "munge.key"
        key.write_bytes(os.urandom(1024))
        key.chmod(0o400)
        ctld_port, slurmd_port = _free_port(), _free_port()
        self.conf.write_text(f"""\
{CONF_MARK} for {r}: one node on localhost, no accounting
ClusterName=airshiptest
SlurmctldHost={self.host}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmdPort={slurmd_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={self.socket}
StateSaveLocation={r}/state
SlurmdSpoolDir={r}/spool
SlurmctldPidFile={r}/slurmctld.pid
SlurmdPidFile={r}/slurmd.pid
SlurmctldLogFile={r}/log/slurmctld.log
SlurmdLogFile={r}/log/slurmd.log
PlugStackConfig={r}/plugstack.conf
# no cgroups in a container: track processes by parent pid, no task binding
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SlurmdParameters=config_overrides
ReturnToService=2
# finished jobs stay visible to squeue/scontrol for an hour (the profile polls squeue)
MinJobAge=3600
KillWait=2
InactiveLimit=0
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName={self.host} NodeAddr=127.0.0.1 CPUs={self.cpus} RealMemory={self.mem_mb} State=UNKNOWN
PartitionName={self.partition} Nodes={self.host} Default=YES MaxTime=INFINITE State=UP
""")
        (r / "plugstack.conf").write_text("")

    def _claim_etc_conf(self) -> None:
        """Take the lock and put this cluster's slurm.conf at the default path."""
        why = unavailable()
        if why:
            raise ClusterUnavailableError(why)
        LOCK.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(LOCK, os.O_RDWR | os.O_CREAT, 0o600)
        end = min(time.monotonic() + 30, self.deadline)
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > end:
                    os.close(fd)
                    raise ClusterUnavailableError(f"another test cluster holds {LOCK}") from None
                time.sleep(0.5)
        self._lock_fd = fd
        why = unavailable()  # again, under the lock
        if why:
            raise ClusterUnavailableError(why)
        ETC_CONF.parent.mkdir(parents=True, exist_ok=True)
        tmp = ETC_CONF.with_name(f".slurm.conf.{os.getpid()}")
        tmp.write_text(self.conf.read_text())
        tmp.replace(ETC_CONF)  # a stale copy of ours (from a killed run) is replaced
        self._wrote_etc = True

    def _release_etc_conf(self) -> None:
        if self._wrote_etc:
            try:
                if ETC_CONF.read_text(errors="replace").startswith(f"{CONF_MARK} for {self.root}"):
                    ETC_CONF.unlink()
            except FileNotFoundError:
                pass
            self._wrote_etc = False
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # releases the flock
            self._lock_fd = None

    # -- processes -----------------------------------------------------------
    def remaining(self) -> float:
        return self.deadline - time.monotonic()

    def _spawn(self, name: str, argv: list[str]) -> None:
        log = open(self.root / "log" / f"{name}.out", "wb")
        self.procs[name] = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                                            stdin=subprocess.DEVNULL, env=self.env,
                                            start_new_session=True, cwd=self.root)
        log.close()

    def run(self, argv: list[str], timeout: float | None = None, cwd: Path | None = None,
            env: dict | None = None) -> subprocess.CompletedProcess:
        """Run a command against this cluster (``SLURM_CONF`` set) in its own process
        group; SIGKILL the group when it outlives ``timeout`` or the deadline."""
        limit = self.remaining() if timeout is None else min(timeout, self.remaining())
        if limit <= 0:
            raise TimeoutError(f"SLURM test deadline passed before {argv[0]}")
        p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             stdin=subprocess.DEVNULL, env={**self.env, **(env or {})},
                             cwd=cwd, start_new_session=True)
        self.children.append(p)
        try:
            out, err = p.communicate(timeout=limit)
        except subprocess.TimeoutExpired:
            _kill_group(p.pid, signal.SIGKILL)
            out, err = p.communicate()
            raise TimeoutError(f"{' '.join(argv[:3])}... killed after {limit:.0f} s\n"
                               f"stdout: {out[-2000:]}\nstderr: {err[-4000:]}") from None
        finally:
            _kill_group(p.pid, signal.SIGKILL)  # anything it left behind in its group
        return subprocess.CompletedProcess(argv, p.returncode, out, err)

    def start(self) -> SlurmCluster:
        self._watchdog.start()
        try:
            self._write_config()
            self._claim_etc_conf()
            self._spawn("munged", ["munged", "-F", "--force",
                                   f"--socket={self.socket}",
                                   f"--key-file={self.root}/munge/munge.key",
                                   f"--pid-file={self.root}/munge/munged.pid",
                                   f"--seed-file={self.root}/munge/munged.seed",
                                   f"--log-file={self.root}/log/munged.log"])
            self._wait(lambda: self.socket.exists(), "munged socket", 15)
            self._spawn("slurmctld", ["slurmctld", "-D", "-c", "-f", str(self.conf)])
            self._wait(lambda: self._ok(["scontrol", "ping"], "UP"), "slurmctld", 30)
            self._spawn("slurmd", ["slurmd", "-D", "-f", str(self.conf), "-N", self.host])
            self._wait(self.node_idle, "node idle in sinfo", 40)
        except BaseException:
            self.stop()
            raise
        return self

    def _ok(self, argv: list[str], needle: str) -> bool:
        try:
            r = self.run(argv, timeout=10)
        except TimeoutError:
            return False
        return r.returncode == 0 and needle in r.stdout

    def node_idle(self) -> bool:
        try:
            r = self.run(["sinfo", "-h", "-N", "-o", "%N %t"], timeout=10)
        except TimeoutError:
            return False
        return r.returncode == 0 and f"{self.host} idle" in r.stdout

    def _wait(self, cond, what: str, timeout: float) -> None:
        end = min(time.monotonic() + timeout, self.deadline)
        while time.monotonic() < end:
            for name, p in self.procs.items():
                if p.poll() is not None:
                    raise RuntimeError(f"{name} exited with {p.returncode} while waiting for "
                                       f"{what}:\n{self.logs()}")
            if cond():
                return
            time.sleep(0.3)
        raise TimeoutError(f"no {what} after {timeout:.0f} s:\n{self.logs()}")

    def logs(self, tail: int = 3000) -> str:
        parts = []
        for f in sorted((self.root / "log").glob("*")):
            parts.append(f"--- {f.name}\n{f.read_text(errors='replace')[-tail:]}")
        return "\n".join(parts)

    def jobs(self) -> list[dict[str, str]]:
        """Every job slurmctld knows (finished ones too, for MinJobAge), as key/value dicts."""
        r = self.run(["scontrol", "-o", "show", "job"], timeout=15)
        out = []
        for line in r.stdout.splitlines():
            if "JobId=" in line:
                out.append(dict(re.findall(r"(\w+)=(\S*)", line)))
        return out

    # -- shutdown ------------------------------------------------------------
    def _on_deadline(self) -> None:
        self._deadline_hit = True
        for p in self.children:
            _kill_group(p.pid, signal.SIGKILL)
        for p in self.procs.values():
            _kill_group(p.pid, signal.SIGKILL)
        for pid in marked_pids(str(self.root)):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

    def stop(self) -> list[int]:
        """Stop everything this cluster started; return pids that survived (should be none)."""
        if self._stopped:
            return self.leftovers
        self._stopped = True
        self._watchdog.cancel()
        if "slurmctld" in self.procs and self.procs["slurmctld"].poll() is None:
            try:  # cancel queued or running jobs, so no job step outlives slurmd
                subprocess.run(["scancel", "--full", "-p", self.partition], env=self.env,
                               timeout=5, capture_output=True, start_new_session=True)
            except subprocess.TimeoutExpired:
                pass
        for p in self.children:
            _kill_group(p.pid, signal.SIGKILL)
        for name in reversed(DAEMONS):
            p = self.procs.get(name)
            if p is None:
                continue
            _kill_group(p.pid, signal.SIGTERM)
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass
            _kill_group(p.pid, signal.SIGKILL)
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass
        for pid in marked_pids(str(self.root)):  # job steps, re-parented children
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        time.sleep(0.2)
        self.leftovers = [pid for pid in marked_pids(str(self.root))
                          if Path(f"/proc/{pid}/stat").exists()
                          and ") Z " not in Path(f"/proc/{pid}/stat").read_text()]
        self.leftovers += [p.pid for p in self.procs.values() if p.poll() is None]
        self._release_etc_conf()
        return self.leftovers

    def cleanup(self) -> None:
        shutil.rmtree(self.root, ignore_errors=True)

    def __enter__(self) -> SlurmCluster:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
