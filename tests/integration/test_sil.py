"""Integration tests: real dat-sil / dat-plant / dat-agent / lcm-logger processes
over real LCM (udpm, ttl=0, this host only).

Binaries come from $DAT_BIN (default build/host-double); the venv's python runs
these tests (the Makefile target test-integration sets everything up).
"""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sil_helpers import CHECK_ONLY_TO_THE_REAL_AGENT, bin_dir_with, child_pids, on_full_tmpfs, reaped, scenario_with

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("DAT_BIN", REPO / "build" / "host-double"))
SCN = REPO / "tests" / "scenarios"
VENV_BIN = Path(sys.executable).parent
GEN_PY = REPO / "build" / "gen" / "python"
ENV = dict(os.environ, PYTHONPATH=str(GEN_PY))


def run_sil(scenario: Path, out: Path, *extra, timeout=120):
    return subprocess.run(
        [str(BIN / "dat-sil"), str(scenario), "--out", str(out), "--progress", "0", *extra],
        capture_output=True, text=True, timeout=timeout, env=ENV,
    )


def run_small_with_wrapper(tmp_path, prog: str, script: str, also: dict[str, str] | None = None):
    """small-alg1 through dat-sil with a --bin-dir in which `prog` is the shell script
    `script` (the others the real programs; also: more wrappers, as bin_dir_with takes
    them). Returns the result, the output directory and the bin directory."""
    bindir = bin_dir_with(tmp_path, prog, script, also)
    out = tmp_path / "o"
    return run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), timeout=60), out, bindir


# a wrapper's shell lines that set d to its --out argument (the plant's output directory)
SH_OUT_DIR = "while [ $# -gt 0 ]; do [ \"$1\" = --out ] && d=$2; shift; done\n"


def processes_of_run(out: Path) -> list[str]:
    """Any process still running whose command line mentions this run's output
    directory or binaries started for it."""
    res = subprocess.run(["ps", "-eo", "pid,args"], capture_output=True, text=True)
    mine = []
    for line in res.stdout.splitlines():
        if str(out) in line and "ps -eo" not in line:
            mine.append(line.strip())
    return mine


def agent_pids(launcher: int | None = None) -> dict[int, int]:
    """pid -> agent id of every dat-agent whose binary is ours (and, given
    launcher, whose parent it is: other runs may share the machine)."""
    res = subprocess.run(["ps", "-eo", "pid,ppid,args"], capture_output=True, text=True)
    pids = {}
    for line in res.stdout.splitlines():
        parts = line.split()
        if launcher is not None and len(parts) > 1 and parts[1] != str(launcher):
            continue
        parts = parts[:1] + parts[2:]
        if len(parts) > 3 and parts[1] == str(BIN / "dat-agent"):
            ident = parts[parts.index("--id") + 1]
            pids[int(parts[0])] = int(ident)
    return pids


def read_log_fully(log: Path) -> int:
    import lcm

    count = 0
    for _event in lcm.EventLog(str(log), "r"):
        count += 1
    return count


def export(log: Path, csv_path: Path):
    res = subprocess.run([str(VENV_BIN / "dat-export"), str(log), "-o", str(csv_path)],
                         capture_output=True, text=True, env=ENV, timeout=120)
    assert res.returncode == 0, res.stderr
    return csv_path


def launcher_aborts(log: Path) -> list[str]:
    """The reasons of dat-sil's own EVENT aborts (step -1) in a run's log."""
    import dat
    import lcm
    reasons = []
    for ev in lcm.EventLog(str(log), "r"):
        if ev.channel.endswith("_EVENT"):
            m = dat.event_t.decode(ev.data)
            if m.kind == "abort" and m.step == -1:
                reasons.append(m.reason)
    return reasons


# ---------------------------------------------------------------- bad scenarios

BAD = sorted((SCN / "bad").glob("*.scn"))


def test_there_are_many_bad_scenarios():
    assert len(BAD) >= 20


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_bad_scenario_rejected_before_anything_starts(path, tmp_path):
    # Fixture
    # bytes: some hold a Latin-1 byte or CR-only line endings (the first line is ASCII)
    expect = path.read_bytes().splitlines()[0].decode("ascii")
    assert expect.startswith("# expect: ")
    expect = expect[len("# expect: "):]
    out = tmp_path / "run"
    # Test
    res = run_sil(path, out, timeout=10)
    # Assert: exit code 2, exactly "file:line: message", nothing started or created
    assert res.returncode == 2, res.stderr
    assert res.stderr.strip().splitlines()[-1] == f"{path}:{expect}"
    assert re.match(r"^\d+: ", expect)
    assert not out.exists(), "the launcher created outputs for a bad scenario"


# ---------------------------------------------------------------- a small real run

@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("small") / "small-alg1"
    res = run_sil(SCN / "good" / "small-alg1.scn", out)
    return out, res


def test_small_run_completes(small_run):
    out, res = small_run
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok"
    assert summary["n"] == 3 and summary["p"] == 2 and summary["algorithm"] == 1
    assert summary["steps"] == 1000 and summary["steps_done"] == 1000
    # nothing refused in a clean run: a neighbour's FILTER(k+1) before our
    # SENSOR(k+1) is kept for step k+1, not rejected as of a wrong step
    assert summary["rejected"] == 0, summary
    assert summary["rtf"] > 0
    # Algorithm 1's sum property: sum x_i tracks sum r_i exactly up to rounding
    assert summary["max_sum_drift"] < 1e-9
    assert processes_of_run(out) == []


def test_small_run_log_reads_to_end_and_matches_summary(small_run, tmp_path):
    out, _ = small_run
    # the run bus: HELLOs, 101 TRUTH, EVENTs (control traffic only with --log-control)
    assert read_log_fully(out / "log.lcm") > 100
    csv_path = export(out / "log.lcm", tmp_path / "t.csv")
    rows = list(csv.reader(csv_path.open()))
    header, data = rows[0], rows[1:]
    assert header[:3] == ["t", "x0_0", "x0_1"]
    assert len(header) == 1 + 3 * 4 * 2
    assert len(data) == 1000 // 10 + 1  # truth_every = 10, plus the final step
    assert float(data[-1][0]) == pytest.approx(1.0)
    # recompute max_pos_err at the final step from the CSV and compare with the plant's
    last = dict(zip(header, map(float, data[-1])))
    avg_r = [sum(last[f"r{i}_{k}"] for i in range(3)) / 3 for k in range(2)]
    err = max(abs(last[f"x{i}_{k}"] - avg_r[k]) for i in range(3) for k in range(2))
    summary = json.loads((out / "summary.json").read_text())
    assert err == pytest.approx(summary["final_pos_err"], rel=1e-12, abs=1e-15)
    # summary.json's run is the run of the log's messages (a tool tells a
    # summary of another run by it): every channel is DAT_<run>_...
    import lcm

    channels = {e.channel for e in lcm.EventLog(str(out / "log.lcm"), "r")}
    assert {f"DAT_{summary['run']}_TRUTH", f"DAT_{summary['run']}_EVENT"} <= channels, channels
    assert all(c.startswith(f"DAT_{summary['run']}_") for c in channels), channels


def test_summary_truth_every_is_the_scenarios_and_the_log_has_that_stride(tmp_path):
    """A lockstep run of a scenario with truth_every = 7 (1000 steps): summary.json's
    truth_every is 7, and the log has TRUTH at steps 0, 7, .., 994 and the final step
    1000. Kills the mutant that writes a constant 10 for g_scn.truth_every in
    write_summary, which survived test_summary_doc, test_sil -k small_run and
    test_batch -k 'truth_every or batch_equals_lockstep' before (every scenario there has
    truth_every 10)."""
    import dat
    import lcm

    scn = scenario_with(tmp_path, "te7", truth_every="7")
    out = tmp_path / "o"
    res = run_sil(scn, out)
    assert res.returncode == 0, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["truth_every"]) == ("ok", 7), s
    steps = [dat.truth_t.decode(e.data).step for e in lcm.EventLog(str(out / "log.lcm"), "r")
             if e.channel.endswith("_TRUTH")]
    assert sorted(steps) == list(range(0, 1000, 7)) + [1000], steps


def test_same_scenario_twice_is_byte_identical(small_run, tmp_path):
    out, _ = small_run
    res = run_sil(SCN / "good" / "small-alg1.scn", tmp_path / "again")
    assert res.returncode == 0, res.stderr
    a = export(out / "log.lcm", tmp_path / "a.csv").read_bytes()
    b = export(tmp_path / "again" / "log.lcm", tmp_path / "b.csv").read_bytes()
    assert a == b


# ---------------------------------------------------------------- failures

def start_long_run(tmp_path, duration="300", extra=(), n=None):
    scn = tmp_path / "long.scn"
    text = (SCN / "good" / "small-alg1.scn").read_text()
    text = re.sub(r"^duration\s*=.*$", f"duration = {duration}", text, flags=re.M)
    if n is not None:
        text = re.sub(r"^n\s*=.*$", f"n = {n}", text, flags=re.M)
    scn.write_text(text)
    out = tmp_path / "long"
    proc = subprocess.Popen(
        [str(BIN / "dat-sil"), str(scn), "--out", str(out), "--progress", "0", *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
    )
    # wait until the run is stepping (the run-bus logger has logged TRUTH)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 20:
        log = out / ".log-bus.lcm"
        if log.exists() and log.stat().st_size > 100_000:
            break
        time.sleep(0.05)
    else:
        proc.kill()
        pytest.fail("the run did not start stepping within 20 s")
    return proc, out


def stop_and_wait(proc, pid, timeout):
    """SIGSTOPs pid (alive but silent), then waits for the run to end; the
    victim is continued and the launcher killed whatever happens. Returns the
    launcher's stderr and the seconds from the stop to its exit."""
    os.kill(pid, signal.SIGSTOP)
    t0 = time.monotonic()
    with reaped(proc):
        try:
            _, err = proc.communicate(timeout=timeout)
        finally:
            try:
                os.kill(pid, signal.SIGCONT)
            except ProcessLookupError:
                pass
    return err, time.monotonic() - t0


def test_killed_agent_fails_run_within_2s_naming_it(tmp_path):
    # Fixture
    proc, out = start_long_run(tmp_path)
    pids = agent_pids(proc.pid)
    victim_pid, victim = next((p, a) for p, a in pids.items() if a == 1)
    # Test
    os.kill(victim_pid, signal.SIGKILL)
    t_kill = time.monotonic()
    try:
        _, err = proc.communicate(timeout=10)
    finally:
        proc.kill()
    elapsed = time.monotonic() - t_kill
    # Assert
    assert proc.returncode not in (0, None)
    assert elapsed < 2.0, f"took {elapsed:.2f} s"
    assert f"agent {victim} (pid {victim_pid}) was killed by signal 9" in err
    assert processes_of_run(out) == []
    assert not [p for p in agent_pids() if p == victim_pid]
    assert read_log_fully(out / "log.lcm") > 0
    # summary.json says why (the plant, stopped by the launcher, only knew "interrupted")
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "agent died", s["status"]
    assert s["error"] == f"agent {victim} (pid {victim_pid}) was killed by signal 9 (Killed) during the run"


def open_files(pid: int, lowest: int = 0) -> dict[int, str]:
    """fd -> what it is (readlink of /proc/PID/fd/N: a path, pipe:[inode], socket:[inode])."""
    out = {}
    for e in Path(f"/proc/{pid}/fd").iterdir():
        if int(e.name) >= lowest:
            try:
                out[int(e.name)] = os.readlink(e)
            except OSError:
                pass  # closed meanwhile
    return out


@pytest.mark.parametrize("extra", [(), ("--log-control",)])
def test_children_inherit_none_of_the_launcher_s_descriptors(tmp_path, extra):
    """Every agent, the plant and the loggers held dat-sil's LCM pipe and socket (liblcm opens
    them without close-on-exec; so did QEMU behind a dat-pil-agent). Above 2 a child now has
    only its own, and with --log-control the report pipe's write end, which it is meant to have."""
    proc, out = start_long_run(tmp_path, extra=extra)
    with reaped(proc):
        mine = set(open_files(proc.pid, 3).values())
        kids = child_pids(proc.pid)
        assert len(kids) >= 5, kids
        for k in kids:
            env = dict(v.split("=", 1) for v in Path(f"/proc/{k}/environ").read_text().split("\0") if "=" in v)
            meant = int(env["DAT_DTP_TAP_REPORT_FD"]) if extra and "DAT_DTP_TAP_REPORT_FD" in env else -1
            shared = {fd: f for fd, f in open_files(k, 3).items() if f in mine and fd != meant}
            assert not shared, (k, Path(f"/proc/{k}/comm").read_text().strip(), shared)
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=20)


def test_children_start_with_default_signal_dispositions(tmp_path):
    """dat-sil ignores SIGPIPE and SIGXFSZ and catches SIGINT, SIGTERM and SIGHUP, which
    it blocks across fork(). What each child execs with (seen by --bin-dir wrappers
    that record their SigIgn and SigBlk, then exec the real programs): the agents and
    the plant have none of those ignored or blocked; the logger has SIGPIPE ignored (a
    Debian lcm-logger dies of a closed stderr otherwise) and nothing else. Kills the
    mutants that drop spawn's 'signal(SIGPIPE, SIG_DFL)' or 'signal(SIGXFSZ, SIG_DFL)'
    (a wrapper or another program inherited them ignored), which survived test_sil -k
    'closed_stderr or file_size_limit' before."""
    rec = tmp_path / "sigs"

    def wrapper(prog, check_only=""):
        return (f"#!/bin/sh\n{check_only}echo \"{prog} $(grep -E '^Sig(Ign|Blk):' /proc/self/status | tr '\\n' ' ')\""
                f" >> {rec}\nexec {BIN / prog} \"$@\"\n")
    res, out, bindir = run_small_with_wrapper(tmp_path, "dat-agent", wrapper("dat-agent", CHECK_ONLY_TO_THE_REAL_AGENT),
                                              also={"dat-plant": wrapper("dat-plant"), "dat-logger": wrapper("dat-logger")})
    assert res.returncode == 0, res.stderr
    seen = {}
    for line in rec.read_text().splitlines():
        m = re.fullmatch(r"(\S+) SigBlk:\s*([0-9a-f]+) SigIgn:\s*([0-9a-f]+) ", line)
        assert m, line
        seen.setdefault(m.group(1), []).append((int(m.group(2), 16), int(m.group(3), 16)))
    assert sorted((p, len(v)) for p, v in seen.items()) == [("dat-agent", 3), ("dat-logger", 1), ("dat-plant", 1)], seen

    def bits(*sigs):
        return sum(1 << (s - 1) for s in sigs)
    stop = bits(signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    watched = stop | bits(signal.SIGPIPE, signal.SIGXFSZ)
    for prog, masks in seen.items():
        for blk, ign in masks:
            assert blk & stop == 0, (prog, hex(blk))
            want = bits(signal.SIGPIPE) if prog == "dat-logger" else 0
            assert ign & watched == want, (prog, hex(ign))


def test_every_child_dies_with_a_killed_launcher(tmp_path):
    """SIGKILL of dat-sil itself (nothing of it runs to clean up): every child (agents,
    plant, logger) has PR_SET_PDEATHSIG and dies with it (README)."""
    proc, out = start_long_run(tmp_path)
    kids = child_pids(proc.pid)
    names = {k: Path(f"/proc/{k}/comm").read_text().strip() for k in kids}
    assert sorted(set(names.values())) == ["dat-agent", "dat-logger", "dat-plant"], names
    proc.kill()
    proc.communicate(timeout=10)

    def alive(pid):
        try:
            return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
        except (OSError, IndexError):
            return False  # gone
    t0 = time.monotonic()
    while time.monotonic() - t0 < 5 and any(alive(k) for k in kids):
        time.sleep(0.05)
    assert not [names[k] for k in kids if alive(k)], "left running after the launcher was killed"
    assert processes_of_run(out) == []
    # the plant's summary says why it stopped (dat-sil, which gives the reason otherwise, was gone:
    # the summary had "interrupted" and no error)
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["error"]) == ("interrupted", "the plant got signal 15 (Terminated); its parent process "
                                                        "(the launcher) is gone, so the run was stopped"), s


def test_agent_that_never_joins_is_named_after_the_join_timeout(tmp_path):
    """An agent process that runs but never says HELLO (here a wrapper that sleeps for
    agent 2) is named by the plant after its join timeout (10 s + 0.05 s per agent),
    and the run stops with nothing left running."""
    bindir = bin_dir_with(tmp_path, "dat-agent",
                          f"#!/bin/sh\ncase \" $* \" in *' --id 2 '*) exec sleep 120;; esac\nexec {BIN / 'dat-agent'} \"$@\"\n")
    out = tmp_path / "o"
    t0 = time.monotonic()
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), timeout=60)
    elapsed = time.monotonic() - t0
    assert res.returncode == 1, res.stderr
    assert "plant: agent(s) 2 did not join within 10.15 s" in res.stderr, res.stderr
    assert 10 < elapsed < 30, f"took {elapsed:.1f} s"
    # the launcher names the agent, its pid and its state, not the plant's exit code
    m = re.search(r"dat-sil: FAILED: agent 2 \(pid (\d+)\) did not join within 10\.15 s; it is sleeping", res.stderr)
    assert m, res.stderr
    assert "the plant (pid" not in res.stderr, res.stderr
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []
    s = json.loads((out / "summary.json").read_text())  # the plant's, with its reason
    assert (s["status"], s["error"], s["dat_achieved"]) == \
        ("agent silent", "agent(s) 2 did not join within 10.15 s", False), s
    assert s["steps_done"] == 0 and s["max_pos_err"] is None
    assert s["silent"] == {"agents": [2], "at_join": True, "timeout_s": 10.15}, s
    # the log's abort EVENT of the launcher agrees with the summary's status
    assert [r.split(": ")[1] for r in launcher_aborts(out / "log.lcm")] == ["agent silent"]


