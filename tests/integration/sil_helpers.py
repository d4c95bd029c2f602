"""What the integration tests share: where the binaries are, the environment the
tools need, scenario variants of the small test scenario, exporting a run's
trajectory, a free inbox port block, and handling the processes a test starts
(their children, stopping one for a while, reaping them)."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("DAT_BIN", REPO / "build" / "host-double"))
SCN = REPO / "tests" / "scenarios"
SMALL = SCN / "good" / "small-alg1.scn"
VENV_BIN = Path(sys.executable).parent
GEN_PY = REPO / "build" / "gen" / "python"
ENV = dict(os.environ, PYTHONPATH=str(GEN_PY))
if str(GEN_PY) not in sys.path:
    sys.path.insert(0, str(GEN_PY))


def scenario_with(tmp_path: Path, name: str, **keys) -> Path:
    """small-alg1.scn with the given keys replaced (or added) and name = name."""
    text = SMALL.read_text()
    for k, v in keys.items():
        if re.search(rf"^{k}\s*=", text, flags=re.M):
            text = re.sub(rf"^{k}\s*=.*$", f"{k} = {v}", text, flags=re.M)
        else:
            text += f"\n{k} = {v}\n"
    text = re.sub(r"^name\s*=.*$", f"name = {name}", text, flags=re.M)
    p = tmp_path / f"{name}.scn"
    p.write_text(text)
    return p


# A line for a dat-agent wrapper's shell script (after its #!/bin/sh): dat-sil's check of agent 0's
# command line before anything starts (--check-only) goes to the real program, so that a wrapper that
# fails agent 0 on purpose at run time is not refused before the run, and is not counted as started.
CHECK_ONLY_TO_THE_REAL_AGENT = f"case \" $* \" in *' --check-only '*) exec {BIN / 'dat-agent'} \"$@\";; esac\n"


def bin_dir_with(tmp_path: Path, prog: str, script: str, also: dict[str, str] | None = None) -> Path:
    """A --bin-dir where `prog` (dat-agent, dat-plant or dat-logger) is the shell
    script `script` (and each program of `also` its script there) and the
    others are the real programs."""
    scripts = {prog: script, **(also or {})}
    bindir = tmp_path / "bin"
    bindir.mkdir()
    for other in ("dat-agent", "dat-plant", "dat-logger", "dat-scenario"):
        if other in scripts:
            (bindir / other).write_text(scripts[other])
            (bindir / other).chmod(0o755)
        else:
            (bindir / other).symlink_to(BIN / other)
    return bindir


def export(out: Path) -> bytes:
    """dat-export of out/log.lcm into out/trajectory.csv; its bytes."""
    csv_path = out / "trajectory.csv"
    res = subprocess.run([str(VENV_BIN / "dat-export"), str(out / "log.lcm"), "-o", str(csv_path)],
                         capture_output=True, text=True, env=ENV, timeout=120)
    assert res.returncode == 0, res.stderr
    return csv_path.read_bytes()


def free_port_base(nports: int = 16) -> int:
    """A block of nports UDP ports nobody has bound (probed the way dat-sil does)."""
    for base in range(40960 + (os.getpid() % 20) * 512, 64000, 512):
        socks = []
        try:
            for p in range(base, base + nports):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("0.0.0.0", p))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    pytest.fail("no free port block")


def child_pids(pid: int, comm: str | None = None) -> list[int]:
    """pid's children (from /proc), only those whose command is comm if given."""
    try:
        kids = [int(k) for k in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []
    if comm is None:
        return kids
    found = []
    for k in kids:
        try:
            if Path(f"/proc/{k}/comm").read_text().strip() == comm:
                found.append(k)
        except OSError:
            pass  # gone meanwhile
    return found


def pause(pid: int, seconds: float) -> None:
    """Stops pid (SIGSTOP) for seconds, then lets it go on (SIGCONT)."""
    os.kill(pid, signal.SIGSTOP)
    try:
        time.sleep(seconds)
    finally:
        os.kill(pid, signal.SIGCONT)


@contextmanager
def reaped(proc: subprocess.Popen):
    """proc, killed and waited for when the block is left while it still runs."""
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def on_full_tmpfs(mnt: Path, commands: str, timeout: float = 60, opts: str = "size=300k") -> subprocess.CompletedProcess:
    """sh -c commands in a mount namespace of its own with a 300 KiB tmpfs
    mounted on mnt (a directory): a file system that fills up, for the
    full-disk tests (opts="ro": one that cannot be written); the test is
    skipped where such a mount cannot be made."""
    script = f'mount -t tmpfs -o {opts} tmpfs "{mnt}" || exit 99; {commands}'
    try:
        res = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True,
                             timeout=timeout, env=ENV)
    except FileNotFoundError:
        pytest.skip("no unshare")
    if res.returncode == 99 or "unshare:" in res.stderr:
        pytest.skip(f"cannot mount a tmpfs in a mount namespace: {res.stderr.strip()}")
    return res
