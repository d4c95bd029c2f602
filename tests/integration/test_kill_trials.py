"""kill -9 of a random agent at a random step, 20 seeded trials (issue 6, acceptance 2).

Each trial starts a 6-agent lockstep run, waits until every agent process is
up and a seeded random time more, kills one seeded-random agent with SIGKILL
and checks: the launcher exits non-zero within 2 s of the kill, its stderr
names the agent and its pid, no process of the run is left, and log.lcm
reads to its end (every event decodes as an LCM log event).

The seed is fixed, so the victims and delays are the same every run; the
step at which the kill lands still depends on the machine's speed, and is
printed for each trial (pytest -s).
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import time
from pathlib import Path

import pytest

from sil_helpers import BIN, ENV, scenario_with

# how soon dat-sil must exit after the kill: 2 s; 3 s for the ASan+UBSan build of make test-san
# (build/host-double-san), whose launcher and logger are slower to stop: on a loaded 2-core
# machine it took 2.09 s and 2.60 s there (the end-of-run probe alone may wait 2 s for the logger)
EXIT_BOUND_S = 3.0 if BIN.name.endswith("-san") else 2.0
N = 6
TRIALS = 20
SEED = 20261213


def scenario(tmp_path: Path) -> Path:
    return scenario_with(tmp_path, "kill-trial", n=N, duration=60)


def run_pids(out: Path) -> dict[int, str]:
    """pid -> command line of every process whose command line mentions out
    (the plant, the agents and the loggers all get paths under it)."""
    res = subprocess.run(["ps", "-eo", "pid=,args="], capture_output=True, text=True)
    found = {}
    for line in res.stdout.splitlines():
        pid, _, args = line.strip().partition(" ")
        if str(out) in args and int(pid) != os.getpid():
            found[int(pid)] = args
    return found


def descendants(root: int) -> dict[int, list[str]]:
    """pid -> argv of every live process below root (the launcher)."""
    res = subprocess.run(["ps", "-eo", "pid=,ppid=,args="], capture_output=True, text=True)
    kids: dict[int, list[tuple[int, list[str]]]] = {}
    for line in res.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 3:
            kids.setdefault(int(parts[1]), []).append((int(parts[0]), parts[2:]))
    found, todo = {}, [root]
    while todo:
        for pid, args in kids.get(todo.pop(), []):
            found[pid] = args
            todo.append(pid)
    return found


def agent_pids_of(root: int) -> dict[int, int]:
    """agent id -> pid of the dat-agent processes of the launcher root."""
    agents = {}
    for pid, args in descendants(root).items():
        if Path(args[0]).name == "dat-agent" and "--id" in args:
            agents[int(args[args.index("--id") + 1])] = pid
    return agents


def read_log_to_end(log: Path) -> tuple[int, int]:
    """(events, last TRUTH step) of the whole log."""
    import lcm
    from dat import truth_t

    n, last = 0, -1
    for ev in lcm.EventLog(str(log), "r"):
        assert isinstance(ev.channel, str) and ev.data is not None
        n += 1
        if ev.channel.endswith("_TRUTH"):
            last = max(last, truth_t.decode(ev.data).step)
    return n, last


@pytest.fixture(scope="module")
def plan():
    rng = random.Random(SEED)
    return [(rng.randrange(N), rng.uniform(0.3, 1.5)) for _ in range(TRIALS)]


@pytest.mark.parametrize("trial", range(TRIALS))
def test_kill_random_agent_at_random_step(trial, plan, tmp_path):
    victim, delay = plan[trial]
    out = tmp_path / "run"
    proc = subprocess.Popen([str(BIN / "dat-sil"), str(scenario(tmp_path)), "--out", str(out),
                             "--progress", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        # all N agents are up (their processes exist), then the seeded delay
        t0 = time.monotonic()
        while True:
            agents = agent_pids_of(proc.pid)
            if len(agents) >= N and victim in agents:
                break
            if proc.poll() is not None or time.monotonic() - t0 > 20:
                pytest.fail(f"run did not start {N} agents: rc={proc.poll()} {proc.stderr.read() if proc.poll() is not None else ''}")
            time.sleep(0.02)
        time.sleep(delay)
        assert proc.poll() is None, "the run ended before the kill"
        victim_pid = agents[victim]
        tree = set(descendants(proc.pid))
        os.kill(victim_pid, signal.SIGKILL)
        t_kill = time.monotonic()
        _, err = proc.communicate(timeout=15)
        elapsed = time.monotonic() - t_kill
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    events, last_step = read_log_to_end(out / "log.lcm")
    print(f"trial {trial}: agent {victim} killed {delay:.2f} s after start, last logged step {last_step}, "
          f"launcher exit {proc.returncode} {elapsed:.3f} s after the kill")
    assert proc.returncode not in (0, None)
    assert elapsed < EXIT_BOUND_S, f"took {elapsed:.2f} s after the kill (bound {EXIT_BOUND_S} s)"
    assert f"agent {victim} (pid {victim_pid}) was killed by signal 9" in err, err
    # nothing of the run is left
    time.sleep(0.05)
    assert run_pids(out) == {}
    left = [pid for pid in tree if os.path.exists(f"/proc/{pid}") and
            not open(f"/proc/{pid}/stat").read().split(") ")[-1].startswith("Z")]
    assert left == [], f"processes of the run still alive: {left}"
    assert events > 0
    assert last_step > 0, "the kill landed before stepping began"