def test_a_plant_whose_agents_never_join_publishes_its_abort(tmp_path):
    """dat-plant by hand, no agent at all, --join-timeout 0.3: it names every agent as
    not joined (exit 3, summary "agent silent", at_join) and publishes EVENT abort
    "join timeout" on the run bus (what tells agents that did join to stop at once).
    Kills the mutant that drops publish_event(&c, "abort", "join timeout") from main's
    join loop, which survived test_sil -k never_joins and test_transport before."""
    import lcm
    from dat import event_t

    from sil_helpers import free_port_base
    prefix = f"DAT_T{os.getpid()}_"
    events = []
    lc = lcm.LCM()  # the plant's default run bus (ttl=0)
    sub = lc.subscribe(f"{prefix}EVENT", lambda ch, data: events.append(event_t.decode(data)))
    out = tmp_path / "o"
    out.mkdir()
    proc = subprocess.Popen([str(BIN / "dat-plant"), str(SCN / "good" / "small-alg1.scn"), "--run", "7",
                             "--prefix", prefix, "--out", str(out), "--port-base", str(free_port_base(5)),
                             "--join-timeout", "0.3"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    with reaped(proc):
        t0 = time.monotonic()
        while not events and time.monotonic() - t0 < 20:
            lc.handle_timeout(50)
            if proc.poll() is not None:
                lc.handle_timeout(500)  # what is still on its way
                break
        _, err = proc.communicate(timeout=20)
    lc.unsubscribe(sub)
    assert proc.returncode == 3, err
    assert err == "plant: agent(s) 0, 1, 2 did not join within 0.3 s\n", err
    assert events, "no EVENT from the plant"
    assert (events[0].run, events[0].step, events[0].kind, events[0].reason) == (7, 0, "abort", "join timeout")
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["steps_done"]) == ("agent silent", 0), s
    assert s["silent"] == {"agents": [0, 1, 2], "at_join": True, "timeout_s": 0.3}, s


@pytest.mark.parametrize("how", ["join timeout", "SIGTERM"])
def test_a_realtime_run_that_never_started_records_no_policy(tmp_path, how):
    """dat-plant --realtime by hand, no agent: stopped by its --join-timeout 0.3 (exit
    3, "agent silent") or by SIGTERM 0.3 s into the join (exit 130, "interrupted").
    It applied no scheduling policy and locked no memory, so summary.json's
    realtime.policy is null and memory_locked false (it wrote "policy": "" before)."""
    from sil_helpers import free_port_base
    out = tmp_path / "o"
    out.mkdir()
    args = [str(BIN / "dat-plant"), str(SCN / "good" / "small-alg1.scn"), "--run", "7",
            "--prefix", f"DAT_T{os.getpid()}_", "--out", str(out), "--port-base", str(free_port_base(5)),
            "--realtime", "--join-timeout", "0.3" if how == "join timeout" else "30"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    with reaped(proc):
        if how == "SIGTERM":
            time.sleep(0.3)
            proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=20)
    assert proc.returncode == (3 if how == "join timeout" else 130), err
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["steps_done"]) == ("agent silent" if how == "join timeout" else "interrupted", 0), s
    rt = s["realtime"]
    assert (rt["policy"], rt["memory_locked"], rt["plant_periods"], rt["plant_missed"]) == (None, False, 0, 0), rt


def test_a_plant_starts_no_run_before_the_last_agent_joined(tmp_path):
    """dat-plant by hand (n = 3), HELLOs of agents 0 and 1 sent into its inbox every
    20 ms, none of agent 2: the plant never starts the run (no EVENT start) and, after
    its --join-timeout 0.5, names agent 2 alone as not joined (summary "silent" at_join).
    Kills the mutant 'c.num_joined < g_scn.n' -> 'c.num_joined < g_scn.n - 1' in main's
    join loop (it started with agent 2 missing), which survived test_sil -k small_run
    and test_transport -k hundred_agents before."""
    import socket
    import struct

    import lcm
    from dat import event_t, hello_t

    from sil_helpers import free_port_base
    prefix = f"DAT_T{os.getpid()}_"
    base = free_port_base(5)
    events = []
    lc = lcm.LCM()  # the plant's default run bus (ttl=0)
    sub = lc.subscribe(f"{prefix}EVENT", lambda ch, data: events.append(event_t.decode(data).kind))
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    hellos = []
    for agent, nb in ((0, [1, 2]), (1, [0, 2])):
        h = hello_t()
        h.run, h.agent, h.pid, h.algorithm, h.dim = 7, agent, 0, 1, 2
        h.num_neighbors, h.neighbor, h.arith = 2, nb, "double"
        hellos.append(struct.pack(">II", 0x4C433032, agent) + f"{prefix}HELLO".encode() + b"\0" + h.encode())
    out = tmp_path / "o"
    out.mkdir()
    proc = subprocess.Popen([str(BIN / "dat-plant"), str(SCN / "good" / "small-alg1.scn"), "--run", "7",
                             "--prefix", prefix, "--out", str(out), "--port-base", str(base),
                             "--join-timeout", "0.5", "--agent-timeout", "0.5"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    with reaped(proc):
        t0 = time.monotonic()
        while proc.poll() is None and time.monotonic() - t0 < 20:
            for pkt in hellos:
                sock.sendto(pkt, ("239.255.76.67", base))
            lc.handle_timeout(20)
        lc.handle_timeout(300)  # what is still on its way
        _, err = proc.communicate(timeout=20)
    lc.unsubscribe(sub)
    sock.close()
    assert proc.returncode == 3, err
    assert err == "plant: agent(s) 2 did not join within 0.5 s\n", err
    assert "start" not in events and "abort" in events, events
    s = json.loads((out / "summary.json").read_text())
    assert s["silent"] == {"agents": [2], "at_join": True, "timeout_s": 0.5}, s


def test_an_agent_that_exits_0_before_joining_fails_the_run_at_once(tmp_path):
    """An agent (here a wrapper) that exits 0 at once never joins. dat-agent exits 0
    only for the plant's end or abort, so dat-sil fails the run at once, naming it
    (it let the plant wait its whole join timeout, 10.2 s here, 10 + 0.05 n s, and
    only noted the exit afterwards)."""
    bindir = bin_dir_with(tmp_path, "dat-agent",
                          f"#!/bin/sh\ncase \" $* \" in *' --id 2 '*) exit 0;; esac\nexec {BIN / 'dat-agent'} \"$@\"\n")
    out = tmp_path / "o"
    t0 = time.monotonic()
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), timeout=60)
    assert res.returncode == 1, res.stderr
    assert re.search(r"dat-sil: FAILED: agent 2 \(pid \d+\) exited with code 0 \d\.\d\d s after its start, before "
                     r"the run started and with no end or abort from the plant \(dat-agent exits 0 only for those\)",
                     res.stderr), res.stderr
    assert time.monotonic() - t0 < 8, "waited for the plant's join timeout"
    assert "did not join" not in res.stderr, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "agent died" and s["dat_achieved"] is False, s
    assert [r.split(": ")[1] for r in launcher_aborts(out / "log.lcm")] == ["agent died"]
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


def run_with_agent_exiting_mid_run(tmp_path, agent: int, code: int, after_s: float = 1, duration: int = 30):
    """A run of `duration` s in which agent `agent` is a wrapper that runs
    dat-agent for `after_s` s, kills it and exits with `code`. Returns
    (result, out, bindir)."""
    bindir = bin_dir_with(tmp_path, "dat-agent",
                          f"#!/bin/sh\n{CHECK_ONLY_TO_THE_REAL_AGENT}case \" $* \" in *' --id {agent} '*) "
                          f"{BIN / 'dat-agent'} \"$@\" & sleep {after_s}; kill -9 $!; exit {code};; esac\n"
                          f"exec {BIN / 'dat-agent'} \"$@\"\n")
    scn = tmp_path / "long.scn"
    scn.write_text(re.sub(r"(?m)^duration\s*=.*$", f"duration = {duration}", (SCN / "good" / "small-alg1.scn").read_text()))
    out = tmp_path / "o"
    return run_sil(scn, out, "--bin-dir", str(bindir), timeout=60), out, bindir


def test_an_agent_that_exits_0_mid_run_is_noted(tmp_path):
    """An agent (a wrapper) that exits 0 in the middle of the run: the plant names
    it as silent after its agent timeout (1 s), and the launcher adds that it had
    exited with code 0 a second before the others (which exit together on the
    plant's abort)."""
    res, out, bindir = run_with_agent_exiting_mid_run(tmp_path, 2, 0)
    assert res.returncode == 1, res.stderr
    assert re.search(r"dat-sil: note: agent 2 \(pid \d+\) exited with code 0 \d+\.\d\d s after the start", res.stderr), \
        res.stderr
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


def run_with_agent_1_exiting_at_once(tmp_path, code: int):
    """small-alg1 with agent 1 a wrapper that exits `code` at once (the others the real
    dat-agent). Returns the dat-sil result, the output directory and the wrapper's."""
    return run_small_with_wrapper(
        tmp_path, "dat-agent", f"#!/bin/sh\ncase \" $* \" in *' --id 1 '*) exit {code};; esac\nexec {BIN / 'dat-agent'} \"$@\"\n")


def test_an_agent_that_exits_3_at_once_is_named_not_the_plant(tmp_path):
    """dat-agent's exit code 3 means "no message from the plant for my timeout",
    which cannot happen before the shortest of its timeouts (5 s here). An agent
    (a wrapper) that exits 3 at once died: it is named, the plant is not blamed
    (the launcher said "the plant went silent" 0.1 s into the run)."""
    res, out, bindir = run_with_agent_1_exiting_at_once(tmp_path, 3)
    assert res.returncode == 1, res.stderr
    assert re.search(r"dat-sil: FAILED: agent 1 \(pid \d+\) exited with code 3 before the run started, while the plant "
                     r"waited for every agent to join \(\d+\.\d\d s after its start: too soon for dat-agent's plant timeout of 5 s, so not its code 3\)", res.stderr), res.stderr
    assert "went silent" not in res.stderr, res.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "agent died"
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


@pytest.mark.parametrize("code", [128, 160])
def test_an_exit_code_just_outside_128_plus_a_signal_is_named_as_a_plain_exit(tmp_path, code):
    """The project's programs exit 128 + N (N = 1..31) when stopped by signal N, and
    dat-sil names the signal; 128 and 160 (128 + 32) are no such code. An agent (a
    wrapper) that exits with one at once is named with its plain exit code. Kills the
    mutants 'code > 128' -> 'code >= 128' and 'code < 128 + 32' -> 'code <= 128 + 32'
    in describe_status ("128 + 0: stopped by SIG?"), which survived test_sil before."""
    res, out, bindir = run_with_agent_1_exiting_at_once(tmp_path, code)
    assert res.returncode == 1, res.stderr
    assert re.search(rf"^dat-sil: FAILED: agent 1 \(pid \d+\) exited with code {code} before the run started, "
                     r"while the plant waited for every agent to join$", res.stderr, re.M), res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "agent died" and s["error"].endswith(f"exited with code {code} before the run started, "
                                                               "while the plant waited for every agent to join"), s
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


def test_with_another_logger_an_agent_that_dies_at_once_is_not_said_to_die_during_the_run(tmp_path):
    """With --logger /usr/bin/lcm-logger dat-sil cannot tell from the log whether the
    plant's start was logged (lcm-logger does not flush every 10 ms): an agent (a
    wrapper) that exits 1 at once, before any start, is named with its exit and no
    phase, not "during the run". Kills the mutant 'started > 0 ? " during the run"'
    -> 'started != 0 ? ...' (the unknown -1 read as started), which survived the
    suite before."""
    if not Path("/usr/bin/lcm-logger").exists():
        pytest.skip("lcm-logger not installed")
    bindir = bin_dir_with(tmp_path, "dat-agent",
                          f"#!/bin/sh\ncase \" $* \" in *' --id 1 '*) exit 1;; esac\nexec {BIN / 'dat-agent'} \"$@\"\n")
    out = tmp_path / "o"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), "--logger", "/usr/bin/lcm-logger",
                  timeout=60)
    assert res.returncode == 1, res.stderr
    assert re.search(r"^dat-sil: FAILED: agent 1 \(pid \d+\) exited with code 1$", res.stderr, re.M), res.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "agent died"
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


def log_events(log: Path) -> list[tuple[str, int, str]]:
    """(kind, step, reason) of every EVENT in a run's log."""
    import dat
    import lcm
    out = []
    for ev in lcm.EventLog(str(log), "r"):
        if ev.channel.endswith("_EVENT"):
            m = dat.event_t.decode(ev.data)
            out.append((m.kind, m.step, m.reason))
    return out


def test_an_agent_that_exits_3_alone_mid_run_is_named_not_the_plant(tmp_path):
    """One agent (a wrapper) exits 3, dat-agent's code for "no message from the
    plant", 6 s into a run the plant goes on stepping: the other agents still
    hear the plant, so it is not silent. The launcher said "the plant went
    silent" (status "plant silent"); it names the agent."""
    res, out, _ = run_with_agent_exiting_mid_run(tmp_path, 0, 3, after_s=6, duration=300)
    assert res.returncode == 1, res.stderr
    assert re.search(r"dat-sil: FAILED: agent 0 \(pid \d+\) exited with code 3 during the run \(dat-agent's code for no "
                     r"message from the plant for its timeout, 5 s, or 25\.3 s before step 0; but the other agents did "
                     r"not exit so: the plant was not silent to them\)", res.stderr), res.stderr
    assert "went silent" not in res.stderr, res.stderr
    s = json.loads((out / "summary.json").read_text())
    # the plant's own finding (agent 0 silent for its 1 s) if it came first, else the launcher's
    assert s["status"] in ("agent died", "agent silent") and s["steps_done"] > 5000, s


def test_an_agent_that_exits_1_after_the_end_is_named_after_the_end(tmp_path):
    """A wrapper that lets dat-agent finish the run (exit 0), then exits 1 (as
    valgrind --error-exitcode would): the run fails, and the launcher says the
    agent exited after the end, not "during the run"."""
    bindir = bin_dir_with(tmp_path, "dat-agent",
                          f"#!/bin/sh\n{CHECK_ONLY_TO_THE_REAL_AGENT}"
                          f"case \" $* \" in *' --id 0 '*) {BIN / 'dat-agent'} \"$@\"; exit 1;; esac\n"
                          f"exec {BIN / 'dat-agent'} \"$@\"\n")
    out = tmp_path / "o"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), timeout=60)
    assert res.returncode == 1, res.stderr
    assert re.search(r"dat-sil: FAILED: agent 0 \(pid \d+\) exited with code 1 after the end of the run "
                     r"\(\d+\.\d\d s after its start\)", res.stderr), res.stderr
    assert "during the run" not in res.stderr, res.stderr
    events = log_events(out / "log.lcm")
    assert ("end", 1000, "ok") in events and [e[0] for e in events if e[1] == -1 and e[0] != "probe"] == ["abort"], events


def test_an_agent_that_exits_1_after_the_end_is_named_so_while_the_plant_takes_1_5_s_to_exit(tmp_path):
    """As above, with a plant (a wrapper) that exits 1.5 s after the real plant's end
    with its code (a real-time plant waits up to 2 s for the agents' statistics):
    once the other agents have exited 0 (the plant's EVENT end), dat-sil waits up to
    2.5 s for the plant's exit, so agent 0's exit 1 is still named as after the end,
    not "during the run". Kills the mutant '#define SETTLE_END_S 2.5' -> 0.5, which
    survived test_sil -k 'after_the_end or realtime or statistics' before."""
    bindir = bin_dir_with(tmp_path, "dat-agent",
                          f"#!/bin/sh\n{CHECK_ONLY_TO_THE_REAL_AGENT}"
                          f"case \" $* \" in *' --id 0 '*) {BIN / 'dat-agent'} \"$@\"; exit 1;; esac\n"
                          f"exec {BIN / 'dat-agent'} \"$@\"\n",
                          also={"dat-plant": f"#!/bin/sh\n{BIN / 'dat-plant'} \"$@\"\nrc=$?\nsleep 1.5\nexit $rc\n"})
    out = tmp_path / "o"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), timeout=60)
    assert res.returncode == 1, res.stderr
    assert re.search(r"^dat-sil: FAILED: agent 0 \(pid \d+\) exited with code 1 after the end of the run "
                     r"\(\d+\.\d\d s after its start\)$", res.stderr, re.M), res.stderr
    assert "during the run" not in res.stderr, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["steps_done"], s["dat_achieved"]) == ("agent died", s["steps"], False), s
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


def test_a_plant_that_does_not_exit_after_the_end_is_named(tmp_path):
    """A plant (a wrapper) that writes its summary and then hangs: every agent
    has exited 0 at the end. dat-sil waited for ever; it names the plant 5 s
    after the agents' exit."""
    bindir = bin_dir_with(tmp_path, "dat-plant", f"#!/bin/sh\n{BIN / 'dat-plant'} \"$@\"\nexec sleep 300\n")
    out = tmp_path / "o"
    t0 = time.monotonic()
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), timeout=60)
    elapsed = time.monotonic() - t0
    assert res.returncode == 1, res.stderr
    assert 5 < elapsed < 20, f"took {elapsed:.1f} s"
    assert re.search(r"dat-sil: FAILED: the plant \(pid \d+\) has not exited 5 s after every agent exited with code 0; "
                     r"it is sleeping", res.stderr), res.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "plant failed"
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


@pytest.mark.parametrize("what", ["no summary", "not ok"])
def test_a_plant_that_exits_0_without_an_ok_summary_fails_with_the_abort_in_the_log(tmp_path, what):
    """dat-plant exits 0 only after an "ok" summary. A plant (a wrapper) that
    exits 0 without one, or with another status, fails the run at once, named
    with its pid, and the log's abort EVENT says so (the check came after the
    log was closed: no abort, and first "3 agent(s) did not stop within 2 s of
    the end" of a run that had not ended; a summary saying "agent silent" passed)."""
    if what == "no summary":
        script = "#!/bin/sh\nexit 0\n"
    else:  # the real plant's run, its summary then made to say otherwise
        script = (f"#!/bin/sh\n{BIN / 'dat-plant'} \"$@\"\n"
                  f"{SH_OUT_DIR}"
                  "sed -i 's/\"status\": \"ok\"/\"status\": \"agent silent\"/' \"$d/summary.json\"\nexit 0\n")
    res, out, bindir = run_small_with_wrapper(tmp_path, "dat-plant", script)
    assert res.returncode == 1, res.stderr
    want = ("but wrote no" if what == "no summary" else 'but its summary.json says status "agent silent"')
    assert re.search(rf"dat-sil: FAILED: the plant \(pid \d+\) exited with code 0,? {want}", res.stderr), res.stderr
    assert "did not stop within 2 s of the end" not in res.stderr, res.stderr
    assert [r.split(": ")[1] for r in launcher_aborts(out / "log.lcm")] == ["plant failed"]


def test_a_failed_run_keeps_the_error_the_plant_wrote_and_adds_none(tmp_path):
    """A plant (a wrapper) that completes the run, adds an "error" of its own to its
    "ok" summary and exits 1: the run fails ("plant failed", dat_achieved false), and
    summary.json keeps the plant's error as its only "error" key (the launcher's is
    added only when the plant wrote none). Kills the mutant summary_mark_failed
    'if (!strstr(text, "\\n  \\"error\\": ")) {' -> 'if (1) {' (a second "error" key,
    whose value a JSON reader takes), which survived test_sil -k 'killed or
    every_child or stopped_agent or never_joins or silent_plant' before."""
    script = (f"#!/bin/sh\n{BIN / 'dat-plant'} \"$@\"\n"
              f"{SH_OUT_DIR}"
              "sed -i 's/^  \"status\": \"ok\",$/&\\n  \"error\": \"the wrapper says so\",/' \"$d/summary.json\"\n"
              "exit 1\n")
    res, out, bindir = run_small_with_wrapper(tmp_path, "dat-plant", script)
    assert res.returncode == 1, res.stderr
    assert re.search(r"^dat-sil: FAILED: the plant \(pid \d+\) exited with code 1$", res.stderr, re.M), res.stderr
    text = (out / "summary.json").read_text()
    assert text.count('\n  "error": ') == 1, text
    s = json.loads(text)
    assert (s["status"], s["error"], s["dat_achieved"]) == ("plant failed", "the wrapper says so", False), s
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


def test_the_plant_s_error_is_read_back_unescaped(tmp_path):
    """A plant (a wrapper) that stops the run with exit 3 and a summary whose status is
    not "agent silent" and whose error has JSON escapes (a quote, a backslash, a tab as
    \\u0009): dat-sil fails the run in the plant's words, unescaped, with its status.
    Kills the mutants json_string_of 'buf[k++] = v[1]; v += 2;' -> 'buf[k++] = v[0];
    v += 1;' and the one that drops its \\u branch ('u0009'), which survived test_sil
    -k 'core_error or diverging or stopped_agent or never_joins' before."""
    script = (f"#!/bin/sh\n{SH_OUT_DIR}"
              "printf '{\\n  \"status\": \"agent error\",\\n  \"error\": \"a \\\\\"b\\\\\" \\\\\\\\ c\\\\u0009d\"\\n}\\n' "
              "> \"$d/summary.json\"\nexit 3\n")
    res, out, bindir = run_small_with_wrapper(tmp_path, "dat-plant", script)
    text = (out / "summary.json").read_text()
    assert json.loads(text)["error"] == 'a "b" \\ c\td', text
    assert res.returncode == 1, res.stderr
    assert re.search(r'^dat-sil: FAILED: a "b" \\ c\td \(found by the plant, pid \d+, which stopped the run\)$',
                     res.stderr, re.M), res.stderr
    aborts = launcher_aborts(out / "log.lcm")
    assert len(aborts) == 1 and aborts[0].startswith('dat-sil: agent error: a "b" \\ c\td (found by'), aborts


def test_a_run_stopped_before_every_agent_joined_logs_no_start(tmp_path):
    """An agent (a wrapper) that exits 1 after a second without joining: the
    launcher stops the plant in its join. The plant published EVENT start (and
    wrote arith and a wall time of 2e-6 s) for a run that never started."""
    bindir = bin_dir_with(tmp_path, "dat-agent",
                          f"#!/bin/sh\n{CHECK_ONLY_TO_THE_REAL_AGENT}case \" $* \" in *' --id 0 '*) sleep 1; exit 1;; esac\n"
                          f"exec {BIN / 'dat-agent'} \"$@\"\n")
    out = tmp_path / "o"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), timeout=60)
    assert res.returncode == 1, res.stderr
    kinds = [k for k, _, _ in log_events(out / "log.lcm")]
    assert "start" not in kinds and kinds.count("abort") == 2, kinds
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["steps_done"]) == ("agent died", 0), s


def test_a_run_that_never_stepped_has_no_errors_even_when_its_window_is_the_whole_run(tmp_path):
    """error_window = duration (the window starts at step 0) and an agent that
    never joins: the plant, stopped in its join, measured nothing, so its
    summary has null errors (n/a in the result line), not max_pos_err = 0 (read
    as perfect tracking) and final errors against an avg r it never computed."""
    scn = scenario_with(tmp_path, "whole-window", error_window="1")
    bindir = bin_dir_with(tmp_path, "dat-agent",
                          f"#!/bin/sh\n{CHECK_ONLY_TO_THE_REAL_AGENT}case \" $* \" in *' --id 0 '*) sleep 1; exit 1;; esac\n"
                          f"exec {BIN / 'dat-agent'} \"$@\"\n")
    out = tmp_path / "o"
    res = run_sil(scn, out, "--bin-dir", str(bindir), timeout=60)
    assert res.returncode == 1, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert "written_by" not in s and s["steps_done"] == 0 and s["error_window_s"] == 1, s
    assert [s[k] for k in ("max_pos_err", "max_vel_err", "error_window_done_s", "final_pos_err", "final_vel_err",
                      "max_sum_drift")] == [None] * 6, s
    line = subprocess.run([str(VENV_BIN / "dat-summary"), str(out)], capture_output=True, text=True, env=ENV,
                          timeout=60).stdout
    assert "max_pos_err=n/a max_vel_err=n/a" in line, line


def test_what_a_wrapper_started_is_stopped_with_it(tmp_path):
    """A logger wrapper that does not exec dat-logger: the launcher signalled
    the wrapper's pid only, and the real logger ran on after dat-sil had exited,
    with the log open. Every child's process group is signalled now."""
    pidfile = tmp_path / "logger.pid"
    bindir = bin_dir_with(tmp_path, "dat-logger",
                          f"#!/bin/sh\n{BIN / 'dat-logger'} \"$@\" & echo $! > {pidfile}\nwait $!\n")
    out = tmp_path / "o"
    gone = False
    try:
        res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), timeout=60)
        # the shell, stopped by the group's SIGINT while it waits, is "killed by signal 2": the run
        # says its log may miss messages (the real logger, which exited 0, has them all)
        assert res.returncode == 1 and "logger (run bus)" in res.stderr and "killed by signal 2" in res.stderr, \
            res.stderr
        pid = int(pidfile.read_text())
        deadline = time.monotonic() + 2
        while time.monotonic() < deadline:
            try:
                # a zombie has exited: orphaned, it waits for a pid 1 that may never reap it
                state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
            except (OSError, IndexError):
                state = "gone"
            if state in ("gone", "Z"):
                gone = True
                break
            time.sleep(0.05)
        else:
            pytest.fail("the wrapper's dat-logger outlived dat-sil")
    finally:
        # whatever failed above, the logger this test's wrapper started does not outlive the test
        # (not signalled once it is known to be gone: its pid may be another process's by then)
        if not gone and pidfile.exists() and pidfile.read_text().strip():
            try:
                os.kill(int(pidfile.read_text()), signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_an_agent_stopped_by_sigterm_is_said_so(tmp_path):
    """dat-agent exits 128 + N when stopped by signal N: the launcher said
    "exited with code 143", and now says which signal."""
    proc, out = start_long_run(tmp_path)
    with reaped(proc):
        pids = child_pids(proc.pid, "dat-agent")
        assert len(pids) == 3, pids
        os.kill(sorted(pids)[1], signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 1, err
    assert re.search(r"dat-sil: FAILED: agent \d \(pid \d+\) exited with code 143 \(128 \+ 15: stopped by SIGTERM\) "
                     r"during the run", err), err


def test_a_plant_that_never_starts_the_run_is_named_after_the_agents_join_timeout(tmp_path):
    """A plant that hangs before step 0 (a wrapper that sleeps): the agents give up
    after their --join-timeout, which dat-sil sets to twice the plant's join
    timeout + 5 s (25.3 s at n = 3; it was a fixed 120 s), and the plant is named.
    Agent 2 starts 1.5 s after the others (as agents do at large n, whose spawn
    takes seconds): its exit 3 comes that much later, and the plant is still
    the one named (a 0.5 s wait for the others' exits named agent 0 as died)."""
    bindir = bin_dir_with(tmp_path, "dat-plant", "#!/bin/sh\nexec sleep 300\n",
                          also={"dat-agent": f"#!/bin/sh\ncase \" $* \" in *' --id 2 '*) sleep 1.5;; esac\n"
                                             f"exec {BIN / 'dat-agent'} \"$@\"\n"})
    out = tmp_path / "o"
    t0 = time.monotonic()
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), timeout=90)
    elapsed = time.monotonic() - t0
    assert res.returncode == 1, res.stderr
    assert 25 < elapsed < 45, f"took {elapsed:.1f} s"
    assert re.search(r"agent \d: no message from the plant for 25\.3 s, before its first SENSOR \(--join-timeout\); "
                     r"exiting", res.stderr), res.stderr
    assert re.search(r"dat-sil: FAILED: the plant \(pid \d+\) went silent: agent \d \(pid \d+\) exited with code 3 "
                     r"before the run started \(no message from the plant for its --join-timeout\); the plant is",
                     res.stderr), res.stderr
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []
    assert json.loads((out / "summary.json").read_text())["status"] == "plant silent"


def test_sigint_stops_everything_and_keeps_log_readable(tmp_path):
    proc, out = start_long_run(tmp_path)
    ours = set(agent_pids(proc.pid))
    assert len(ours) >= 3
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=10)
    assert proc.returncode == 130, err
    still = set(agent_pids()) & ours
    assert not still
    assert processes_of_run(out) == []
    assert read_log_fully(out / "log.lcm") > 0
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["error"]) == ("interrupted", "dat-sil got signal 2 (Interrupt); every process was stopped")


def test_sigterm_is_named_in_the_summary(tmp_path):
    """SIGTERM (a service manager, kill) stops the run as Ctrl-C does, exit 130;
    the summary's error says which signal it was."""
    proc, out = start_long_run(tmp_path)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=10)
    assert proc.returncode == 130, err
    assert processes_of_run(out) == []
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["error"], s["dat_achieved"]) == \
        ("interrupted", "dat-sil got signal 15 (Terminated); every process was stopped", False), s


def test_agents_leave_a_silent_plant_after_the_plant_timeout(tmp_path):
    """SIGSTOP the plant: alive for the launcher, silent for the agents. Each agent,
    waiting for its next SENSOR, exits after 5 s without a message from the plant
    (its default --plant-timeout; it checks at least every 100 ms), and the run
    fails naming that; nothing is left running."""
    proc, out = start_long_run(tmp_path)
    plants = child_pids(proc.pid, "dat-plant")
    assert len(plants) == 1, plants
    ours = set(agent_pids(proc.pid))
    err, elapsed = stop_and_wait(proc, plants[0], 20)
    assert proc.returncode not in (0, None)
    assert 4.9 < elapsed < 8, f"took {elapsed:.2f} s"
    assert re.search(r"agent \d+: no message from the plant for 5 s \(at step \d+\); exiting", err), err
    # the launcher names the plant as the cause, and its state
    assert re.search(rf"dat-sil: FAILED: the plant \(pid {plants[0]}\) went silent: agent \d+ \(pid \d+\) "
                     r"exited with code 3 during the run \(no message from the plant for its --plant-timeout\); the plant is stopped",
                     err), err
    assert not set(agent_pids()) & ours
    assert processes_of_run(out) == []
    # the stopped plant is continued with its SIGTERM and writes its summary (the steps it did), with
    # the launcher's status and reason (it was killed after the grace, and the launcher wrote one)
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "plant silent" and s["dat_achieved"] is False, s
    assert "written_by" not in s and s["steps_done"] > 0 and s["max_pos_err"] is None, s
    assert "of SIGTERM: sent SIGKILL" not in err, err
    assert re.match(rf"the plant \(pid {plants[0]}\) went silent", s["error"]), s["error"]


def test_a_plant_stopped_mid_step_then_terminated_judges_no_agent(tmp_path):
    """The plant waits in a step for agent 1 (SIGSTOPped), is itself stopped past its
    agent timeout (1 s), then gets SIGTERM and SIGCONT, as dat-sil's stop_workers sends
    them: it is interrupted, and the wait the signal cut short names no agent. (It said
    "agent silent", agent 1, counting the seconds it was stopped as the agents'
    silence; test_agents_leave_a_silent_plant_after_the_plant_timeout failed so when the
    plant was stopped while it sent a step's SENSORs.)"""
    proc, out = start_long_run(tmp_path)
    plant = child_pids(proc.pid, "dat-plant")[0]
    agent1 = next(p for p, a in agent_pids(proc.pid).items() if a == 1)
    with reaped(proc):
        try:
            os.kill(agent1, signal.SIGSTOP)
            time.sleep(0.3)  # the plant waits for agent 1's command (its agent timeout: 1 s)
            os.kill(plant, signal.SIGSTOP)
            time.sleep(1.5)
            os.kill(plant, signal.SIGTERM)
            os.kill(plant, signal.SIGCONT)
            _, err = proc.communicate(timeout=20)
        finally:
            for p in (agent1, plant):
                try:
                    os.kill(p, signal.SIGCONT)
                except ProcessLookupError:
                    pass
    assert proc.returncode not in (0, None)
    assert "no command from agent(s)" not in err, err
    assert re.search(rf"dat-sil: FAILED: the plant \(pid {plant}\) exited with code 130 \(its code for SIGINT, "
                     r"SIGTERM or SIGHUP: a signal from outside dat-sil stopped it\)", err), err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] != "agent silent" and "silent" not in s, s
    assert s["steps_done"] > 0 and s["dat_achieved"] is False, s
    assert processes_of_run(out) == []


def test_an_agent_stopped_past_its_join_timeout_then_terminated_judges_no_plant():
    """A dat-agent waiting for its first SENSOR, stopped past its --join-timeout and
    continued with SIGTERM (as dat-sil stops a run), exits for the signal (143), not
    with its code for a silent plant (3, "no message from the plant", which it said)."""
    from sil_helpers import free_port_base
    base = free_port_base(4)
    argv = [str(BIN / "dat-agent"), "--id", "0", "--n", "2", "--algorithm", "1", "--p", "2", "--neighbors", "1",
            "--alpha", "20", "--beta", "400", "--gamma", "5", "--dt", "0.001", "--run", "7",
            "--url", f"udpm://239.255.76.67:{base + 1}?ttl=0", "--port-base", str(base),
            "--plant-timeout", "1", "--join-timeout", "1"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
                            stdin=subprocess.DEVNULL)
    with reaped(proc):
        time.sleep(0.3)  # it joins (its HELLOs go to a plant that is not there)
        assert proc.poll() is None
        os.kill(proc.pid, signal.SIGSTOP)
        time.sleep(1.5)
        os.kill(proc.pid, signal.SIGTERM)
        os.kill(proc.pid, signal.SIGCONT)
        _, err = proc.communicate(timeout=10)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "no message from the plant" not in err, err


def test_a_sighup_to_the_plant_or_an_agent_stops_it_as_sigterm_does(tmp_path):
    """SIGHUP (a closed terminal) is one of the stop signals of the plant and the agents, as of
    dat-sil: the plant writes its summary (the steps it did) and exits 130, an agent exits 129.
    (Both were killed by it: the plant's summary was dat-sil's, 'the plant wrote no summary'.)"""
    proc, out = start_long_run(tmp_path)
    plant = child_pids(proc.pid, "dat-plant")[0]
    with reaped(proc):
        os.kill(plant, signal.SIGHUP)
        _, err = proc.communicate(timeout=20)
    assert re.search(rf"the plant \(pid {plant}\) exited with code 130 \(its code for SIGINT, SIGTERM or SIGHUP",
                     err), err
    s = json.loads((out / "summary.json").read_text())
    assert "written_by" not in s and s["steps_done"] > 0 and s["status"] == "plant failed", s
    (tmp_path / "agent").mkdir()
    proc, out = start_long_run(tmp_path / "agent")
    victim, who = next(iter(agent_pids(proc.pid).items()))
    with reaped(proc):
        os.kill(victim, signal.SIGHUP)
        _, err = proc.communicate(timeout=20)
    assert re.search(rf"agent {who} \(pid {victim}\) exited with code 129", err), err


def test_a_sigterm_to_a_realtime_plant_is_its_exit_130(tmp_path):
    """SIGTERM to the plant of a real-time run: it stops as interrupted, writes its
    summary (the steps it integrated) and exits 130, which dat-sil names as its code for
    a signal from outside. Kills the mutant 'return 130' -> 'return 3' for g_signal in
    realtime_run, which survived test_sil -k interrupted_realtime before (there dat-sil
    gets the signal and says 130 itself)."""
    proc, out = start_long_run(tmp_path, extra=("--realtime", "--rt-priority", "0"))
    plant = child_pids(proc.pid, "dat-plant")[0]
    with reaped(proc):
        os.kill(plant, signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode not in (0, None), err
    assert re.search(rf"the plant \(pid {plant}\) exited with code 130 \(its code for SIGINT, SIGTERM or SIGHUP",
                     err), err
    s = json.loads((out / "summary.json").read_text())
    assert "written_by" not in s and s["steps_done"] > 0 and s["mode"] == "realtime", s
    assert processes_of_run(out) == []


def test_a_plant_killed_just_after_an_agent_is_also_named(tmp_path):
    """Agent 1 killed (SIGKILL), the plant 0.2 s later, within the 0.5 s dat-sil waits
    after an agent's death for what follows: the run fails naming the agent, and the
    plant's death, which that wait reaped, is named after it ("also:"), not lost. Kills
    the mutant that drops settle's 'fprintf(stderr, "dat-sil: also: the plant (pid %d)
    %s\n", ...)', which survived test_sil -k killed before."""
    proc, out = start_long_run(tmp_path)
    victim = next(p for p, a in agent_pids(proc.pid).items() if a == 1)
    plant = child_pids(proc.pid, "dat-plant")
    assert len(plant) == 1, plant
    with reaped(proc):
        os.kill(victim, signal.SIGKILL)
        time.sleep(0.2)
        os.kill(plant[0], signal.SIGKILL)
        _, err = proc.communicate(timeout=20)
    assert proc.returncode == 1, err
    assert f"dat-sil: FAILED: agent 1 (pid {victim}) was killed by signal 9 (Killed) during the run\n" in err, err
    assert f"dat-sil: also: the plant (pid {plant[0]}) was killed by signal 9 (Killed)\n" in err, err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "agent died", s
    assert processes_of_run(out) == []


def test_killed_plant_fails_the_run_naming_it(tmp_path):
    proc, out = start_long_run(tmp_path)
    plants = child_pids(proc.pid, "dat-plant")
    assert len(plants) == 1, plants
    os.kill(plants[0], signal.SIGKILL)
    t0 = time.monotonic()
    with reaped(proc):
        _, err = proc.communicate(timeout=20)
    assert proc.returncode == 1, err
    assert time.monotonic() - t0 < 5
    assert f"dat-sil: FAILED: the plant (pid {plants[0]}) was killed by signal 9" in err, err
    assert processes_of_run(out) == []
    assert read_log_fully(out / "log.lcm") > 0
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "plant failed" and s["dat_achieved"] is False, s
    assert s["error"].startswith(f"the plant (pid {plants[0]}) was killed by signal 9"), s["error"]


@pytest.mark.parametrize("log_control", [False, True], ids=["run-bus", "control-tap"])
def test_stopped_logger_is_named_within_the_logger_timeout(tmp_path, log_control):
    """SIGSTOP a logger: alive for the launcher but writing nothing, so the run's
    messages would be lost once its socket buffer fills. The launcher's probe
    (an EVENT every second that must reach the log) catches it within
    --logger-timeout, names it and its state, and fails the run; the logger is
    continued so that it drains, and log.lcm reads to its end."""
    extra = ["--logger-timeout", "3"] + (["--log-control"] if log_control else [])
    proc, out = start_long_run(tmp_path, extra=extra)
    loggers = child_pids(proc.pid, "dat-logger")
    assert len(loggers) == (2 if log_control else 1), loggers
    part = ".log-control.lcm" if log_control else ".log-bus.lcm"  # the log the victim writes
    victim = next(p for p in loggers if part in Path(f"/proc/{p}/cmdline").read_bytes().decode(errors="replace"))
    err, elapsed = stop_and_wait(proc, victim, 20)
    assert proc.returncode == 1, err
    # within the timeout and one probe period (1 s), with 1.5 s to spare for a loaded machine;
    # twice the timeout would be 6 s and more
    assert 2.9 < elapsed < 5.5, f"took {elapsed:.2f} s"
    which = "control tap" if log_control else "run bus"
    assert re.search(rf"dat-sil: FAILED: logger \({which}\) \(pid {victim}\) has not written the launcher's "
                     r"probe to .* within 3 s \(--logger-timeout\); it is stopped", err), err
    assert processes_of_run(out) == []
    assert read_log_fully(out / "log.lcm") > 0


def long_scenario(tmp_path) -> Path:
    scn = tmp_path / "long.scn"
    text = (SCN / "good" / "small-alg1.scn").read_text()
    scn.write_text(re.sub(r"^duration\s*=.*$", "duration = 300", text, flags=re.M))
    return scn


def assert_whole_events(log: Path):
    """dat-inspect reads the log without a warning: it ends with a whole event."""
    res = subprocess.run([str(VENV_BIN / "dat-inspect"), "--json", str(log)], capture_output=True, text=True,
                         env=ENV, timeout=60)
    assert res.returncode == 0 and "warning" not in res.stderr, res.stderr
    assert json.loads(res.stdout)["torn_tail_bytes"] == 0


def assert_logger_died_at_once(res, elapsed, out, reason):
    """The run failed as "logger died" because dat-logger exited 1 on its first
    write error (not 5 s later, when the launcher's probe was not logged)."""
    err = res.stderr
    assert res.returncode == 1, err
    assert re.search(rf"^dat-logger: cannot write {re.escape(str(out))}/\.log-bus\.lcm: {reason}$", err, re.M), err
    m = re.search(r"^dat-sil: FAILED: logger \(run bus\) \(pid (\d+)\) exited with code 1$", err, re.M)
    assert m, err
    assert "probe" not in err and "could not be written" not in err, err
    assert elapsed < 8, f"took {elapsed:.2f} s"
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "logger died" and s["dat_achieved"] is False, s
    assert s["error"] == f"logger (run bus) (pid {m.group(1)}) exited with code 1", s


def test_logger_file_size_limit_fails_the_run_at_once(tmp_path):
    """dat-logger under a file size limit (RLIMIT_FSIZE of 150,077 bytes, set by a
    --bin-dir wrapper only for the logger, so the launcher, the plant and the
    agents are not limited): dat-logger ignores SIGXFSZ, so write(2) fails with
    EFBIG; it names the file and the reason and exits 1 at once, the launcher
    fails the run as "logger died" naming the logger and its exit, and log.lcm
    keeps every whole event up to the limit (before: SIGXFSZ killed dat-logger,
    the log torn at the limit; with SIGXFSZ ignored, the run failed only when
    the launcher's probe was not logged, 5 s later)."""
    lim = 150_077
    # (SIGXFSZ back to its default, which python's start ignores and exec keeps:
    # dat-logger must ignore it itself)
    wrapper = (f"#!{sys.executable}\nimport os, resource, signal, sys\n"
               f"resource.setrlimit(resource.RLIMIT_FSIZE, ({lim}, {lim}))\n"
               f"signal.signal(signal.SIGXFSZ, signal.SIG_DFL)\n"
               f"os.execv({str(BIN / 'dat-logger')!r}, [{str(BIN / 'dat-logger')!r}] + sys.argv[1:])\n")
    bindir = bin_dir_with(tmp_path, "dat-logger", wrapper)
    out = tmp_path / "long"
    t0 = time.monotonic()
    res = subprocess.run([str(BIN / "dat-sil"), str(long_scenario(tmp_path)), "--out", str(out), "--bin-dir",
                          str(bindir), "--progress", "0"], capture_output=True, text=True, timeout=60, env=ENV)
    assert_logger_died_at_once(res, time.monotonic() - t0, out, "File too large")
    assert processes_of_run(out) == []
    size = (out / "log.lcm").stat().st_size
    assert lim - 4096 < size <= lim, size
    assert_whole_events(out / "log.lcm")


def test_logger_on_a_full_disk_fails_the_run_at_once(tmp_path):
    """The same on a full file system: the run-bus log is a symlink into a 300
    KiB tmpfs (in a mount namespace of its own, with the launcher; skipped where
    one cannot be made), made by a --bin-dir wrapper before it starts
    dat-logger; the other outputs are on the test's disk.  ENOSPC ends
    dat-logger at once (before: it went on, the launcher failed the run only
    when its probe was not logged 5 s later, and dat-logger counted the lost
    events when stopped)."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    wrapper = (f'#!/bin/sh\nfor a; do f=$a; done\nrm -f "$f" && ln -s "{mnt}/bus.lcm" "$f" || exit 98\n'
               f'exec "{BIN / "dat-logger"}" "$@"\n')
    bindir = bin_dir_with(tmp_path, "dat-logger", wrapper)
    out = tmp_path / "long"
    t0 = time.monotonic()
    res = on_full_tmpfs(mnt, f'"{BIN / "dat-sil"}" "{long_scenario(tmp_path)}" --out "{out}" --bin-dir "{bindir}" '
                             f'--progress 0; rc=$?; cp "{mnt}/bus.lcm" "{tmp_path}/bus.lcm"; exit $rc')
    assert_logger_died_at_once(res, time.monotonic() - t0, out, "No space left on device")
    assert processes_of_run(out) == []
    assert (tmp_path / "bus.lcm").stat().st_size > 250 * 1024
    assert_whole_events(tmp_path / "bus.lcm")


def truth_steps(log):
    import lcm
    from dat import truth_t
    return [truth_t.decode(ev.data).step for ev in lcm.EventLog(str(log), "r") if ev.channel.endswith("_TRUTH")]


@pytest.mark.parametrize("logger", ["dat-logger", "lcm-logger"])
def test_logger_stopped_near_the_end(tmp_path, logger):
    """A logger stopped within the run's last --logger-timeout is caught only by the
    end-of-run probe. dat-logger is then continued, and if the probe sent while it was
    stopped reaches the log, nothing before it was dropped (a stopped logger's socket
    buffer only fills): the run is ok, with the log complete, and stderr says what
    happened (it used to be 'log incomplete' with a complete log). lcm-logger, whose
    queue of 30 could drop the burst it drains when continued, still fails the run,
    named with its state."""
    if logger == "lcm-logger" and not Path("/usr/bin/lcm-logger").exists():
        pytest.skip("lcm-logger not installed")
    scn = tmp_path / "rt.scn"
    text = (SCN / "good" / "small-alg1.scn").read_text()
    scn.write_text(re.sub(r"^duration\s*=.*$", "duration = 3", text, flags=re.M))
    out = tmp_path / "o"
    extra = ["--logger", "/usr/bin/lcm-logger"] if logger == "lcm-logger" else []
    proc = subprocess.Popen([str(BIN / "dat-sil"), str(scn), "--out", str(out), "--progress", "0", "--realtime",
                             "--rt-priority", "0", "--logger-timeout", "60", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    t0 = time.monotonic()
    loggers = []
    while not loggers and time.monotonic() - t0 < 10:
        time.sleep(0.2)
        loggers = child_pids(proc.pid, logger)
    assert len(loggers) == 1, loggers
    while time.monotonic() - t0 < 10 and not (out / ".log-bus.lcm").exists():
        time.sleep(0.1)
    time.sleep(1.0)  # logging, and the run under way (3 s of wall time)
    err, _ = stop_and_wait(proc, loggers[0], 30)
    assert processes_of_run(out) == []
    s = json.loads((out / "summary.json").read_text())
    if logger == "dat-logger":
        assert proc.returncode == 0, err
        assert (f"dat-sil: logger (run bus) (pid {loggers[0]}) was stopped at the end of the run; continued, it "
                "logged the probe sent while it was stopped, so the log has everything before it") in err, err
        assert s["status"] == "ok" and "error" not in s, s  # (real-time mode: Algorithm 1 drifts, README)
        assert truth_steps(out / "log.lcm") == list(range(0, 3001, 10))
    else:
        assert proc.returncode == 1, err
        assert re.search(rf"dat-sil: FAILED: logger \(run bus\) \(pid {loggers[0]}\) has not written the "
                         r"end-of-run probe to .* within 2 s; it is stopped \(SIGSTOP or a debugger\)", err), err
        assert s["status"] == "log incomplete" and "end-of-run probe" in s["error"], s


def test_logger_stopped_in_a_lockstep_run(tmp_path):
    """Paper case 1 with its run-bus logger stopped during the run (the watch off:
    --logger-timeout 60): continued at the end, dat-logger drains its socket buffer,
    which held the rest of the run, so the run is ok and the log has all 2001 TRUTH.
    The run bus is a port of its own (ttl=0): on the default one, another run on
    this host (a second test session) fills the stopped logger's buffer with its
    own traffic, and the end-of-run probe is lost (a case for the next test)."""
    out = tmp_path / "o"
    bus = f"udpm://239.255.76.67:{7700 + os.getpid() % 300}?ttl=0"  # below dat-sil's inbox blocks (10240..)
    proc = subprocess.Popen([str(BIN / "dat-sil"), str(REPO / "sil" / "scenarios" / "paper-case1.scn"), "--out",
                             str(out), "--progress", "0", "--logger-timeout", "60", "--url", bus],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 20 and not ((out / ".log-bus.lcm").exists() and
                                             (out / ".log-bus.lcm").stat().st_size > 50_000):
        time.sleep(0.05)
    loggers = child_pids(proc.pid, "dat-logger")
    assert len(loggers) == 1, loggers
    err, _ = stop_and_wait(proc, loggers[0], 60)
    assert proc.returncode == 0, err
    assert "was stopped at the end of the run; continued, it logged the probe" in err, err
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["dat_achieved"], s["steps_done"]) == ("ok", True, s["steps"]), s
    assert truth_steps(out / "log.lcm") == list(range(0, 20001, 10))


def test_logger_stopped_until_its_buffer_overflows_is_not_dat_achieved(tmp_path):
    """The control-tap logger stopped early in paper case 1 with --log-control (the
    watch off): the run's per-step traffic (about 5 kB a step) overflows its socket
    buffer, so the probe sent at the end is dropped too; continued, it does not log
    it, and the run is 'log incomplete' with dat_achieved false, though the run
    itself completed."""
    out = tmp_path / "o"
    proc = subprocess.Popen([str(BIN / "dat-sil"), str(REPO / "sil" / "scenarios" / "paper-case1.scn"), "--out",
                             str(out), "--progress", "0", "--logger-timeout", "60", "--log-control"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    t0 = time.monotonic()
    part = out / ".log-control.lcm"
    while time.monotonic() - t0 < 20 and not (part.exists() and part.stat().st_size > 10_000):
        time.sleep(0.02)
    loggers = child_pids(proc.pid, "dat-logger")
    assert len(loggers) == 2, loggers
    victim = next(p for p in loggers if ".log-control.lcm" in Path(f"/proc/{p}/cmdline").read_bytes().decode())
    err, _ = stop_and_wait(proc, victim, 120)
    assert proc.returncode == 1, err
    assert (f"dat-sil: logger (control tap) (pid {victim}) was stopped at the end of the run; continued, it did "
            "not log the probe sent while it was stopped within 5 s") in err, err
    s = json.loads((out / "summary.json").read_text())
    assert s["steps_done"] == s["steps"], s  # the run itself completed
    assert (s["status"], s["dat_achieved"]) == ("log incomplete", False), s
    assert "end-of-run probe" in s["error"]


def test_logger_watch_probes_once_a_second_and_not_at_all_when_off(tmp_path):
    """The watch's probe EVENTs (reason logger-watch-RUN-N) are in the log about
    once a second of a run; --logger-timeout 0 sends none."""
    scn = tmp_path / "rt.scn"
    text = (SCN / "good" / "small-alg1.scn").read_text()
    scn.write_text(re.sub(r"^duration\s*=.*$", "duration = 3", text, flags=re.M))
    probes = {}
    for timeout in ("5", "0"):
        out = tmp_path / f"t{timeout}"
        res = run_sil(scn, out, "--realtime", "--rt-priority", "0", "--logger-timeout", timeout, timeout=60)
        assert res.returncode == 0, res.stderr
        probes[timeout] = (out / "log.lcm").read_bytes().count(b"logger-watch-")
    assert 2 <= probes["5"] <= 4, probes  # a 3 s run: one per second, each found before the next
    assert probes["0"] == 0, probes


def test_agent_timeout_of_exactly_0_001_is_taken(tmp_path):
    """--agent-timeout 0.001, the lower end of the range dat-sil names (what dat-plant
    takes), starts the run (the plant may well find an agent silent within 1 ms: exit
    0 or 1, never the usage error 2). Kills the mutant 'agent_timeout < 1e-3' ->
    '<= 1e-3' (0.001 refused with a message saying 0.001..1e+06), which survived the
    suite before (only 0.0005 was tried)."""
    res = run_sil(SCN / "good" / "small-alg1.scn", tmp_path / "o", "--agent-timeout", "0.001", "--progress", "0",
                  timeout=60)
    assert res.returncode in (0, 1), res.stderr
    assert "expected 0 (the default)" not in res.stderr and "dat-sil: small-alg1: algorithm 1" in res.stderr, res.stderr
    assert processes_of_run(tmp_path / "o") == []


@pytest.mark.parametrize("opt,value,message", [
    ("--logger-timeout", "soon", "expected a number in 0..1e+06"),
    ("--logger-timeout", "-1", "expected a number in 0..1e+06"),
    ("--agent-timeout", "abc", "expected a number in 0..1e+06"),
    ("--progress", "1x", "expected a number in 0..1e+06"),
    ("--port-base", "12ab", "expected an integer in 1024..65535"),
    ("--port-base", "2000.5", "expected an integer in 1024..65535"),
    ("--retransmit-ms", "5x", "expected a number in 0..1e+06"),
    # what dat-plant and dat-agent take: refused here, before anything starts
    ("--agent-timeout", "0.0005", "expected 0 (the default) or a number in 0.001..1e+06"),
    ("--retransmit-ms", "0.5", "expected a number in 1..1e+06 (ms)"),
])
def test_bad_number_option_is_a_usage_error(tmp_path, opt, value, message):
    """A typo in a numeric option is exit 2 naming it, not a silent 0 (which
    would mean 'default' or 'off'), and nothing is started or written."""
    res = run_sil(SCN / "good" / "small-alg1.scn", tmp_path / "o", opt, value, timeout=30)
    assert res.returncode == 2
    assert f"dat-sil: {opt} '{value}': {message}" in res.stderr
    assert not (tmp_path / "o").exists()


def test_out_that_is_a_file_is_a_usage_error(tmp_path):
    """--out naming an existing file: exit 2 before anything starts (it used to
    start the logger, which then failed to write into it: 'did not start')."""
    f = tmp_path / "not-a-dir"
    f.write_text("keep me\n")
    res = run_sil(SCN / "good" / "small-alg1.scn", f, timeout=30)
    assert res.returncode == 2
    assert f"dat-sil: cannot create {f}: Not a directory" in res.stderr
    assert f.read_text() == "keep me\n"


def test_logger_that_exits_at_once_is_named_with_its_exit(tmp_path):
    """A --logger that exits (here /bin/false) is named with its exit code at once, not
    reported as 'did not start logging within 5 s' (which means alive but not writing)."""
    t0 = time.monotonic()
    res = run_sil(SCN / "good" / "small-alg1.scn", tmp_path / "o", "--logger", "/bin/false", timeout=30)
    assert res.returncode == 1
    assert "dat-sil: the logger (/bin/false) exited with code 1 before it logged anything on udpm://" in res.stderr
    assert "within 5 s" not in res.stderr
    assert time.monotonic() - t0 < 4
    assert processes_of_run(tmp_path / "o") == []
    # nothing of the run is left: the --out it made went again (it was left, empty), and in an
    # existing one the empty partial log (.log-bus.lcm) goes
    assert not (tmp_path / "o").exists()
    (tmp_path / "e").mkdir()
    res = run_sil(SCN / "good" / "small-alg1.scn", tmp_path / "e", "--logger", "/bin/false", timeout=30)
    assert res.returncode == 1 and list((tmp_path / "e").iterdir()) == []


def test_a_logger_that_takes_3_s_to_start_logging_is_waited_for(tmp_path):
    """dat-sil waits 5 s for the logger to log its probe before it starts anything: a
    logger (a wrapper) that starts dat-logger 3 s late is waited for, and the run
    completes. Kills the mutant 'logger_sync(..., part_path[b], 5.0, &probe, 1, 1)' ->
    2.0 in main (the run refused as "did not start logging within 5 s"), which
    survived test_sil -k 'never_logs or logger_starts' before."""
    bindir = bin_dir_with(tmp_path, "dat-logger", f"#!/bin/sh\nsleep 3\nexec {BIN / 'dat-logger'} \"$@\"\n")
    out = tmp_path / "o"
    t0 = time.monotonic()
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), timeout=60)
    assert res.returncode == 0, res.stderr
    assert time.monotonic() - t0 > 3
    assert "did not start logging" not in res.stderr, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["steps_done"] == s["steps"], s
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


def test_logger_that_never_logs_is_named_with_its_state(tmp_path):
    """A logger that runs but never logs (here it sleeps) is named after 5 s
    with its state, as a silent logger is during the run."""
    logger = tmp_path / "sleepy-logger"
    logger.write_text("#!/bin/sh\nexec sleep 300\n")
    logger.chmod(0o755)
    res = run_sil(SCN / "good" / "small-alg1.scn", tmp_path / "o", "--logger", str(logger), timeout=30)
    assert res.returncode == 1
    assert re.search(rf"dat-sil: the logger \({re.escape(str(logger))}\) did not start logging udpm://\S+ within 5 s; "
                     r"it is sleeping", res.stderr), res.stderr
    assert processes_of_run(tmp_path / "o") == [] and not (tmp_path / "o").exists()


def test_ttl_above_zero_needs_multi_host(tmp_path):
    """A --url with ttl > 0 would put the run's multicast on the network: without
    --multi-host it is refused before any socket is opened (exit 2, nothing
    started; this test sends nothing). test_netns covers --multi-host itself."""
    res = run_sil(SCN / "good" / "small-alg1.scn", tmp_path / "o", "--url", "udpm://239.255.76.67:7667?ttl=1",
                  timeout=30)
    assert res.returncode == 2
    assert "dat-sil: --url ttl=1 would send the run's multicast off this host; nothing started" in res.stderr
    assert "--multi-host" in res.stderr
    assert not (tmp_path / "o").exists()


def test_stopped_agent_is_named_by_the_plant(tmp_path):
    # SIGSTOP: alive but silent, so only the plant's timeout can catch it
    proc, out = start_long_run(tmp_path)
    pids = agent_pids(proc.pid)
    victim_pid, victim = next((p, a) for p, a in pids.items() if a == 2)
    err, elapsed = stop_and_wait(proc, victim_pid, 15)
    assert proc.returncode == 1, err
    # the default agent timeout: 1 s for n <= 33 (README); the lower bound cannot flake
    assert 0.9 < elapsed < 5, f"took {elapsed:.2f} s"
    assert re.search(rf"no command from agent\(s\) {victim} within 1 s", err), err
    assert_agent_named_silent(err, out, victim, victim_pid)
    # agents 0 and 1 exit 0 together on the plant's abort: neither is noted as an early exit (kills
    # the mutant 'next - early_exit.at > 0.5' -> '> 0.0', which survived test_sil -k 'exits_0 or
    # stopped_agent or killed or silent' before)
    assert "dat-sil: note:" not in err, err
    assert processes_of_run(out) == []
    assert read_log_fully(out / "log.lcm") > 0
    # the step that timed out is the slowest (it said the slowest completed one, well under 1 s)
    s = json.loads((out / "summary.json").read_text())
    slow = s["slowest_step"]
    assert slow["step"] == s["steps_done"] and slow["wall_s"] > slow["agent_timeout_s"] == 1, (slow, s["steps_done"])


def test_a_run_the_plant_stops_ends_with_its_abort_not_end(tmp_path):
    """Agent 2 stopped in a lockstep run: the plant stops the run ("agent silent") and
    its EVENT on the run bus is "abort" at the step it stopped in, with that status as
    its reason, never "end" (the word for a complete run). Kills the mutant
    'publish_event(&c, rc ? "abort" : "end", status)' -> 'publish_event(&c, "end", status)'
    in main, which survived test_sil (-k 'exits_1_after_the_end or killed_agent_fails or
    stopped_agent_is_named_by') and test_transport -k kill_agent_at_step before."""
    proc, out = start_long_run(tmp_path)
    victim_pid = next(p for p, a in agent_pids(proc.pid).items() if a == 2)
    err, _ = stop_and_wait(proc, victim_pid, 15)
    assert proc.returncode == 1, err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "agent silent", s
    plant_events = [e for e in log_events(out / "log.lcm") if e[1] >= 0]  # the launcher's have step -1
    assert ("abort", s["steps_done"], "agent silent") in plant_events, plant_events
    assert "end" not in [k for k, _, _ in plant_events], plant_events


def test_slowest_step_of_a_complete_run_is_the_one_an_agent_was_stopped_in(tmp_path):
    """Agent 1 stopped (SIGSTOP) for 1 s in a lockstep run with --agent-timeout 5: the
    run completes, and summary.json's slowest_step is that step, at least the 1 s the
    plant waited for it (and under the timeout). Kills the mutant
    'took > c->slowest_s' -> 'took < c->slowest_s' in lockstep_step (it named the
    fastest step), which survived test_sil -k small_run and test_summary_doc before."""
    from sil_helpers import pause
    proc, out = start_long_run(tmp_path, duration="20", extra=("--agent-timeout", "5"))
    victim_pid = next(p for p, a in agent_pids(proc.pid).items() if a == 1)
    with reaped(proc):
        pause(victim_pid, 1.0)
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["steps_done"] == s["steps"], s
    slow = s["slowest_step"]
    assert 0 <= slow["step"] < s["steps"] and 0.9 < slow["wall_s"] < slow["agent_timeout_s"] == 5, slow


def test_the_step_that_times_out_took_about_the_agent_timeout(tmp_path):
    """Agent 2 stopped in a lockstep run with --agent-timeout 2: the plant stops the
    step once it has waited 2 s, not much later (slowest_step, the step that timed
    out, took 2 s and well under twice that: the bound leaves 1.5 s for a loaded
    machine). Kills the mutant 't - ts > agent_timeout' -> 't - ts > 2 * agent_timeout'
    in lockstep_step, which survived test_sil -k 'stopped_agent_is_named_by or
    agent_timeout_of_exactly' before."""
    proc, out = start_long_run(tmp_path, extra=("--agent-timeout", "2"))
    victim_pid = next(p for p, a in agent_pids(proc.pid).items() if a == 2)
    err, _ = stop_and_wait(proc, victim_pid, 30)
    assert proc.returncode == 1, err
    assert re.search(r"no command from agent\(s\) 2 within 2 s", err), err
    slow = json.loads((out / "summary.json").read_text())["slowest_step"]
    assert slow["agent_timeout_s"] == 2 and 2 < slow["wall_s"] < 3.5, slow


def assert_agent_named_silent(err: str, out: Path, victim: int, victim_pid: int, timeout: str = "1"):
    """The launcher names a stopped agent (not the plant's exit code), and the
    log's abort EVENT of the launcher agrees with the summary's status."""
    line = (f"dat-sil: FAILED: agent {victim} (pid {victim_pid}) went silent (no command for {timeout} s); "
            "it is stopped (SIGSTOP or a debugger)")
    assert line in err, err
    assert "the plant (pid" not in err, err
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["dat_achieved"]) == ("agent silent", False), s
    assert s["silent"] == {"agents": [victim], "at_join": False, "timeout_s": float(timeout)}, s
    assert launcher_aborts(out / "log.lcm") == ["dat-sil: agent silent: " + line.split("FAILED: ")[1]]


def run_with_agents_stopped_at_one_step(tmp_path, n: int, victims, timeout: float):
    """A long run of n agents in which the agents `victims` are stopped (SIGSTOP) at
    the same step: the plant is stopped meanwhile, so none of them has sent that
    step's command. Waits up to `timeout` s for dat-sil, then continues the victims.
    Returns the process, its output directory, the agents' pids by id and stderr."""
    proc, out = start_long_run(tmp_path, n=n)
    pids = {a: p for p, a in agent_pids(proc.pid).items()}
    plant = child_pids(proc.pid, "dat-plant")
    assert len(plant) == 1, plant
    os.kill(plant[0], signal.SIGSTOP)
    try:
        time.sleep(0.2)  # the agents answer the last step the plant sent, then wait
        for a in victims:
            os.kill(pids[a], signal.SIGSTOP)
    finally:
        os.kill(plant[0], signal.SIGCONT)
    with reaped(proc):
        try:
            _, err = proc.communicate(timeout=timeout)
        finally:
            for a in victims:
                try:
                    os.kill(pids[a], signal.SIGCONT)
                except ProcessLookupError:
                    pass
    return proc, out, pids, err


def test_two_stopped_agents_are_both_named(tmp_path):
    """Agents 0 and 2 stopped at the same step (the plant is stopped meanwhile, so
    neither has sent that step's command): the run fails as "agent silent" naming
    both, with their pids and states, not the first one "and 1 more". Kills the
    mutant plant_stopped_run 'named >= 8' -> 'named >= 1', which survived the suite
    before (every test stopped one agent)."""
    proc, out, pids, err = run_with_agents_stopped_at_one_step(tmp_path, 5, (0, 2), 15)
    assert proc.returncode == 1, err
    stopped = "it is stopped (SIGSTOP or a debugger)"
    assert (f"dat-sil: FAILED: agent 0 (pid {pids[0]}) went silent (no command for 1 s); {stopped}; "
            f"and agent 2 (pid {pids[2]}) went silent (no command for 1 s); {stopped}\n") in err, err
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["silent"]["agents"]) == ("agent silent", [0, 2]), s
    assert processes_of_run(out) == []


def test_a_restarted_agent_that_goes_silent_is_named_with_its_own_pid(tmp_path):
    """--restart-agent 1@100, then the fresh agent 1 (the one started with --rejoin)
    stopped: the plant names agent 1 as silent, and dat-sil names the process that is
    agent 1 now, with its pid and state, not the first agent 1 (which exited 75 at
    its restart). Kills the mutant plant_stopped_run 'agent_child((int)i)' ->
    'child_of(KIND_AGENT, (int)i)', which survived test_sil and test_transport -k
    'restart or stopped_agent or two_stopped' before."""
    proc, out = start_long_run(tmp_path, extra=("--restart-agent", "1@100"))
    fresh = None
    t0 = time.monotonic()
    while fresh is None and time.monotonic() - t0 < 20:
        for p, a in agent_pids(proc.pid).items():
            try:
                args = Path(f"/proc/{p}/cmdline").read_bytes().decode(errors="replace").split("\0")
            except OSError:
                continue  # (the first agent 1, gone at its restart)
            if a == 1 and "--rejoin" in args:
                fresh = p
        time.sleep(0.05)
    assert fresh is not None, "agent 1 was not restarted"
    time.sleep(0.3)  # it has rejoined and steps
    err, _ = stop_and_wait(proc, fresh, 20)
    assert proc.returncode == 1, err
    assert "restarting agent 1 with fresh state at step 100" in err, err
    assert_agent_named_silent(err, out, 1, fresh)
    assert processes_of_run(out) == []


def test_nine_stopped_agents_are_named_eight_and_one_more(tmp_path):
    """Agents 0..8 of n = 10 stopped at the same step (the plant stopped meanwhile, as
    above): dat-sil names the first 8 with their pids and states and says "and 1 more
    (summary.json: silent)", where all 9 are. Kills the mutant plant_stopped_run
    '} else if (more) {' -> '} else if (0) {' (the ninth silently dropped), which
    survived test_sil -k 'stopped_agent or two_stopped or never_joins' before."""
    victims = range(9)
    proc, out, pids, err = run_with_agents_stopped_at_one_step(tmp_path, 10, victims, 20)
    assert sorted(pids) == list(range(10)), pids
    assert proc.returncode == 1, err
    stopped = "it is stopped (SIGSTOP or a debugger)"
    named = "; and ".join(f"agent {a} (pid {pids[a]}) went silent (no command for 1 s); {stopped}" for a in range(8))
    assert f"dat-sil: FAILED: {named}; and 1 more (summary.json: silent)\n" in err, err
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["silent"]["agents"]) == ("agent silent", list(victims)), s
    assert processes_of_run(out) == []


def test_stopped_agent_is_named_with_an_agent_timeout_longer_than_5s(tmp_path):
    """With --agent-timeout 6 (the default for n >= 198) the agents that have
    answered hear nothing from the plant while it waits for the stopped one; they
    wait longer than the plant (--plant-timeout 8 s, passed by dat-sil), so the
    stopped agent is named, not the plant as silent. n = 5 on the ring: agents 0
    and 4 are not neighbours of agent 2, so they finish their step and wait."""
    proc, out = start_long_run(tmp_path, extra=("--agent-timeout", "6"), n=5)
    pids = agent_pids(proc.pid)
    victim_pid, victim = next((p, a) for p, a in pids.items() if a == 2)
    err, elapsed = stop_and_wait(proc, victim_pid, 30)
    assert proc.returncode not in (0, None)
    assert 5.9 < elapsed < 12, f"took {elapsed:.2f} s"
    assert re.search(rf"no command from agent\(s\) {victim} within 6 s", err), err
    assert "the plant (pid" not in err and "no message from the plant" not in err, err
    assert json.loads((out / "summary.json").read_text())["status"] != "plant silent"
    assert_agent_named_silent(err, out, victim, victim_pid, "6")
    assert processes_of_run(out) == []


def test_stopped_agent_is_named_in_realtime_mode(tmp_path):
    """Real-time mode: the plant does not wait for commands, it holds each agent's
    latest; an agent with no command for the agent timeout (1 s) is named and the
    run fails, instead of its last command being held to the end."""
    proc, out = start_long_run(tmp_path, extra=("--realtime", "--rt-priority", "0"))
    pids = agent_pids(proc.pid)
    victim_pid, victim = next((p, a) for p, a in pids.items() if a == 1)
    err, elapsed = stop_and_wait(proc, victim_pid, 20)
    assert proc.returncode not in (0, None), err
    assert 0.9 < elapsed < 5, f"took {elapsed:.2f} s"
    assert re.search(rf"plant: step \d+ \(t = [\d.]+ s\): no command from agent\(s\) {victim} for 1 s", err), err
    assert_agent_named_silent(err, out, victim, victim_pid)
    assert processes_of_run(out) == []
    # the tick that found the silence integrated nothing and is not counted (it was: the sum was steps_done + 1)
    s = json.loads((out / "summary.json").read_text())
    assert s["realtime"]["plant_periods"] + s["realtime"]["plant_missed"] == s["steps_done"], (s["realtime"], s)


def test_stopped_agent_is_named_in_realtime_mode_after_about_the_agent_timeout(tmp_path):
    """Real-time mode, --agent-timeout 3: an agent stopped (SIGSTOP) is named once it has
    sent no command for 3 s of the plant's periods, not much later: the run fails within
    4.8 s of the stop (3 s and 1.8 s for a loaded machine; twice the timeout would be over
    6 s). The plant does not wait for the statistics of the agent it named silent: it
    did, 2 s, and the run failed about 5.1 s after the stop. Kills the mutant
    'c->silence_clock - c->cmd_tick[i] <= silent_ticks' -> '<= 2 * silent_ticks' in
    realtime_run, which survived test_sil -k realtime before (its 1 s timeout within 5 s)."""
    proc, out = start_long_run(tmp_path, extra=("--realtime", "--rt-priority", "0", "--agent-timeout", "3"))
    victim_pid = next(p for p, a in agent_pids(proc.pid).items() if a == 1)
    err, elapsed = stop_and_wait(proc, victim_pid, 30)
    assert proc.returncode == 1, err
    assert re.search(r"plant: step \d+ \(t = [\d.]+ s\): no command from agent\(s\) 1 for 3 s", err), err
    assert 2.9 < elapsed < 4.8, f"took {elapsed:.2f} s"


def test_interrupted_realtime_run_keeps_the_agents_statistics(tmp_path):
    """SIGTERM to dat-sil during a real-time run: exit 130, and summary.json has
    every agent's real-time statistics so far (an agent stopped by the signal sends
    them; the interrupted plant waits up to 0.3 s for them). Before, every agent's
    entry was null, and missed_rate and the worst jitter said a perfect 0."""
    proc, out = start_long_run(tmp_path, extra=("--realtime", "--rt-priority", "0"))
    with reaped(proc):
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    s = json.loads((out / "summary.json").read_text())
    rt = s["realtime"]
    assert s["status"] == "interrupted" and rt["agents_reporting"] == s["n"], (rt, err)
    assert all(a is not None and a["periods"] > 0 for a in rt["agents"]), rt["agents"]
    assert 0 <= rt["missed_rate"] <= 1 and rt["worst_jitter_max_us"] >= rt["worst_jitter_p99_us"] > 0, rt
    # the ticks counted are the steps integrated
    assert rt["plant_periods"] + rt["plant_missed"] == s["steps_done"] > 0, (rt, s["steps_done"])
    assert "of SIGTERM: sent SIGKILL" not in err, err
    assert processes_of_run(out) == []


def test_realtime_summary_without_any_agents_statistics_says_null_not_0(tmp_path):
    """Every agent killed (SIGKILL: none can send its statistics): the run fails
    naming a dead agent, and the plant's summary.json has no agent's statistics:
    missed_rate, missed_by_stretch and the worst jitter are null (they were 0, a
    perfect figure nobody measured)."""
    proc, out = start_long_run(tmp_path, extra=("--realtime", "--rt-priority", "0"))
    with reaped(proc):
        for pid in agent_pids(proc.pid):
            os.kill(pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 1, err
    assert re.search(r"dat-sil: FAILED: agent \d \(pid \d+\) was killed by signal 9", err), err
    s = json.loads((out / "summary.json").read_text())
    rt = s["realtime"]
    assert rt["agents_reporting"] == 0 and rt["agents"] == [None] * s["n"], rt
    assert (rt["missed_rate"], rt["missed_by_stretch"], rt["worst_jitter_p99_us"], rt["worst_jitter_max_us"]) == \
        (None, None, None, None), rt
    assert processes_of_run(out) == []


def test_realtime_core_error_is_named_with_the_agents_own_step(tmp_path):
    """An unstable real-time run (beta = 1e7 at dt = 0.1 ms: every agent's state
    outgrows the arithmetic; at 10 kHz commands often come a tick late): the plant
    names an agent's core error with the step of that agent's COMMAND, the step the
    agent itself names, not the plant's own step at the tick when the error came (it
    named the plant's: 1 of 3 runs failed this test)."""
    scn = scenario_with(tmp_path, "unstable", dt="0.0001", beta="1e7", duration="5")
    out = tmp_path / "o"
    res = run_sil(scn, out, "--realtime", "--rt-priority", "0", timeout=60)
    assert res.returncode == 1, res.stderr
    m = re.search(r"dat-sil: FAILED: .*agent (\d+): step (\d+) \(t = ([\d.]+) s\): core error", res.stderr)
    assert m, res.stderr
    agent, step = int(m.group(1)), int(m.group(2))
    assert m.group(3) == f"{step * 0.0001:.3f}", m.group(0)  # t = k dt, printed as the plant prints it
    own = [int(k) for k in re.findall(rf"(?m)^agent {agent}: step (\d+): core error", res.stderr)]
    assert own == [step], (own, res.stderr)
    assert json.loads((out / "summary.json").read_text())["status"] == "agent error"


def test_agent_stopped_at_the_end_of_a_realtime_run_is_named(tmp_path):
    """An agent stopped (SIGSTOP) during a real-time run whose agent timeout is
    longer than what is left of it: the plant holds its last command to the end
    (the run is ok), and dat-sil names the agent that did not stop at the end with
    its state (before: only "did not stop within 2 s of the end (1)"), and continues
    it with its SIGTERM, so that it stops at once (it waited out the 0.5 s grace for
    a SIGKILL)."""
    proc, out = start_long_run(tmp_path, duration="3", extra=("--realtime", "--rt-priority", "0",
                                                               "--agent-timeout", "10"))
    victim_pid = next(p for p, a in agent_pids(proc.pid).items() if a == 1)
    err, _ = stop_and_wait(proc, victim_pid, 40)
    assert proc.returncode == 0, err
    assert "dat-sil: 1 agent(s) did not stop within 2 s of the end (1); killing them" in err, err
    assert f"dat-sil: agent 1 (pid {victim_pid}) is stopped (SIGSTOP or a debugger)\n" in err, err
    assert "of SIGTERM: sent SIGKILL" not in err, err
    assert "plant: only 2 of 3 agents reported their end-of-run statistics" in err, err
    assert processes_of_run(out) == []


def test_a_signal_during_the_plants_wait_for_the_statistics_is_named_and_cuts_it_short(tmp_path):
    """A complete real-time run whose plant waits for a stopped agent's end-of-run
    statistics (they never come), and gets SIGTERM 0.3 s into that 2 s wait: the plant
    says that the signal ended the wait (it said only "only 2 of 3 agents reported", as
    if they had been waited for), ends within its 0.3 s for a signal, not after the
    rest of the 2 s (the bound, 1.3 s from the signal to the plant's exit, leaves a
    second for a loaded machine), and the run stays ok: every step was integrated.
    The bound kills the mutant '(g_signal ? STATS_ON_SIGNAL_S : 2.0)' -> '2.0' in
    main, which survived test_sil -k 'signal_during_the_plants_wait or
    interrupted_realtime' before (two tests until 2026-12-25, merged)."""
    import lcm
    from dat import event_t

    proc, out = start_long_run(tmp_path, duration="3", extra=("--realtime", "--rt-priority", "0",
                                                               "--agent-timeout", "10"))
    victim_pid = next(p for p, a in agent_pids(proc.pid).items() if a == 1)
    plant = child_pids(proc.pid, "dat-plant")[0]
    argv = Path(f"/proc/{plant}/cmdline").read_bytes().split(b"\0")
    prefix = argv[argv.index(b"--prefix") + 1].decode()
    ends = []
    lc = lcm.LCM()  # the run's bus, LCM's default URL (ttl=0)
    sub = lc.subscribe(f"{prefix}EVENT", lambda ch, data: ends.append(event_t.decode(data).kind == "end"))
    os.kill(victim_pid, signal.SIGSTOP)

    def plant_gone() -> bool:
        try:
            return Path(f"/proc/{plant}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
        except OSError:
            return True

    with reaped(proc):
        try:
            # the plant publishes "end" again every 0.1 s while it waits (2 s) for the statistics
            t0 = time.monotonic()
            while not any(ends) and time.monotonic() - t0 < 30:
                lc.handle_timeout(50)
            lc.unsubscribe(sub)
            assert any(ends), "the plant sent no end event"
            time.sleep(0.3)
            os.kill(plant, signal.SIGTERM)
            t_sig = time.monotonic()
            while not plant_gone() and time.monotonic() - t_sig < 10:
                time.sleep(0.01)
            took = time.monotonic() - t_sig
            _, err = proc.communicate(timeout=40)
        finally:
            try:
                os.kill(victim_pid, signal.SIGCONT)
            except ProcessLookupError:
                pass
    assert ("plant: only 2 of 3 agents reported their end-of-run statistics before signal 15 (Terminated) "
            "ended the wait") in err, err
    assert took < 1.3, f"the plant took {took:.2f} s after the signal"
    assert proc.returncode == 0, err
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"
    assert processes_of_run(out) == []


def test_realtime_stall_of_plant_and_agents_blames_nobody(tmp_path):
    """Everything stopped for 1.5 s (longer than the agent timeout), the plant
    continued 50 ms before the agents: the plant's own stall is not the agents'
    silence (it was counted in wall time and named every agent)."""
    proc, out = start_long_run(tmp_path, duration="8", extra=("--realtime", "--rt-priority", "0"))
    agents = list(agent_pids(proc.pid))
    plant = child_pids(proc.pid, "dat-plant")[0]
    with reaped(proc):
        for pid in agents:
            os.kill(pid, signal.SIGSTOP)
        os.kill(plant, signal.SIGSTOP)
        time.sleep(1.5)
        os.kill(plant, signal.SIGCONT)
        time.sleep(0.05)
        for pid in agents:
            os.kill(pid, signal.SIGCONT)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["realtime"]["plant_missed"] >= 1000, (s["status"], s["realtime"])


def test_inputs_nonfinite_later_in_the_run_are_refused_before_anything_starts(tmp_path):
    """a^r = 1/(t - 0.5) is Inf at step 500: dat-sil and dat-batch refuse the
    scenario before anything starts, naming the line, the time, the step and the
    agent, exit 2 (the run used to start and the plant stopped it at step 500)."""
    from sil_helpers import scenario_with
    scn = scenario_with(tmp_path, "nonfinite-ar", ar="1/(t-0.5), 0")
    line = next(k for k, text in enumerate(scn.read_text().splitlines(), 1) if text.startswith("ar"))
    msg = f"{scn}:{line}: ar: component 0 is not finite at t = 0.5 s (step 500) for agent 0 (i = 1)"
    res = run_sil(scn, tmp_path / "o", timeout=60)
    assert res.returncode == 2, res.stderr
    assert res.stderr.strip().splitlines()[-1] == msg, res.stderr
    assert not (tmp_path / "o").exists()
    b = subprocess.run([str(BIN / "dat-batch"), str(scn), "--out", str(tmp_path / "b")],
                       capture_output=True, text=True, timeout=60, env=ENV)
    assert b.returncode == 2 and b.stderr.strip().splitlines()[-1] == msg, b.stderr  # the same words in both modes
    assert not (tmp_path / "b").exists()


def test_a_diverging_loop_is_named_for_its_core_error(tmp_path):
    """Paper case 1 with dt = 2 ms is unstable: at step 841 agent 0's u_i
    overflows (double). Its core refuses the step (DAT_ERR_OVERFLOW: before,
    it returned ok and the agent sent an infinite command with status 0, which
    the plant had to reject); the agent names it and reports it in its
    COMMAND, and the plant stops the run naming it, in dat-batch's words
    (status and error as dat-batch's), not as a silent agent."""
    text = (REPO / "sil" / "scenarios" / "paper-case1.scn").read_text()
    scn = tmp_path / "unstable.scn"
    scn.write_text(re.sub(r"^dt\s*=.*$", "dt = 0.002", text, flags=re.M))
    res = run_sil(scn, tmp_path / "o", timeout=120)
    assert res.returncode == 1, res.stderr
    why = "core error: a result of the step is not finite (the state outgrew the arithmetic: an unstable loop?)"
    msg = f"agent 0: step 841 (t = 1.682 s): {why}"
    assert f"plant: {msg}" in res.stderr
    assert f"agent 0: step 841: {why}" in res.stderr
    assert "no command from" not in res.stderr and "non-finite command" not in res.stderr
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert (s["status"], s["error"]) == ("agent error", msg)
    b = subprocess.run([str(BIN / "dat-batch"), str(scn), "--out", str(tmp_path / "b")],
                       capture_output=True, text=True, timeout=60, env=ENV)
    assert b.returncode == 1 and msg in b.stderr


def test_a_core_error_ends_the_step_once_the_others_wait_not_after_the_agent_timeout(tmp_path):
    """Lockstep, --agent-timeout 10: agent 2's own w_2(0) overflows (the scenario of the
    real-time test below), so it sends no FILTER and its neighbours 0 and 1 answer that
    they wait for it. The step ends as soon as every agent has answered or waits, and the
    run fails naming agent 2's core error in well under a second here (the bound is 6 s),
    not after the plant waited the 10 s agent timeout. Kills the mutant
    'all = c->have_cmd[i] || c->waiting[i]' -> 'all = c->have_cmd[i]' in lockstep_step
    (the same error, named 10 s later), which survived test_sil -k 'diverging_loop or
    core_error' before."""
    scn = scenario_with(tmp_path, "wover", x0="-1e300*max(0,i-2), 0", r0="-1e300*max(0,i-2), 0",
                        upsilon0="1.7976931e308*max(0,i-2), 0")
    t0 = time.monotonic()
    res = run_sil(scn, tmp_path / "o", "--agent-timeout", "10", timeout=120)
    took = time.monotonic() - t0
    assert res.returncode == 1, res.stderr
    why = "core error: a result of the step is not finite (the state outgrew the arithmetic: an unstable loop?)"
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert (s["status"], s["error"]) == ("agent error", f"agent 2: step 0 (t = 0.000 s): {why}"), s
    assert "silent" not in s, s
    assert took < 6, f"took {took:.1f} s"
    # no agent silent: dat-sil fails the run in the plant's words and with its status, in the log's
    # abort EVENT too (kills the mutant plant_stopped_run 'run_failed(status, "%s (found by the plant'
    # -> 'run_failed("plant failed", ...', which survived test_sil -k 'core_error or diverging' before)
    found = rf"agent 2: step 0 \(t = 0\.000 s\): {re.escape(why)} \(found by the plant, pid \d+, which stopped the run\)"
    assert re.search(rf"^dat-sil: FAILED: {found}$", res.stderr, re.M), res.stderr
    aborts = launcher_aborts(tmp_path / "o" / "log.lcm")
    assert len(aborts) == 1 and re.fullmatch(rf"dat-sil: agent error: {found}", aborts[0]), aborts


def test_real_time_agent_names_its_own_overflowing_w_as_a_core_result_not_as_sensor_data(tmp_path):
    """Real-time mode: agent 2 starts with x0 = r0 = -1e300 and upsilon0 = DBL_MAX,
    so its own w_2(k) overflows while its sensor data are finite. Until a
    neighbour's FILTER has arrived, the agent stands its own w_i in for w_j (no
    edge force); the core then met that infinite stand-in and refused the step
    as a non-finite input, which the agent named "non-finite sensor data" and
    the plant "core error: non-finite step input" (in 2 to 3 of 5 runs when
    this test was written; in the others a neighbour's FILTER came first). It
    is a result of the agent's state, and is now named as the lockstep SIL
    names it (test_an_overflowing_filter_output_is_named_alike_in_every_path)."""
    from sil_helpers import scenario_with
    scn = scenario_with(tmp_path, "rt-wover", x0="-1e300*max(0,i-2), 0", r0="-1e300*max(0,i-2), 0",
                        upsilon0="1.7976931e308*max(0,i-2), 0")
    why = "core error: a result of the step is not finite (the state outgrew the arithmetic: an unstable loop?)"
    for k in range(6):
        out = tmp_path / f"o{k}"
        res = run_sil(scn, out, "--realtime", "--rt-priority", "0", timeout=120)
        assert res.returncode == 1, res.stderr
        assert re.search(rf"^plant: agent 2: step \d+ \(t = [\d.]+ s\): {re.escape(why)}$", res.stderr, flags=re.M), res.stderr
        assert "non-finite sensor data" not in res.stderr and "non-finite step input" not in res.stderr, res.stderr
        s = json.loads((out / "summary.json").read_text())
        assert s["status"] == "agent error" and s["error"].startswith("agent 2: step ") and s["error"].endswith(why), s


def test_a_plant_that_cannot_write_its_summary_exits_1(tmp_path):
    """summary.json made a (non-empty) directory while a lockstep run steps: the plant,
    at the end of a complete run, cannot rename its summary into place, says so and
    exits 1 (not 0, the code for a complete run with a summary), and dat-sil names that
    exit. Kills the mutant 'rc = 1' -> 'rc = 0' after write_summary in main, which
    survived test_sil -k full_disk and test_cli -k plant before."""
    proc, out = start_long_run(tmp_path, duration="30")
    (out / "summary.json" / "x").mkdir(parents=True)
    plant = child_pids(proc.pid, "dat-plant")
    assert len(plant) == 1, plant
    with reaped(proc):
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    assert f"plant: cannot write {out}/summary.json: Is a directory\n" in err, err
    assert re.search(rf"dat-sil: FAILED: the plant \(pid {plant[0]}\) exited with code 1\n", err), err


def test_plant_that_exits_0_without_a_summary_fails_the_run_with_one(tmp_path):
    """A plant that exits 0 but writes no summary.json (here a stand-in that exits at
    once): the run fails naming that, and dat-sil writes the summary.json itself."""
    res, out, bindir = run_small_with_wrapper(tmp_path, "dat-plant", "#!/bin/sh\nexit 0\n")
    assert res.returncode == 1, res.stderr
    m = re.search(rf"dat-sil: FAILED: (the plant \(pid \d+\) exited with code 0 but wrote no "
                  rf"{re.escape(str(out / 'summary.json'))})\n", res.stderr)
    assert m, res.stderr
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["error"], s["dat_achieved"]) == ("plant failed", m.group(1), False), s
    assert s["written_by"].startswith("dat-sil") and s["max_pos_err"] is None
    log_channels = {e.channel for e in __import__("lcm").EventLog(str(out / "log.lcm"), "r")}
    assert log_channels and all(c.startswith(f"DAT_{s['run']}_") for c in log_channels), (s, log_channels)


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_the_summary_dat_sil_writes_for_a_plant_says_the_run_s_mode_and_scenario(tmp_path, mode):
    """The summary.json dat-sil writes when the plant wrote none says the run's mode
    (--realtime: "realtime") and the scenario's n, p, algorithm, graph, dt, duration
    and steps, with no results (null). Kills the mutant that wrote "mode": "lockstep"
    for a real-time run (summary_write_launcher's 'realtime ? ...' -> '0 ? ...'),
    which survived the suite before (no real-time run had a summary by dat-sil)."""
    bindir = bin_dir_with(tmp_path, "dat-plant", "#!/bin/sh\nexit 0\n")
    out = tmp_path / "o"
    extra = ("--realtime", "--rt-priority", "0") if mode == "realtime" else ()
    t0 = time.monotonic()
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), *extra, timeout=60)
    took = time.monotonic() - t0
    assert res.returncode == 1, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["written_by"].startswith("dat-sil") and s["status"] == "plant failed", s
    assert (s["mode"], s["scenario"], s["algorithm"], s["n"], s["p"], s["graph"]) == \
        (mode, "small-alg1", 1, 3, 2, "ring"), s
    assert (s["dt"], s["duration"], s["steps"], s["steps_done"], s["rtf"]) == (0.001, 1, 1000, None, None), s
    assert s["scenario_file"] == str(SCN / "good" / "small-alg1.scn"), s
    # the run's id (dat-sil's first line), its wall time so far, the scenario's inputs as dat-scenario says
    # them (kills the mutants summary_write_launcher's wall_s 'sil_now() - run_t0' -> '0.0' and
    # '"inputs": "%s", scenario_inputs_name(&g_scn)' -> '""', which survived test_sil -k
    # 'summary_dat_sil_writes or without_a_summary or killed_plant or every_child' before)
    assert s["run"] == int(re.search(r"; run (\d+), ports ", res.stderr).group(1)), s
    assert 0 < s["wall_s"] < took, (s["wall_s"], took)
    scn = subprocess.run([str(BIN / "dat-scenario"), "--json", str(SCN / "good" / "small-alg1.scn")],
                         capture_output=True, text=True, timeout=30)
    assert s["inputs"] == json.loads(scn.stdout)["inputs"] == "held", s


def test_previous_output_that_cannot_be_removed_stops_before_start(tmp_path):
    """A directory named log.lcm in --out cannot be replaced: said at once, exit 2,
    nothing started (it used to run the whole scenario and then fail at the log)."""
    out = tmp_path / "o"
    (out / "log.lcm").mkdir(parents=True)
    res = run_sil(SCN / "good" / "small-alg1.scn", out, timeout=30)
    assert res.returncode == 2, res.stderr
    assert res.stderr == f"dat-sil: cannot remove the previous {out / 'log.lcm'}: Is a directory; nothing started\n"
    assert sorted(p.name for p in out.iterdir()) == ["log.lcm"]


def test_a_second_run_into_the_same_directory_is_refused(tmp_path):
    """Two runs with one --out would mix (the second removed the first's log and
    its logger then failed as 'not writing'): the directory's lock refuses the
    second dat-sil and a dat-batch, exit 2, and the first run is untouched."""
    out = tmp_path / "o"
    # the first run lasts seconds (10 s simulated), long enough for the two tries
    scn = tmp_path / "long.scn"
    scn.write_text(re.sub(r"(?m)^duration\s*=.*$", "duration = 10", (SCN / "good" / "small-alg1.scn").read_text()))
    first = subprocess.Popen([str(BIN / "dat-sil"), str(scn), "--out", str(out),
                              "--progress", "0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        deadline = time.monotonic() + 20
        while not (out / ".log-bus.lcm").exists():
            assert first.poll() is None and time.monotonic() < deadline, "the first run did not start"
            time.sleep(0.02)
        for prog in ("dat-sil", "dat-batch"):
            res = subprocess.run([str(BIN / prog), str(SCN / "good" / "small-alg1.scn"), "--out", str(out)],
                                 capture_output=True, text=True, timeout=30, env=ENV)
            assert res.returncode == 2, (prog, res.stderr)
            assert res.stderr.endswith(f"{prog}: {out} is in use by another run (a dat-sil or dat-batch writes "
                                       "into it); nothing started\n"), res.stderr
        _, err = first.communicate(timeout=120)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert first.returncode == 0, err
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"
    assert read_log_fully(out / "log.lcm") > 0


def test_a_lock_held_by_the_caller_is_passed_down(tmp_path):
    """make sil holds the directory's lock from before the run until its plots are
    made and passes it as DAT_OUT_LOCK_FD: the program takes the lock through that
    descriptor; without it (or with a descriptor of another directory) the held
    lock refuses the run as another run's."""
    import fcntl
    out = tmp_path / "o"
    out.mkdir()
    other = tmp_path / "other"
    other.mkdir()
    fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    ofd = os.open(other, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        argv = [str(BIN / "dat-batch"), str(SCN / "good" / "small-alg1.scn"), "--out", str(out), "--no-log"]
        for env_fd, want in ((fd, 0), (None, 2), (ofd, 2)):
            env = dict(ENV, DAT_OUT_LOCK_FD=str(env_fd)) if env_fd is not None else ENV
            res = subprocess.run(argv, capture_output=True, text=True, timeout=60, env=env, pass_fds=(fd, ofd))
            assert res.returncode == want, (env_fd, res.stderr)
            if want == 2:
                assert "is in use by another run" in res.stderr, res.stderr
        # dat-sil too
        res = subprocess.run(
            [str(BIN / "dat-sil"), str(SCN / "good" / "small-alg1.scn"), "--out", str(out), "--progress", "0"],
            capture_output=True, text=True, timeout=120, env=dict(ENV, DAT_OUT_LOCK_FD=str(fd)), pass_fds=(fd,))
        assert res.returncode == 0, res.stderr
    finally:
        os.close(fd)
        os.close(ofd)


def test_a_run_removes_the_previous_runs_csv_and_figures(tmp_path):
    """dat-sil run by hand into a directory that held a make sil run: the earlier
    trajectory.csv and figures (made from the earlier log), dat-plot's PNGs and its
    --pdf PDFs (these stayed until 2026-12-24), go with it."""
    from dat_tools.plot import FIGURES
    out = tmp_path / "o"
    out.mkdir()
    old = ["trajectory.csv"] + [f"{name}.{ext}" for name in FIGURES for ext in ("png", "pdf")]
    for name in old + ["notes.txt"]:
        (out / name).write_text("earlier\n")
    res = run_sil(SCN / "good" / "small-alg1.scn", out, timeout=60)
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in out.iterdir()) == ["log.lcm", "notes.txt", "summary.json"]


def test_too_few_descriptors_are_named_as_such(tmp_path):
    """With ulimit -n 16, the n + 2 = 42 inbox sockets of n = 40 cannot be opened:
    the launcher says so (it said 'no free block of 42 ports'; since its check of the
    limit it names the descriptors it needs before it opens any), exit 2 (nothing
    started, the output directory untouched, as for a bad option)."""
    import resource
    scn = tmp_path / "n40.scn"
    scn.write_text(re.sub(r"(?m)^n\s*=.*$", "n = 40", (SCN / "good" / "small-alg1.scn").read_text()))
    out = tmp_path / "o"
    res = subprocess.run([str(BIN / "dat-sil"), str(scn), "--out", str(out), "--progress", "0"], capture_output=True,
                         text=True, timeout=30, env=ENV,
                         preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_NOFILE, (16, 16)))
    assert res.returncode == 2, res.stderr
    assert res.stderr.endswith("dat-sil: ulimit -n is 16, and a run of n = 40 needs about 57 file descriptors in "
                               "dat-sil (the 42 inbox sockets, the run bus, the logs); raise it (ulimit -n 57 or more); "
                               "nothing started\n"), res.stderr
    assert not out.exists()


def test_a_run_stopped_inside_its_error_window_says_how_much_it_covers(tmp_path):
    """Agent 1 killed at step 700 of 1000 (window 0.5 s from step 500): the errors
    are over 0.2 s of the window, and summary.json and the result line say so."""
    out = tmp_path / "o"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--kill-agent", "1@700", timeout=60)
    assert res.returncode == 1, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "agent died" and s["steps_done"] == 700, s
    assert (s["error_window_s"], s["error_window_done_s"]) == (0.5, pytest.approx(0.2, abs=1e-12)), s
    assert s["max_pos_err"] is not None
    line = subprocess.run([str(VENV_BIN / "dat-summary"), str(out)], capture_output=True, text=True, env=ENV)
    assert " window=0.20/0.50s " in line.stdout, line.stdout
    # stopped at the window's first step (500): its errors are of that one state, not null
    out = tmp_path / "o500"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--kill-agent", "1@500", timeout=60)
    assert res.returncode == 1, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "agent died" and s["steps_done"] == 500, s
    assert s["error_window_done_s"] == 0 and s["max_pos_err"] is not None and s["max_pos_err"] > 0, s
    assert s["max_pos_err"] == s["final_pos_err"] and s["max_vel_err"] == s["final_vel_err"], s


def test_a_merged_log_beyond_the_file_size_limit_is_log_incomplete(tmp_path):
    """--log-control under a file size limit each part fits but the merged log
    does not: dat-sil used to die of SIGXFSZ mid-merge, leaving a torn log.lcm
    and a summary saying ok. Now the merge's failure is the run's: log
    incomplete, exit 1, the two parts kept whole and no torn log.lcm."""
    import resource
    ref = tmp_path / "ref"
    res = run_sil(SCN / "good" / "small-alg1.scn", ref, "--log-control", timeout=60)
    assert res.returncode == 0, res.stderr
    merged = (ref / "log.lcm").stat().st_size
    # the run bus part is small (TRUTH every 10 steps), the control part most of the log
    out = tmp_path / "o"
    limit = merged - 20_000
    res = subprocess.run([str(BIN / "dat-sil"), str(SCN / "good" / "small-alg1.scn"), "--out", str(out),
                          "--progress", "0", "--log-control"], capture_output=True, text=True, timeout=60, env=ENV,
                         preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)))
    assert res.returncode == 1, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "log incomplete", s
    assert s["error"] == (f"cannot write {out / 'log.lcm'} (File too large); the run's log is left in "
                          f"{out / '.log-bus.lcm'} and {out / '.log-control.lcm'}"), s["error"]
    assert not (out / "log.lcm").exists()
    assert read_log_fully(out / ".log-bus.lcm") > 0 and read_log_fully(out / ".log-control.lcm") > 0


def test_a_failure_message_cut_to_its_buffer_ends_on_a_whole_character(tmp_path):
    """The same failure (the merged log beyond the file size limit) with an --out of
    about 1000 bytes, most of them in euro signs (3 bytes each in UTF-8): the message
    names three paths, is longer than dat-sil's 2400-byte buffer and is cut, here so
    that the cut falls inside a euro sign (after 2 of its 3 bytes). The cut drops that
    character whole, so stderr and summary.json stay UTF-8 and the error is the
    message's first 2397 bytes. Kills the mutants that drop run_failed's loop over
    continuation bytes or its step back over the lead byte (a torn character: neither
    stderr nor summary.json decoded), which survived test_sil -k file_size_limit before."""
    import resource
    ref = tmp_path / "ref"
    res = run_sil(SCN / "good" / "small-alg1.scn", ref, "--log-control", timeout=60)
    assert res.returncode == 0, res.stderr
    limit = (ref / "log.lcm").stat().st_size - 20_000
    # the cut is at byte 2399: the padding chosen so that a euro sign starts at byte 2397
    for tail, pad in ((t, p) for t in range(3) for p in range(12)):
        out = tmp_path / ("x" * (pad + 1)) / ("\u20ac" * 80) / ("\u20ac" * 80) / ("\u20ac" * 80) / \
            ("\u20ac" * 40 + "y" * (tail + 1))
        msg = (f"cannot write {out / 'log.lcm'} (File too large); the run's log is left in "
               f"{out / '.log-bus.lcm'} and {out / '.log-control.lcm'}").encode()
        if msg[2397:2400] == "\u20ac".encode():
            break
    else:
        pytest.fail("no padding puts a euro sign at the cut")
    assert len(str(out).encode()) < 1024 and len(msg) > 2400
    res = subprocess.run([str(BIN / "dat-sil"), str(SCN / "good" / "small-alg1.scn"), "--out", str(out),
                          "--progress", "0", "--log-control"], capture_output=True, timeout=60, env=ENV,
                         preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)))
    err = res.stderr.decode()  # (a torn character: UnicodeDecodeError)
    assert res.returncode == 1, err
    want = msg[:2397].decode()
    assert f"dat-sil: FAILED: {want}\n" in err, err
    s = json.loads((out / "summary.json").read_bytes().decode())
    assert (s["status"], s["error"]) == ("log incomplete", want), s


@pytest.mark.parametrize("logger", [[], ["--logger", "/usr/bin/lcm-logger"]], ids=["dat-logger", "lcm-logger"])
def test_a_closed_stderr_does_not_kill_the_run(tmp_path, logger):
    """dat-sil ... 2>&1 | head: the reader goes away; the launcher and the plant
    used to die of SIGPIPE at their next progress line (no log.lcm, no summary).
    Now the run completes and leaves its outputs, also with Debian's lcm-logger
    (which prints at its exit and does not ignore SIGPIPE itself)."""
    out = tmp_path / "o"
    proc = subprocess.Popen([str(BIN / "dat-sil"), str(SCN / "good" / "small-alg1.scn"), "--out", str(out),
                             "--progress", "0.01", *logger], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=ENV)
    proc.stdout.readline()
    proc.stdout.close()  # the pipe's only reader is gone
    assert proc.wait(timeout=120) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["steps_done"] == s["steps"], s
    assert read_log_fully(out / "log.lcm") > 0


def test_logger_that_fails_when_stopped_fails_the_run(tmp_path):
    """A logger that exits non-zero when stopped at the end (dat-logger exits 1
    when it could not write every event; here a wrapper around the real one that
    says 1) fails a run that was otherwise ok: the log may miss messages."""
    res, out, bindir = run_small_with_wrapper(tmp_path, "dat-logger", f"#!/bin/sh\n{BIN / 'dat-logger'} \"$@\" & p=$!\n"
                                              "trap 'kill -TERM $p; wait $p; exit 1' INT\nwait $p\n")
    assert res.returncode == 1, res.stderr
    assert re.search(r"dat-sil: FAILED: logger \(run bus\) \(pid \d+\) exited with code 1 when stopped at the end "
                     r"of the run", res.stderr), res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["dat_achieved"]) == ("log incomplete", False), s
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


def test_a_logger_that_takes_2_s_to_stop_is_waited_for(tmp_path):
    """dat-sil gives each logger 3 s from its SIGINT to exit (it drains its queue and
    closes the log) before SIGKILL: a logger (a wrapper) that exits 0 two seconds
    after its SIGINT is waited for, and the run is ok. Kills the mutant stop_logger
    'sil_now() - t0 < 3.0' -> '< 1.0' (killed, the run "log incomplete"), which
    survived test_sil -k logger before."""
    res, out, bindir = run_small_with_wrapper(tmp_path, "dat-logger", f"#!/bin/sh\n{BIN / 'dat-logger'} \"$@\" & p=$!\n"
                                              "trap 'kill -TERM $p; wait $p; sleep 2; exit 0' INT\nwait $p\n")
    assert res.returncode == 0, res.stderr
    assert "log incomplete" not in res.stderr and "killed by signal" not in res.stderr, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["steps_done"]) == ("ok", s["steps"]), s
    assert read_log_fully(out / "log.lcm") > 0
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


def test_a_logger_that_fails_when_stopped_after_a_failed_run_is_also_named(tmp_path):
    """The logger of the test above (exits 1 when stopped) in a run that has already
    failed (agent 0 kills itself at step 100): the run's failure stays the agent's
    (status "agent died"), and the logger's exit is named after it with "also:". Kills
    the mutant that drops main's 'fprintf(stderr, "dat-sil: also: %s %s when
    stopped\\n", ...)' (the logger's exit went unsaid), which survived test_sil -k
    logger before."""
    bindir = bin_dir_with(tmp_path, "dat-logger",
                          f"#!/bin/sh\n{BIN / 'dat-logger'} \"$@\" & p=$!\n"
                          "trap 'kill -TERM $p; wait $p; exit 1' INT\nwait $p\n")
    out = tmp_path / "o"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), "--kill-agent", "0@100", timeout=60)
    assert res.returncode == 1, res.stderr
    assert re.search(r"^dat-sil: FAILED: agent 0 \(pid \d+\) was killed by signal 9 \(Killed\) during the run$",
                     res.stderr, re.M), res.stderr
    assert re.search(r"^dat-sil: also: logger \(run bus\) \(pid \d+\) exited with code 1 when stopped$", res.stderr,
                     re.M), res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["dat_achieved"]) == ("agent died", False), s
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


@pytest.mark.parametrize("ignores_term", [False, True], ids=["stops-on-sigterm", "ignores-sigterm"])
def test_agent_that_does_not_stop_after_the_end_is_named_and_killed(tmp_path, ignores_term):
    """An agent process still alive 2 s after the plant's end (here a wrapper that
    sleeps after agent 2 exits) is named and killed; the run completed, so it is ok.
    One that ignores SIGTERM too (the wrapper's sleep with SIGTERM ignored) gets
    SIGKILL after the launcher's grace and is named so (it was killed silently)."""
    trap = "trap '' TERM; " if ignores_term else ""
    bindir = bin_dir_with(tmp_path, "dat-agent",
                          f"#!/bin/sh\ncase \" $* \" in *' --id 2 '*) {BIN / 'dat-agent'} \"$@\"; {trap}exec sleep 120;; "
                          f"esac\nexec {BIN / 'dat-agent'} \"$@\"\n")
    out = tmp_path / "o"
    t0 = time.monotonic()
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), timeout=60)
    assert res.returncode == 0, res.stderr
    assert "dat-sil: 1 agent(s) did not stop within 2 s of the end (2); killing them" in res.stderr, res.stderr
    killed = re.findall(r"dat-sil: agent 2 \(pid \d+\) did not stop within 0\.5 s of SIGTERM: sent SIGKILL\n",
                        res.stderr)
    assert len(killed) == ignores_term and res.stderr.count("of SIGTERM: sent SIGKILL") == ignores_term, res.stderr
    assert time.monotonic() - t0 < 20
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


def test_an_agent_that_exits_0_a_second_after_the_end_is_in_time(tmp_path):
    """The agents have 2 s from the plant's exit to stop: agent 2 (a wrapper that
    exits 0 one second after its dat-agent did) is neither named nor killed, and the
    run is ok. Kills the mutants that drop 'plant_end = sil_now();' (the 2 s counted
    from 0) or make the bound 'sil_now() - plant_end > 2.0' -> '> 0.5', which
    survived test_sil -k 'small_run or does_not_stop or after_the_end' before."""
    bindir = bin_dir_with(tmp_path, "dat-agent",
                          f"#!/bin/sh\n{CHECK_ONLY_TO_THE_REAL_AGENT}case \" $* \" in *' --id 2 '*) "
                          f"{BIN / 'dat-agent'} \"$@\" || exit; sleep 1; exit 0;; esac\nexec {BIN / 'dat-agent'} \"$@\"\n")
    out = tmp_path / "o"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), timeout=60)
    assert res.returncode == 0, res.stderr
    assert "did not stop" not in res.stderr and "SIGKILL" not in res.stderr, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["steps_done"] == s["steps"], s
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


def test_a_failed_run_gives_its_processes_1_s_after_sigterm(tmp_path):
    """A run that fails (agent 0 kills itself at step 100, --kill-agent) stops the others
    with SIGTERM and a grace of 1 s (0.5 s for a run that completed, above): agent 2 (a
    wrapper whose dat-agent exits for the SIGTERM, then ignores it in a sleep) is named
    with that grace and killed. Kills the mutant 'stop_workers(rc == 0 ? 0.5 : 1.0)' ->
    'stop_workers(0.5)', which survived test_sil -k 'does_not_stop or ignores or
    silent_plant' before."""
    bindir = bin_dir_with(tmp_path, "dat-agent",
                          f"#!/bin/sh\n{CHECK_ONLY_TO_THE_REAL_AGENT}case \" $* \" in *' --id 2 '*) trap '' TERM; "
                          f"{BIN / 'dat-agent'} \"$@\"; exec sleep 120;; esac\nexec {BIN / 'dat-agent'} \"$@\"\n")
    out = tmp_path / "o"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), "--kill-agent", "0@100", timeout=60)
    assert res.returncode == 1, res.stderr
    assert re.search(r"^dat-sil: FAILED: agent 0 \(pid \d+\) was killed by signal 9 \(Killed\) during the run$",
                     res.stderr, re.M), res.stderr
    killed = re.findall(r"^dat-sil: agent (\d) \(pid \d+\) did not stop within ([\d.]+) s of SIGTERM: sent SIGKILL$",
                        res.stderr, re.M)
    assert killed == [("2", "1")], res.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "agent died"
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


# ---------------------------------------------------------------- signals during start-up

def test_sigint_while_the_logger_starts_stops_at_once_and_starts_nothing_more(tmp_path):
    """Ctrl-C while dat-sil waits for a slow logger (a wrapper that takes 2 s to
    start): the launcher stops the logger at once and starts no agent and no plant
    (it went on waiting, then started and stopped them all)."""
    bindir = tmp_path / "bin"
    bindir.mkdir()
    started = tmp_path / "started"
    # (the trap: the wrapper itself stops at once on the launcher's SIGINT; its sleep,
    # left to end by itself, holds no pipe of the test)
    (bindir / "dat-logger").write_text(f"#!/bin/sh\ntrap 'exit 130' INT\nsleep 2 >/dev/null 2>&1 & wait $!\n"
                                       f"exec {BIN / 'dat-logger'} \"$@\"\n")
    for prog in ("dat-agent", "dat-plant"):
        (bindir / prog).write_text(f"#!/bin/sh\n{CHECK_ONLY_TO_THE_REAL_AGENT if prog == 'dat-agent' else ''}"
                                   f"echo {prog} >> {started}\nexec {BIN / prog} \"$@\"\n")
    for prog in ("dat-logger", "dat-agent", "dat-plant"):
        (bindir / prog).chmod(0o755)
    out = tmp_path / "o"
    proc = subprocess.Popen([str(BIN / "dat-sil"), str(SCN / "good" / "small-alg1.scn"), "--out", str(out),
                             "--progress", "0", "--bin-dir", str(bindir)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    with reaped(proc):
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=20)
        elapsed = time.monotonic() - t0
    assert proc.returncode == 130, err
    assert elapsed < 0.5, f"took {elapsed:.2f} s after the signal"
    assert not started.exists(), started.read_text()
    assert "Interrupt" in err and "nothing else was started" in err, err
    time.sleep(2)  # the wrapper's sleep (its shell was stopped) ends by itself
    assert processes_of_run(out) == [] and processes_of_run(bindir) == []


def test_sigterm_at_any_moment_of_the_start_stops_the_run_at_once(tmp_path):
    """SIGTERM to dat-sil at many short delays after its first line (its handlers are
    set), i.e. while it starts the logger, forks 100 agents and the plant, or the run
    steps: every time it exits 130 without a child that needed SIGKILL (dat-sil names
    such a child: the check of "at once"), within 3 s (the end's log sync waits up
    to 2 s for a logger starved by 100 starting agents: 2.1 s under ASan on a loaded
    machine; the bound was 0.6 s), leaves nothing running, and (but
    while the logger starts) a summary.json saying "interrupted". A signal that
    reached a child between fork() and the reset of dat-sil's handler was swallowed
    by it: that child ran on until SIGKILL after the 1 s grace (4 of these 30
    delays with the fork unguarded, each run 1.09 s). Whether the plant or dat-sil
    writes the summary depends on whether the plant was running yet: both are
    accepted, and a run stopped once the plant steps must have the plant's."""
    scn = tmp_path / "long.scn"
    text = re.sub(r"(?m)^duration\s*=.*$", "duration = 30", (SCN / "good" / "small-alg1.scn").read_text())
    scn.write_text(re.sub(r"(?m)^n\s*=.*$", "n = 100", text))
    slow = []
    for k in range(40):
        delay = 0.005 * k
        out = tmp_path / f"o{k}"
        proc = subprocess.Popen([str(BIN / "dat-sil"), str(scn), "--out", str(out), "--progress", "0"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV)
        with reaped(proc):
            first = proc.stderr.readline()
            time.sleep(delay)
            proc.send_signal(signal.SIGTERM)
            t0 = time.monotonic()
            proc.wait(timeout=20)
            elapsed = time.monotonic() - t0
            err = first + proc.stderr.read()
        assert proc.returncode == 130, err
        assert "of SIGTERM: sent SIGKILL" not in err, err
        if elapsed > 3.0:
            slow.append((delay, round(elapsed, 2)))
        assert processes_of_run(out) == []
        if "while starting the logger" in err:
            # nothing but the logger was started: no summary (as when the logger does not start)
            assert not (out / "summary.json").exists()
            continue
        s = json.loads((out / "summary.json").read_text())
        assert (s["status"], s["dat_achieved"]) == ("interrupted", False), s
    assert not slow, f"(delay, seconds to exit) over 3 s: {slow}"
    # and once the plant steps (its first progress line; the delays above may all
    # fall before that on a slow build, e.g. under ASan), the summary is the plant's
    out = tmp_path / "stepping"
    proc = subprocess.Popen([str(BIN / "dat-sil"), str(scn), "--out", str(out), "--progress", "0.2"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV)
    with reaped(proc):
        lines = []
        while not (lines and lines[-1].startswith("progress:")):
            lines.append(proc.stderr.readline())
            assert lines[-1], "".join(lines)  # EOF before the plant stepped
        proc.send_signal(signal.SIGTERM)
        t0 = time.monotonic()
        proc.wait(timeout=20)
        elapsed = time.monotonic() - t0
        err = "".join(lines) + proc.stderr.read()
    assert proc.returncode == 130 and elapsed < 3.0 and "of SIGTERM: sent SIGKILL" not in err, (elapsed, err)
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], "written_by" in s) == ("interrupted", False), s


# ---------------------------------------------------------------- --port-base of a running run

def test_a_port_base_in_use_by_another_run_is_refused(tmp_path):
    """Two runs given the same --port-base (or overlapping blocks) would share
    inboxes: the second is refused with exit 2 before anything starts, naming the
    ports in use, and the first goes on undisturbed (nothing rejected)."""
    from sil_helpers import free_port_base
    base = free_port_base()
    proc, out = start_long_run(tmp_path, extra=("--port-base", str(base)))
    with reaped(proc):
        for other in (base, base + 3):
            out2 = tmp_path / f"second-{other}"
            res = run_sil(SCN / "good" / "small-alg1.scn", out2, "--port-base", str(other), timeout=30)
            assert res.returncode == 2, res.stderr
            assert f"--port-base {other}: port(s) " in res.stderr and "in use" in res.stderr, res.stderr
            assert f"{base + 4}" in res.stderr.split("in use")[0], res.stderr
            assert "nothing started" in res.stderr, res.stderr
            assert not out2.exists()
        assert proc.poll() is None, "the first run ended before the second was tried"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    assert proc.returncode == 130, err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["steps_done"] > 0 and s["rejected"] == 0, s


def test_a_port_block_that_ends_at_65535_is_taken(tmp_path):
    """n = 3 needs 5 ports: --port-base 65531 gives the block 65531..65535, the last
    one there is, and the run completes on it (dat-agent and dat-plant take the same
    block: test_cli). Kills the mutant 'port_base + DTP_PORTS(g_scn.n) > 65536' ->
    '>= 65536' in main (refused as "must leave room"), which survived test_cli,
    test_launcher_input and test_transport -k port before."""
    import socket
    socks = []
    try:
        for p in range(65531, 65536):
            socks.append(socket.socket(socket.AF_INET, socket.SOCK_DGRAM))
            socks[-1].bind(("0.0.0.0", p))
    except OSError as e:
        pytest.skip(f"a port of 65531..65535 is in use here: {e}")
    finally:
        for s in socks:
            s.close()
    out = tmp_path / "o"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--port-base", "65531", timeout=60)
    assert res.returncode == 0, res.stderr
    assert re.search(r"^dat-sil: small-alg1: .*; run \d+, ports 65531\.\.65535$", res.stderr, re.M), res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["steps_done"] == s["steps"], s


# ---------------------------------------------------------------- real-time: a silent plant's step

def test_agents_name_the_step_of_a_silent_realtime_plant(tmp_path):
    """Real-time mode: the agents leaving a stopped plant name the step they were
    at, as in lockstep (they said "at step -1": the real-time path did not count)."""
    proc, out = start_long_run(tmp_path, extra=("--realtime", "--rt-priority", "0"))
    plant = child_pids(proc.pid, "dat-plant")[0]
    err, _ = stop_and_wait(proc, plant, 20)
    steps = [int(k) for k in re.findall(r"no message from the plant for 5 s \(at step (-?\d+)\)", err)]
    assert steps and min(steps) > 0, err


# ---------------------------------------------------------------- an agent that refuses its options

def test_an_agent_that_refuses_its_options_is_named_before_it_joined(tmp_path):
    """dat-agent exits 2 when its command line is refused, before it joins: the
    launcher says so, and when ("during the run" was wrong)."""
    bindir = bin_dir_with(tmp_path, "dat-agent",
                          f"#!/bin/sh\ncase \" $* \" in *' --id 1 '*) exec {BIN / 'dat-agent'} \"$@\" --no-such-option;; esac\n"
                          f"exec {BIN / 'dat-agent'} \"$@\"\n")
    out = tmp_path / "o"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--bin-dir", str(bindir), timeout=60)
    assert res.returncode == 1, res.stderr
    assert re.search(r"dat-sil: FAILED: agent 1 \(pid \d+\) exited with code 2 0\.\d\d s after its start "
                     r"\(dat-agent's code for refused options, before it joins\)", res.stderr), res.stderr
    assert "during the run" not in res.stderr, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "agent died", s


def test_an_agent_that_exits_2_mid_run_is_not_said_to_have_never_joined(tmp_path):
    """A wrapper that runs dat-agent for a second, then exits 2: the agent had
    joined and stepped; the launcher said "(its options were refused) before
    it joined". It says when it exited."""
    res, _, _ = run_with_agent_exiting_mid_run(tmp_path, 1, 2)
    assert res.returncode == 1, res.stderr
    m = re.search(r"dat-sil: FAILED: agent 1 \(pid \d+\) exited with code 2 (\d+\.\d\d) s after its start", res.stderr)
    assert m and float(m.group(1)) >= 1.0, res.stderr
    assert "before it joined" not in res.stderr, res.stderr


def _log_stamps(log: Path):
    import lcm
    return [(ev.timestamp, ev.channel) for ev in lcm.EventLog(str(log), "r")]


def test_a_lossy_control_log_is_said_and_counted(tmp_path):
    """--log-control with the control-tap logger stopped for 1 s mid-run (the
    watch at 60 s): its 4 MiB socket buffer overflows and control messages are
    lost. dat-sil used to say nothing (only dat-inspect showed the gaps); now it
    warns on stderr, and summary.json control_log has the tap copies the
    processes sent (their dtp counts), those logged (per kind) and the lost.
    The merged log stays in timestamp order and lockstep results are unchanged."""
    import lcm
    scn = tmp_path / "c1.scn"
    scn.write_text(re.sub(r"^duration\s*=.*$", "duration = 6",
                          (REPO / "sil" / "scenarios" / "paper-case1.scn").read_text(), flags=re.M))
    out = tmp_path / "o"
    proc = subprocess.Popen([str(BIN / "dat-sil"), str(scn), "--out", str(out), "--progress", "0",
                             "--logger-timeout", "60", "--log-control"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    with reaped(proc):
        part = out / ".log-control.lcm"
        t0 = time.monotonic()
        while time.monotonic() - t0 < 20 and not (part.exists() and part.stat().st_size > 10_000):
            time.sleep(0.02)
        loggers = child_pids(proc.pid, "dat-logger")
        victim = next(p for p in loggers if ".log-control.lcm" in Path(f"/proc/{p}/cmdline").read_bytes().decode())
        os.kill(victim, signal.SIGSTOP)
        try:
            time.sleep(1.0)
        finally:
            os.kill(victim, signal.SIGCONT)
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["steps_done"]) == ("ok", s["steps"]), s
    c = s["control_log"]
    logged = {"SENSOR": 0, "FILTER": 0, "COMMAND": 0}
    for ts, ch in _log_stamps(out / "log.lcm"):
        m = re.fullmatch(r"DAT_\d+_(SENSOR|FILTER|COMMAND)_\d+", ch)
        if m:
            logged[m.group(1)] += 1
    assert c["logged_by_kind"] == logged, (c, logged)
    assert c["logged"] == sum(logged.values())
    assert c["processes"] == c["processes_reported"] == 11, c
    # every step's SENSOR x10, FILTER x10, COMMAND x10 at least (retransmissions on top)
    assert c["sent"] >= 30 * s["steps"], c
    assert c["lost"] == c["sent"] - c["logged"] > 0, c
    assert (f"dat-sil: warning: --log-control: log.lcm misses {c['lost']} of the {c['sent']} control messages "
            "sent") in err, err
    # the kernel's count of what the stopped logger's socket dropped, said by dat-logger
    m = re.search(r"dat-logger: udpm://\S+: (\d+) datagram\(s\) dropped by the kernel", err)
    assert m and int(m.group(1)) >= c["lost"], err
    stamps = [ts for ts, _ in _log_stamps(out / "log.lcm")]
    assert all(a <= b for a, b in zip(stamps, stamps[1:])), "log.lcm is not in timestamp order"


def test_a_log_control_run_with_a_killed_agent_does_not_count_what_was_sent(tmp_path):
    """--log-control and agent 1 killed at step 100 (--kill-agent): the killed agent
    never reports how many tap copies it sent, so how many were sent (and lost) is
    not known: control_log's sent and lost are null, processes 4 (3 agents and the
    plant) and processes_reported fewer, and stderr says so. Kills the mutant
    ctl_json_and_warn 'reports == procs && merged' -> 'merged' (a sum of the reports
    there were, as if complete), which survived test_sil and test_transport -k
    'control or lossy or tap' before."""
    out = tmp_path / "o"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--log-control", "--kill-agent", "1@100", timeout=60)
    assert res.returncode == 1, res.stderr
    assert re.search(r"^dat-sil: FAILED: agent 1 \(pid \d+\) was killed by signal 9", res.stderr, re.M), res.stderr
    c = json.loads((out / "summary.json").read_text())["control_log"]
    assert (c["sent"], c["lost"], c["processes"]) == (None, None, 4) and c["processes_reported"] < 4, c
    assert c["logged"] == sum(c["logged_by_kind"].values()) > 0, c
    assert (f"dat-sil: --log-control: the log holds {c['logged']} control messages; how many were sent is unknown "
            f"({c['processes_reported']} of 4 processes reported their count)\n") in res.stderr, res.stderr
    assert processes_of_run(out) == []


def test_a_log_control_run_is_in_time_order_and_complete(tmp_path):
    """--log-control on a small run: log.lcm's timestamps never go back (the
    logger stamps at receipt, the merge sorts), every SENSOR(k) is stamped
    before TRUTH(k) of its step, and control_log says nothing was lost."""
    import lcm
    sys.path.insert(0, str(GEN_PY))
    from dat import sensor_t, truth_t
    out = tmp_path / "o"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--log-control", timeout=60)
    assert res.returncode == 0, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["control_log"]["lost"] == 0 and s["control_log"]["sent"] == s["control_log"]["logged"], s
    assert "control messages" not in res.stderr, res.stderr
    # a healthy lockstep run sends each message about once: one FILTER per agent and step (steps 0..999),
    # a few resends at most (an agent whose first FILTER of every step missed a neighbour made each step
    # wait a retransmit period and sent twice as many, 30x slower, with status ok and nothing else said)
    kinds, steps, n = s["control_log"]["logged_by_kind"], s["steps"], s["n"]
    for kind in ("SENSOR", "FILTER", "COMMAND"):
        assert n * steps <= kinds[kind] <= 1.1 * n * steps, (kind, kinds)
    prev, sensor, truth = None, {}, {}
    for ev in lcm.EventLog(str(out / "log.lcm"), "r"):
        assert prev is None or ev.timestamp >= prev, (ev.channel, prev - ev.timestamp)
        prev = ev.timestamp
        if re.fullmatch(r"DAT_\d+_SENSOR_0", ev.channel):
            sensor.setdefault(sensor_t.decode(ev.data).step, ev.timestamp)
        elif re.fullmatch(r"DAT_\d+_TRUTH", ev.channel):
            truth[truth_t.decode(ev.data).step] = ev.timestamp
    late = [k for k in truth if k in sensor and sensor[k] > truth[k]]
    assert len(sensor) > 100 and not late, late[:5]


def test_a_logger_whose_log_is_out_of_time_order_is_sorted(tmp_path):
    """A --logger whose stamps are not monotonic (lcm-logger's liblcm 1.3.1
    stamps a recycled receive buffer when it reads it, a fresh one with the
    kernel's time): log.lcm used to be its part renamed (or merged assuming
    each part sorted), out of order. A stand-in logger that writes every other
    event 50 ms early: log.lcm is now sorted by timestamp, with every event."""
    fake = tmp_path / "jitter-logger"
    fake.write_text(f"""#!{sys.executable}
import re, signal, struct, sys, lcm
args = sys.argv[1:]
url = next(a[10:] for a in args if a.startswith("--lcm-url="))
chan = next((a[10:] for a in args if a.startswith("--channel=")), ".*")
path = [a for a in args if not a.startswith("-")][-1]
f = open(path, "wb")
n = [0]
def on(ch, data):
    import time
    ts = int(time.time() * 1e6) - (50000 if n[0] % 2 else 0)
    c = ch.encode()
    f.write(struct.pack(">IqqII", 0xEDA1DA01, n[0], ts, len(c), len(data)) + c + data)
    f.flush()
    n[0] += 1
stop = [False]
signal.signal(signal.SIGINT, lambda *a: stop.__setitem__(0, True))
signal.signal(signal.SIGTERM, lambda *a: stop.__setitem__(0, True))
lc = lcm.LCM(url)
lc.subscribe(chan, on)
def handle():
    try:
        return lc.handle_timeout(20)
    except OSError:  # (EINTR: the stop signal)
        return 0
while not stop[0]:
    handle()
for _ in range(20):
    if handle() <= 0:
        break
f.close()
""")
    fake.chmod(0o755)
    out = tmp_path / "o"
    res = run_sil(SCN / "good" / "small-alg1.scn", out, "--logger", str(fake), timeout=90)
    assert res.returncode == 0, res.stderr
    stamps = [ts for ts, _ in _log_stamps(out / "log.lcm")]
    assert len(stamps) > 100
    back = sum(1 for a, b in zip(stamps, stamps[1:]) if b < a)
    assert back == 0, f"log.lcm goes back in time {back} times"
    assert not (out / ".log-bus.lcm").exists()
