"""The SIL transport (sil/transport.c, docs/transport.md) over real processes:
LCM interoperability of the per-recipient inboxes, opt-in control logging,
isolation of two runs, the join of 100 agents, fault injection, real-time mode.
"""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from sil_helpers import BIN, ENV, SMALL, child_pids, export, free_port_base, pause, reaped, scenario_with


def run_sil(scenario: Path, out: Path, *extra, timeout=120):
    return subprocess.run(
        [str(BIN / "dat-sil"), str(scenario), "--out", str(out), "--progress", "0", *map(str, extra)],
        capture_output=True, text=True, timeout=timeout, env=ENV,
    )


def start_long(tmp_path: Path, *extra, duration=30):
    scn = scenario_with(tmp_path, "long", duration=duration)
    out = tmp_path / "long"
    proc = subprocess.Popen([str(BIN / "dat-sil"), str(scn), "--out", str(out), "--progress", "0", *map(str, extra)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 20:
        log = out / ".log-bus.lcm"
        if log.exists() and log.stat().st_size > 50_000:
            return proc, out
        time.sleep(0.05)
    proc.kill()
    pytest.fail("the run did not start stepping within 20 s")


def listen(url: str, channel_re: str, seconds: float):
    """Subscribes with python-lcm (liblcm) on url; returns [(channel, bytes)]."""
    import lcm
    got = []
    lc = lcm.LCM(url)
    lc.subscribe(channel_re, lambda ch, data: got.append((ch, data)))
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        lc.handle_timeout(50)
    return got


# ---------------------------------------------------------------- LCM interoperability

def test_liblcm_hears_and_decodes_an_agent_inbox(tmp_path):
    """An inbox is an LCM bus: python-lcm (liblcm) on the agent's inbox URL
    receives the plant's SENSOR and the neighbours' FILTER messages and the
    generated types decode them."""
    from dat import filter_t, sensor_t
    base = free_port_base()
    proc, out = start_long(tmp_path, "--port-base", base)
    try:
        got = listen(f"udpm://239.255.76.67:{base + 2 + 1}?ttl=0", r"DAT_\d+_.*", 0.5)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=10)
    sensors = [sensor_t.decode(d) for ch, d in got if re.fullmatch(r"DAT_\d+_SENSOR_1", ch)]
    filters = [filter_t.decode(d) for ch, d in got if re.fullmatch(r"DAT_\d+_FILTER_[02]", ch)]
    assert len(sensors) > 20, [c for c, _ in got][:10]
    assert all(s.agent == 1 and s.dim == 2 and list(s.neighbor) == [0, 2] for s in sensors)
    steps = [s.step for s in sensors]
    assert steps == sorted(steps)
    assert {f.agent for f in filters} == {0, 2}
    # nothing addressed to another agent reaches this inbox
    assert not [c for c, _ in got if re.search(r"SENSOR_(0|2)$|COMMAND_", c)]


def test_liblcm_publisher_reaches_the_plant_inbox(tmp_path):
    """The other direction: a message published with liblcm into the plant's
    inbox is received by the plant's endpoint (and rejected: wrong run id),
    and counted in summary.json."""
    import lcm
    from dat import command_t
    base = free_port_base()
    proc, out = start_long(tmp_path, "--port-base", base)
    try:
        err_line = ""
        m = command_t()
        m.run, m.step, m.agent, m.dim = 12345, 0, 0, 2
        m.u, m.w = [0.0] * 3, [0.0] * 3
        lc = lcm.LCM(f"udpm://239.255.76.67:{base}?ttl=0")
        # the run's own channel name (the run id is the launcher's pid), another run id in the message
        prefix = f"DAT_{proc.pid}_"
        for _ in range(5):
            lc.publish(f"{prefix}COMMAND_0", m.encode())
            time.sleep(0.01)
        time.sleep(0.2)
    finally:
        proc.send_signal(signal.SIGINT)
        _, err_line = proc.communicate(timeout=10)
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted", err_line
    assert s["rejected_by_plant"] >= 5
    assert s["rejected_by_plant_reason"]["run"] >= 5, s["rejected_by_plant_reason"]  # for its wrong run id


@pytest.mark.parametrize("logger", [[], ["--logger", "/usr/bin/lcm-logger"]], ids=["dat-logger", "lcm-logger"])
def test_log_control_records_the_step_traffic_with_lcm_logger(tmp_path, logger):
    """--log-control: a second logger records the tap port, where every
    process sends a copy of its dtp traffic; the log then holds SENSOR/FILTER/
    COMMAND of every agent, decodable with the generated types.  Run with
    Debian's own lcm-logger too: it hears dtp's datagrams as any LCM bus."""
    if logger and not Path(logger[1]).exists():
        pytest.skip("lcm-logger not installed")
    import lcm
    from dat import command_t, filter_t, sensor_t
    out = tmp_path / "logged"
    res = run_sil(SMALL, out, "--log-control", *logger)
    assert res.returncode == 0, res.stderr
    kinds, copies = {}, {}
    for ev in lcm.EventLog(str(out / "log.lcm"), "r"):
        m = re.fullmatch(r"DAT_\d+_(SENSOR|FILTER|COMMAND)_(\d)", ev.channel)
        if m:
            typ = {"SENSOR": sensor_t, "FILTER": filter_t, "COMMAND": command_t}[m.group(1)]
            msg = typ.decode(ev.data)
            assert msg.agent == int(m.group(2))
            kinds.setdefault(m.group(1), set()).add(msg.step)
            copies[(ev.channel, msg.step)] = copies.get((ev.channel, msg.step), 0) + 1
    assert set(kinds) == {"SENSOR", "FILTER", "COMMAND"}
    # one copy per message, not per destination: a FILTER goes to both ring neighbours but is
    # logged once (a retransmission, rare, is logged again: a new send)
    again = sum(c - 1 for c in copies.values())
    assert again <= 0.01 * len(copies), f"{again} repeated copies among {len(copies)} messages"
    # the tap logger may fall behind on a loaded machine (documented), but it records the run
    assert all(len(steps) > 100 for steps in kinds.values()), {k: len(v) for k, v in kinds.items()}
    export(out)


def _lc02(channel: str, payload: bytes, seq: int) -> bytes:
    import struct
    return struct.pack(">II", 0x4C433032, seq) + channel.encode() + b"\0" + payload


def _start_logger(tmp_path: Path, port: int, *opts: str):
    """dat-logger alone on udpm://239.255.76.67:port?ttl=0, proven to record
    (a first message is in its log); returns (proc, log path, sender socket)."""
    import socket
    import lcm
    log = tmp_path / "alone.lcm"
    proc = subprocess.Popen([str(BIN / "dat-logger"), "--quiet", "--flush-interval=10", *opts,
                             f"--lcm-url=udpm://239.255.76.67:{port}?ttl=0", str(log)],
                            stderr=subprocess.PIPE, text=True, env=ENV)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 10:
        tx.sendto(_lc02("T_START", b"x", 0), ("239.255.76.67", port))
        time.sleep(0.05)
        if log.exists() and any(ev.channel == "T_START" for ev in lcm.EventLog(str(log), "r")):
            return proc, log, tx
    proc.kill()
    pytest.fail("dat-logger did not start logging within 10 s")


def _stop_logger(proc, tx=None) -> str:
    """Stops a dat-logger of these tests as dat-sil does (SIGINT: it drains what
    it has and closes its log), closes the test's sender socket; its stderr."""
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=10)
    if tx is not None:
        tx.close()
    return err


def test_logger_stamps_events_at_receipt_even_when_it_is_behind(tmp_path):
    """dat-logger used liblcm 1.3.1's receive thread, which stamps a packet with
    the kernel's receive time only in a receive buffer it has just allocated;
    a recycled one (after its first 2000-odd packets) got the time the thread
    read it. A logger that fell behind (the control tap at full speed) wrote
    events stamped up to 0.7 s late, mixed with exact ones: SENSOR(k) after
    TRUTH(k) in log.lcm and the log out of time order. Now every event carries
    the kernel's receive timestamp: after 3000 messages, the logger is stopped
    for 0.6 s while 200 more are sent, and each is stamped within 50 ms of when
    it was sent, not when the logger got to it."""
    import lcm
    port = free_port_base(1)
    proc, log, tx = _start_logger(tmp_path, port)
    try:
        for k in range(3000):  # past liblcm's pool of fresh receive buffers
            tx.sendto(_lc02("T_WARM", b"w" * 100, k), ("239.255.76.67", port))
            if k % 100 == 99:
                time.sleep(0.01)
        time.sleep(0.5)
        sent = {}
        os.kill(proc.pid, signal.SIGSTOP)  # (our own child)
        try:
            for k in range(200):
                sent[k] = time.time()
                tx.sendto(_lc02("T_LATE", k.to_bytes(4, "big"), 5000 + k), ("239.255.76.67", port))
                time.sleep(0.001)
            time.sleep(0.6)
        finally:
            os.kill(proc.pid, signal.SIGCONT)
        time.sleep(0.5)
    finally:
        err = _stop_logger(proc, tx)
    assert proc.returncode == 0, err
    late = {int.from_bytes(ev.data, "big"): ev.timestamp / 1e6 for ev in lcm.EventLog(str(log), "r")
            if ev.channel == "T_LATE"}
    assert len(late) == 200, len(late)
    lag = max(late[k] - sent[k] for k in late)
    assert lag < 0.05, f"stamped up to {lag:.3f} s after it was sent"
    stamps = [ev.timestamp for ev in lcm.EventLog(str(log), "r")]
    assert len(stamps) >= 3200


def test_logger_stops_soon_while_other_traffic_goes_on(tmp_path):
    """At SIGINT dat-logger drains what it received before, then closes its log. It drained
    while anything came in 20 ms, up to 2 s: another program's messages on the same group and
    port, which its --channel leaves out (another run on the run bus, the default URL), kept
    it for the full 2 s, and every run's end took 2 s more (a killed agent was named, but
    dat-sil exited 2.5 s after the kill). Now it stops at the first datagram received after
    the stop, and what came before is in the log."""
    import threading
    import lcm
    port = free_port_base(1)
    proc, log, tx = _start_logger(tmp_path, port, "--channel=(?:T_START|T_MINE)")
    stop = threading.Event()

    def other_program():
        k = 0
        while not stop.is_set():
            tx.sendto(_lc02("T_OTHER", b"o" * 200, k), ("239.255.76.67", port))
            k += 1
            time.sleep(0.001)

    noise = threading.Thread(target=other_program)
    noise.start()
    try:
        time.sleep(0.2)
        for k in range(500):
            tx.sendto(_lc02("T_MINE", k.to_bytes(4, "big"), 10_000 + k), ("239.255.76.67", port))
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=10)
        took = time.monotonic() - t0
    finally:
        stop.set()
        noise.join()
        tx.close()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert took < 1.0, f"dat-logger took {took:.2f} s to stop while other traffic went on"
    mine = [int.from_bytes(ev.data, "big") for ev in lcm.EventLog(str(log), "r") if ev.channel == "T_MINE"]
    assert mine == list(range(500))
    assert not [ev for ev in lcm.EventLog(str(log), "r") if ev.channel == "T_OTHER"]


def test_logger_reports_datagrams_the_kernel_dropped(tmp_path):
    """A stopped dat-logger's socket buffer (4 MiB) overflows: the kernel drops
    datagrams, and dat-logger used to say nothing (the log just missed them).
    Now it counts them (SO_RXQ_OVFL) and says so at the end, --quiet or not."""
    import lcm
    port = free_port_base(1)
    proc, log, tx = _start_logger(tmp_path, port)
    n = 20000
    try:
        os.kill(proc.pid, signal.SIGSTOP)  # (our own child)
        try:
            for k in range(n):
                tx.sendto(_lc02("T_FLOOD", b"f" * 900, k), ("239.255.76.67", port))
        finally:
            os.kill(proc.pid, signal.SIGCONT)
        time.sleep(1.0)
    finally:
        err = _stop_logger(proc, tx)
    assert proc.returncode == 0, err
    logged = sum(1 for ev in lcm.EventLog(str(log), "r") if ev.channel == "T_FLOOD")
    assert logged < n, "the 4 MiB socket buffer held all 20000 datagrams of 900 B: no drop to report"
    m = re.search(r"dat-logger: udpm://\S+: (\d+) datagram\(s\) dropped by the kernel", err)
    assert m, err
    assert int(m.group(1)) == n - logged, (m.group(1), n, logged)


def test_default_log_is_the_run_bus_only(tmp_path):
    import lcm
    out = tmp_path / "plain"
    res = run_sil(SMALL, out)
    assert res.returncode == 0, res.stderr
    chans = {re.sub(r"^DAT_\d+_", "", ev.channel) for ev in lcm.EventLog(str(out / "log.lcm"), "r")}
    assert {"HELLO", "TRUTH", "EVENT"} <= chans
    assert not [c for c in chans if re.match(r"(SENSOR|FILTER|COMMAND)_", c)]


# ---------------------------------------------------------------- isolation, join

def test_two_runs_side_by_side_do_not_hear_each_other(tmp_path):
    """The same 6-agent scenario alone, then twice at once (each run picks its own
    run id and port block; both loggers on the default run bus): both complete,
    their port blocks are disjoint, nothing of one reaches the other's inboxes,
    and each trajectory is byte-identical to the run made alone."""
    scn = scenario_with(tmp_path, "side", n=6, duration=10)

    def start(o):
        return subprocess.Popen([str(BIN / "dat-sil"), str(scn), "--out", str(o), "--progress", "0"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)

    alone = start(tmp_path / "alone")
    err = alone.communicate(timeout=300)[1]
    assert alone.returncode == 0, err
    outs = [tmp_path / "a", tmp_path / "b"]
    procs = [start(o) for o in outs]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    blocks = []
    for e in errs:
        m = re.search(r"run (\d+), ports (\d+)\.\.(\d+)", e)
        assert m, e
        blocks.append((int(m.group(1)), int(m.group(2)), int(m.group(3))))
    (run_a, lo_a, hi_a), (run_b, lo_b, hi_b) = blocks
    assert run_a != run_b
    assert hi_a < lo_b or hi_b < lo_a, "the two runs share inbox ports"
    sums = [json.loads((o / "summary.json").read_text()) for o in [tmp_path / "alone"] + outs]
    assert sums[1]["transport"]["port_base"] != sums[2]["transport"]["port_base"]
    for s in sums:
        assert s["status"] == "ok" and s["steps_done"] == s["steps"]
        # no other run's message reached an inbox (per-run ports): nothing to reject
        assert s["rejected"] == 0 and s["transport"]["plant_bad_packets"] == 0, s["rejected_per_agent"]
    solo = export(tmp_path / "alone")
    assert len(solo) > 10_000
    assert export(outs[0]) == solo and export(outs[1]) == solo


def test_hundred_agents_join_and_lose_no_first_step(tmp_path):
    scn = scenario_with(tmp_path, "hundred", n=100, duration=0.05, truth_every=1)
    out = tmp_path / "hundred"
    res = run_sil(scn, out, timeout=180)
    assert res.returncode == 0, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["n"] == 100 and s["steps_done"] == s["steps"] == 50
    # the plant's default agent timeout is n/33 s above n = 33 (dat-sil --help): 3.0303 s here (kills
    # the mutant 'agent_timeout = g_scn.n / 33.0 > 1.0 ? g_scn.n / 33.0 : 1.0' -> '1.0' in dat-sil's
    # main, which survived test_transport -k hundred before)
    assert s["slowest_step"]["agent_timeout_s"] == 3.0303, s["slowest_step"]
    rows = list(csv.reader(export(out).decode().splitlines()))
    assert float(rows[1][0]) == 0.0 and len(rows) == 1 + 51  # TRUTH of every step from step 0


# ---------------------------------------------------------------- fault injection

@pytest.fixture(scope="module")
def clean_small(tmp_path_factory):
    out = tmp_path_factory.mktemp("clean") / "clean"
    res = run_sil(SMALL, out)
    assert res.returncode == 0, res.stderr
    return export(out)


@pytest.mark.parametrize("faults", ["drop=0.05,seed=1", "dup=0.1,reorder=0.1,seed=2", "delay=0.05:3,seed=3",
                                    "drop=0.02,dup=0.02,reorder=0.02,delay=0.02:2,seed=4"])
def test_fault_injection_keeps_the_trajectory_byte_identical(tmp_path, clean_small, faults):
    out = tmp_path / "faulty"
    res = run_sil(SMALL, out, "--faults", faults, "--retransmit-ms", "1")
    assert res.returncode == 0, res.stderr
    s = json.loads((out / "summary.json").read_text())
    t = s["transport"]
    # every kind of fault asked for happened (in the plant's sends alone: 3000 SENSORs), so that
    # the byte-identity below covers each of them
    for kind in ("drop", "dup", "reorder", "delay"):
        if f"{kind}=" in faults:
            assert t[f"plant_injected_{kind}s"] > 0, (kind, t)
    if "drop" in faults or "delay" in faults:
        assert s["retransmits"] > 0
    assert export(out) == clean_small


def test_fault_injection_is_seeded(tmp_path):
    a = run_sil(SMALL, tmp_path / "a", "--faults", "drop=0.05,seed=9", "--retransmit-ms", "1")
    b = run_sil(SMALL, tmp_path / "b", "--faults", "drop=0.05,seed=9", "--retransmit-ms", "1")
    assert a.returncode == 0 and b.returncode == 0
    da = json.loads((tmp_path / "a" / "summary.json").read_text())["transport"]["plant_injected_drops"]
    db = json.loads((tmp_path / "b" / "summary.json").read_text())["transport"]["plant_injected_drops"]
    # the first transmission of each SENSOR is hit the same way in both runs; retransmissions
    # (timing-dependent in number) add a few more
    assert da > 0 and db > 0 and abs(da - db) <= max(da, db) // 2


@pytest.mark.parametrize("step", [0, 300])
def test_kill_agent_at_step_fails_the_run_naming_it(tmp_path, step):
    """Also at step 0, the first step (the mutant agent_argv 'kill_at >= 0' -> 'kill_at > 0'
    passed no --kill-at-step for 1@0: a fault-free run exiting 0, which survived the suite)."""
    out = tmp_path / "killed"
    t0 = time.monotonic()
    res = run_sil(SMALL, out, "--kill-agent", f"1@{step}")
    assert res.returncode == 1, res.stderr
    assert time.monotonic() - t0 < 10
    assert f"agent 1: fault injection: killing myself at step {step}\n" in res.stderr, res.stderr
    assert re.search(r"agent 1 \(pid \d+\) was killed by signal 9", res.stderr), res.stderr
    s = json.loads((out / "summary.json").read_text())  # a failed run leaves one, with why (README)
    assert s["status"] == "agent died" and s["dat_achieved"] is False, s
    assert s["steps_done"] < s["steps"]
    # the log says why too: dat-sil's own EVENT abort (step -1), besides the plant's "interrupted"
    import lcm
    import dat
    aborts = [dat.event_t.decode(ev.data) for ev in lcm.EventLog(str(out / "log.lcm"), "r")
              if ev.channel.endswith("_EVENT") and dat.event_t.decode(ev.data).kind == "abort"]
    ours = [e for e in aborts if e.step == -1]
    assert len(ours) == 1 and ours[0].reason == f"dat-sil: agent died: {s['error']}", [
        (e.step, e.reason) for e in aborts]


@pytest.mark.parametrize("step", [0, 300])
@pytest.mark.parametrize("logger", [[], ["--logger", "/usr/bin/lcm-logger"]], ids=["dat-logger", "lcm-logger"])
def test_restart_agent_with_fresh_state_completes(tmp_path, logger, step):
    """Also at step 0 and with lcm-logger, whose log may not hold the plant's start yet when
    the agent stops (it writes late): the restart was refused as an exit 75 "before the start"."""
    if logger and not Path(logger[1]).exists():
        pytest.skip("lcm-logger not installed")
    out = tmp_path / "restarted"
    res = run_sil(SMALL, out, "--restart-agent", f"1@{step}", *logger)
    assert res.returncode == 0, res.stderr
    assert f"restarting agent 1 with fresh state at step {step}" in res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["steps_done"] == s["steps"]


@pytest.mark.parametrize("opts, msg", [
    (["--faults", "drop=2"], "expected a probability"),
    (["--faults", "bogus=0.1"], "unknown"),
    (["--faults", "delay=0.1"], "fault delay '0.1': expected P:STEPS with P in [0, 1) and STEPS in 1..1000"),
    (["--faults", "delay=1:5"], "fault delay '1:5': expected P:STEPS with P in [0, 1)"),
    (["--faults", "drop=1"], "fault drop='1': expected a probability in [0, 1) (at 1 every message is lost"),
    (["--faults", "dup=1.5"], "fault dup='1.5': expected a probability in [0, 1]"),
    (["--faults", "delay=0.1:"], "fault delay '0.1:': expected P:STEPS"),
    (["--faults", "delay=2:5"], "fault delay '2:5': expected P:STEPS"),
    (["--faults", "drop=0.1x"], "fault drop='0.1x': expected a probability in [0, 1)"),
    (["--faults", "seed=-1"], "fault seed '-1': expected an unsigned integer"),  # strtoull took it as 2^64 - 1
    (["--faults", "seed=+1"], "fault seed '+1': expected an unsigned integer"),
    (["--realtime", "--faults", "drop=0.1"], "fault injection is for lockstep mode"),
    # (these two kill the mutants that dropped 'kill_agent >= 0' or 'restart_agent >= 0' from that check)
    (["--realtime", "--kill-agent", "1@5"], "fault injection is for lockstep mode (not with --realtime)"),
    (["--realtime", "--restart-agent", "1@5"], "fault injection is for lockstep mode (not with --realtime)"),
    (["--kill-agent", "7@10"], "agent must be <"),
    (["--kill-agent", "x"], "expected AGENT@STEP"),
    (["--restart-agent", "1@99999"], "step <"),
    (["--retransmit-ms", "0"], "expected a number in 1..1e+06"),
    (["--url", "udpm://10.0.0.1:7667"], "only udpm://239.255.76.67"),
    (["--rt-priority", "5"], "needs --realtime"),
    (["--realtime", "--rt-priority", "100"], "0..99"),
    (["--realtime", "--rt-priority", "-1"], "0..99"),
    (["--realtime", "--rt-priority", "x"], "0..99"),
])
def test_bad_transport_options_are_rejected_before_anything_starts(tmp_path, opts, msg):
    out = tmp_path / "bad"
    res = run_sil(SMALL, out, *opts, timeout=10)
    assert res.returncode == 2, res.stderr
    assert msg in res.stderr
    assert not out.exists()



@pytest.mark.parametrize("opts, msg", [
    (["--kill-agent", "3@10"], "agent must be < 3 and step < 1000"),
    (["--restart-agent", "3@10"], "agent must be < 3 and step < 1000"),
    (["--kill-agent", "0@1000"], "agent must be < 3 and step < 1000"),
    (["--restart-agent", "2@1000"], "agent must be < 3 and step < 1000"),
    (["--kill-agent", "1@100", "--restart-agent", "1@200"], "--kill-agent and --restart-agent name the same agent"),
])
def test_kill_and_restart_agent_just_out_of_range_are_refused(tmp_path, opts, msg):
    """SMALL has n = 3 and 1000 steps (0..999): agent 3 and step 1000 are the first
    values out of range, and one agent cannot be both killed and restarted. Each is
    refused (exit 2, no --out made), not run as a fault-free run that exits 0.
    Kills the mutants 'kill_agent >= g_scn.n' -> '>', 'kill_step >= g_scn.steps'
    -> '>' (and the same for restart), and a dropped same-agent check."""
    out = tmp_path / "bad"
    res = run_sil(SMALL, out, *opts, timeout=10)
    assert res.returncode == 2, res.stderr
    assert msg in res.stderr
    assert not out.exists()


# ---------------------------------------------------------------- real-time mode

def fifo_permitted():
    """Can this process use SCHED_FIFO (what dat-sil's default depends on)?"""
    try:
        pid = os.fork()
    except OSError:
        return False
    if pid == 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            os._exit(0)
        except OSError:
            os._exit(1)
    _, st = os.waitpid(pid, 0)
    return os.WIFEXITED(st) and os.WEXITSTATUS(st) == 0


def has_timerfd(pid: int) -> bool:
    try:
        return any("timerfd" in os.readlink(f) for f in (Path(f"/proc/{pid}/fd")).iterdir())
    except OSError:
        return False


def run_with_the_plant_stopped_at_its_timer(tmp_path: Path, seconds: float):
    """A 1 s real-time run of SMALL whose plant alone is stopped (SIGSTOP) for
    `seconds` as soon as its period timer exists; asserts exit 0; (stderr, summary)."""
    out = tmp_path / "rt"
    proc = subprocess.Popen([str(BIN / "dat-sil"), str(SMALL), "--out", str(out), "--progress", "0",
                             "--realtime", "--rt-priority", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    with reaped(proc):
        plant, t0 = None, time.monotonic()
        while plant is None and time.monotonic() - t0 < 30 and proc.poll() is None:
            pids = child_pids(proc.pid, "dat-plant")
            if pids and has_timerfd(pids[0]):
                plant = pids[0]
            else:
                time.sleep(0.002)
        assert plant is not None, "no dat-plant with a period timer"
        pause(plant, seconds)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    return err, json.loads((out / "summary.json").read_text())


def test_realtime_plant_stalled_past_the_end_counts_only_the_runs_periods(tmp_path):
    """The plant stopped (SIGSTOP) for 1.5 s once its period timer exists, in a 1 s
    run, so the stall covers the end of the run: when it resumes, it integrates what
    is left of the run and ends; the timer's expirations beyond the last period are
    neither integrated nor counted as missed (periods + missed = steps)."""
    _, s = run_with_the_plant_stopped_at_its_timer(tmp_path, 1.5)
    assert s["status"] == "ok" and s["steps_done"] == s["steps"] == 1000, s["status"]
    rt = s["realtime"]
    assert rt["plant_periods"] + rt["plant_missed"] == s["steps"], rt
    assert rt["plant_missed"] > 0  # the periods of the stall that were in the run
    assert s["wall_s"] >= 1.4


def test_realtime_plant_stalled_at_its_start_warns_that_it_did_not_keep_real_time(tmp_path):
    """The plant alone stopped (SIGSTOP) for 1.5 s as soon as its period timer exists,
    in a 1 s run: it missed most of its periods while the agents kept their own clocks,
    so the plant's share alone (over 5 %) makes the real-time warning, on stderr and in
    summary.json. Kills the mutant 'plant_rate > RT_MISSED_WARN || agent_rate >
    RT_MISSED_WARN' -> 'agent_rate > RT_MISSED_WARN' in realtime_check, which survived
    test_transport -k cannot_keep_up (there the agents miss too) and test_sil -k
    stall_of_plant_and_agents before."""
    err, s = run_with_the_plant_stopped_at_its_timer(tmp_path, 1.5)
    rt = s["realtime"]
    assert s["status"] == "ok" and rt["plant_missed"] > 0.05 * s["steps"], rt
    assert rt["warning"] and rt["warning"].startswith("the run did not keep real time at dt = 0.001 s: the plant "
                                                      "missed "), rt
    assert f"plant: warning: {rt['warning']}\n" in err, err


def test_realtime_late_commands_are_not_every_agent_period(tmp_path):
    """late_commands counts the agent-periods integrated with a command older than the
    last sensor step: in a real-time run that completes, the commands answering the
    latest sensor sample are not late, so the count stays under steps x n (the
    mutant counts every agent-period). Kills the mutant 'cmd_step[i] < c->pl.step' ->
    'cmd_step[i] <= c->pl.step' in realtime_run, which survived test_transport -k
    realtime and test_sil -k realtime before."""
    out = tmp_path / "rt"
    res = run_sil(SMALL, out, "--realtime", "--rt-priority", "0")
    assert res.returncode == 0, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["steps_done"] == s["steps"], s
    assert 0 <= s["realtime"]["late_commands"] < s["steps_done"] * s["n"], s["realtime"]


@pytest.mark.parametrize("prio", [[], ["--rt-priority", "0"], ["--rt-priority", "5"]], ids=["default", "normal", "fifo"])
def test_realtime_mode_reports_periods_and_jitter_per_agent(tmp_path, prio):
    out = tmp_path / "rt"
    res = run_sil(SMALL, out, "--realtime", *prio)
    assert res.returncode == 0, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["mode"] == "realtime" and s["status"] == "ok" and s["steps_done"] == s["steps"]
    rt = s["realtime"]
    # the policy: SCHED_FIFO 10 by default where permitted, normal priority with
    # --rt-priority 0; one notice line says which, summary.json records the plant's
    notice = [l for l in res.stderr.splitlines() if l.startswith("dat-sil: real-time mode:")]
    assert len(notice) == 1, res.stderr
    fifo = fifo_permitted()
    if not prio:
        want = "SCHED_FIFO 10" if fifo else "SCHED_OTHER"
        assert ("SCHED_FIFO priority 10 (default" in notice[0]) == fifo, notice[0]
    elif prio[1] == "0":
        want = "SCHED_OTHER"
        assert "normal priority (SCHED_OTHER; --rt-priority 0)" in notice[0], notice[0]
    else:
        if not fifo:  # asked for by name and not permitted: refused (test_explicit_rt_priority_not_permitted...)
            pytest.skip("SCHED_FIFO is not permitted here")
        want = "SCHED_FIFO 5"
        assert "SCHED_FIFO priority 5 (--rt-priority" in notice[0], notice[0]
    assert rt["policy"] == want, (rt["policy"], res.stderr)
    assert isinstance(rt["memory_locked"], bool)
    assert rt["agents_reporting"] == 3
    # the plant runs on wall time: every elapsed period is integrated
    assert rt["plant_periods"] + rt["plant_missed"] == s["steps"]
    assert s["wall_s"] >= 0.95 * s["duration"]
    assert rt["sum_u_minus_sum_ar"]["max"] >= rt["sum_u_minus_sum_ar"]["rms"] >= 0
    # null, or why the run did not keep real time (test_a_realtime_run_that_cannot_keep_up_says_so)
    assert rt["warning"] is None or rt["warning"].startswith("the run did not keep real time"), rt["warning"]
    for a in rt["agents"]:
        # each agent ran its task from its own clock for about the run's length
        assert a["periods"] + a["missed"] > 0.5 * s["steps"]
        j = a["jitter_us"]
        assert 0 <= j["p50"] <= j["p99"] <= j["max"]
        # every missed period is in one stretch bin (dtp_stretch_bin)
        assert list(a["missed_by_stretch"]) == ["1", "2-4", "5-9", "10-49", ">=50"]
        assert sum(a["missed_by_stretch"].values()) == a["missed"]
        assert min(a["missed_by_stretch"].values()) >= 0
    for k, v in rt["missed_by_stretch"].items():
        assert v == sum(a["missed_by_stretch"][k] for a in rt["agents"])
    assert 0 <= rt["missed_rate"] <= 1
    # the log has the agents' statistics too
    import lcm
    chans = {ev.channel for ev in lcm.EventLog(str(out / "log.lcm"), "r")}
    assert len([c for c in chans if re.search(r"_RTSTATS_\d$", c)]) == 3
    export(out)


def test_realtime_algorithm_2_has_no_sum_residual(tmp_path):
    """Real time, Algorithm 2: sum_u_minus_sum_ar is Algorithm 1's sum property
    (Theorem 3.3); Algorithm 2's control law has none (its Σu - Σa^r is
    -κ S1 - κ S2 + β Σw + γ Σ sgn(w) by design, hundreds of m/s² at t = 0), so the
    field is null, not a figure that reads as a timing error."""
    scn = scenario_with(tmp_path, "alg2-rt", algorithm="2", kappa="2", duration="0.5", error_window="0.2")
    out = tmp_path / "rt"
    res = run_sil(scn, out, "--realtime", "--rt-priority", "0")
    assert res.returncode == 0, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert (s["algorithm"], s["status"], s["realtime"]["sum_u_minus_sum_ar"]) == (2, "ok", None), s["realtime"]


def test_explicit_rt_priority_not_permitted_is_refused_before_anything_starts(tmp_path):
    """--rt-priority P > 0 where SCHED_FIFO is not permitted (here: without
    CAP_SYS_NICE, setpriv): refused, exit 2, nothing started and no output
    directory, instead of a notice line claiming SCHED_FIFO P and a run at normal
    priority (every agent then said "running without")."""
    setpriv = shutil.which("setpriv")
    if fifo_permitted():
        if os.geteuid() != 0 or not setpriv:
            pytest.skip("SCHED_FIFO is permitted and cannot be taken away here (needs root and setpriv)")
        cmd = [setpriv, "--bounding-set", "-sys_nice", "--inh-caps", "-sys_nice"]
    else:
        cmd = []
    out = tmp_path / "rt"
    res = subprocess.run(cmd + [str(BIN / "dat-sil"), str(SMALL), "--out", str(out), "--progress", "0",
                                "--realtime", "--rt-priority", "20"],
                         capture_output=True, text=True, env=ENV, timeout=60)
    if cmd and "Operation not permitted" in res.stderr and "setpriv" in res.stderr:
        pytest.skip(f"setpriv cannot drop CAP_SYS_NICE here: {res.stderr.strip()}")
    assert res.returncode == 2, res.stderr
    assert res.stderr.startswith("dat-sil: --rt-priority 20: SCHED_FIFO is not permitted here; nothing started "
                                 "(SCHED_FIFO needs CAP_SYS_NICE or an RLIMIT_RTPRIO of at least 20)"), res.stderr
    assert len(res.stderr.splitlines()) == 1, res.stderr
    assert not out.exists()


def test_a_realtime_run_that_cannot_keep_up_says_so(tmp_path):
    """A real-time run at dt = 10 µs (100 kHz: no host keeps that with its agents
    as processes over UDP) completes, and the plant warns that it did not keep real
    time, with the missed and late shares, on stderr and in summary.json
    realtime.warning (it said nothing: ok and exit 0 with most periods missed)."""
    scn = scenario_with(tmp_path, "fast", dt="0.00001", duration="0.2", error_window="0.1")
    out = tmp_path / "rt"
    res = run_sil(scn, out, "--realtime", "--rt-priority", "0")
    assert res.returncode == 0, res.stderr
    s = json.loads((out / "summary.json").read_text())
    rt = s["realtime"]
    assert s["status"] == "ok" and rt["warning"], rt
    assert rt["plant_missed"] > 0.05 * s["steps"] or rt["missed_rate"] > 0.05, rt
    m = re.search(r"(?m)^plant: warning: (the run did not keep real time at dt = 1e-05 s: the plant missed "
                  r"[\d.]+ % of its periods, the agents [\d.]+ % of theirs, and [\d.]+ % of the agent-periods "
                  r"were integrated with an older step's command \(missing over 5 % is this warning\); its figures are not "
                  r"those of the loop at that period)$", res.stderr)
    assert m and m.group(1) == rt["warning"], (res.stderr, rt["warning"])


def test_logger_reassembles_fragmented_messages(tmp_path):
    """dat-logger reads udpm itself (not liblcm's receive thread): messages over
    one datagram, which liblcm sends as LC03 fragments (a TRUTH of n = 1000 is
    144 kB), are logged whole, byte for byte, on their channel, interleaved with
    short ones, and the channel regex (--channel) is matched on the whole name."""
    import lcm
    import random
    port = free_port_base(1)
    proc, log, tx = _start_logger(tmp_path, port)
    rng = random.Random(7)
    big = [bytes(rng.getrandbits(8) for _ in range(size)) for size in (65536, 144_123, 300_001)]
    try:
        lc = lcm.LCM(f"udpm://239.255.76.67:{port}?ttl=0")
        for k, data in enumerate(big):
            lc.publish("T_BIG", data)
            lc.publish("T_SMALL", k.to_bytes(4, "big"))
            time.sleep(0.05)
        time.sleep(0.5)
    finally:
        err = _stop_logger(proc, tx)
    assert proc.returncode == 0, err
    events = [ev for ev in lcm.EventLog(str(log), "r") if ev.channel in ("T_BIG", "T_SMALL")]
    assert [ev.data for ev in events if ev.channel == "T_BIG"] == big
    assert [int.from_bytes(ev.data, "big") for ev in events if ev.channel == "T_SMALL"] == [0, 1, 2]
    # and a logger that takes one channel records only the whole name's matches
    log2 = tmp_path / "only.lcm"
    proc = subprocess.Popen([str(BIN / "dat-logger"), "--quiet", "--flush-interval=10", "--channel=T_BIG",
                             f"--lcm-url=udpm://239.255.76.67:{port}?ttl=0", str(log2)],
                            stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        time.sleep(0.5)
        for k in range(3):
            lc.publish("T_BIG", big[0])
            lc.publish("T_BIGGER", b"no")
            lc.publish("XT_BIG", b"no")
            time.sleep(0.05)
        time.sleep(0.5)
    finally:
        err = _stop_logger(proc)
    assert proc.returncode == 0, err
    chans = [ev.channel for ev in lcm.EventLog(str(log2), "r")]
    assert chans and set(chans) == {"T_BIG"} and len(chans) <= 3, chans


def _lc03(channel: str, payload: bytes, seq: int, no: int, count: int, chunk: int) -> bytes:
    """Fragment no of count of payload (LCM's LC03), chunk bytes of data each; the channel in fragment 0."""
    import struct
    off = no * chunk
    head = struct.pack(">IIIIHH", 0x4C433033, seq, len(payload), off, no, count)
    return head + (channel.encode() + b"\0" if no == 0 else b"") + payload[off:off + chunk]


def test_logger_channel_regex_is_liblcms(tmp_path):
    """dat-logger's own udpm receiver: --channel is liblcm's regex (GLib's, "^RE$":
    'S_\\d+' matched nothing with POSIX regex, '(?:A|B)' was refused, while
    lcm-logger and dat-logger's own file:// path took them). (And a fragmented
    message with a duplicated fragment and a lost one was logged, one fragment
    short, with uninitialised bytes in its place: the next test.)"""
    import lcm
    port = free_port_base(1)
    for k, (pattern, want) in enumerate(((r"S_\d+", ["S_1", "S_12"]), ("(?:A|B)", ["A", "B"]))):
        log = tmp_path / f"re{k}.lcm"
        proc = subprocess.Popen([str(BIN / "dat-logger"), "--quiet", "--flush-interval=10", f"--channel={pattern}",
                                 f"--lcm-url=udpm://239.255.76.67:{port}?ttl=0", str(log)],
                                stderr=subprocess.PIPE, text=True, env=ENV)
        try:
            lc = lcm.LCM(f"udpm://239.255.76.67:{port}?ttl=0")
            time.sleep(0.5)
            for ch in ("S_1", "S_12", "S_X", "XS_1", "A", "B", "AB", "AX"):
                lc.publish(ch, b"x")
            time.sleep(0.3)
        finally:
            err = _stop_logger(proc)
        assert proc.returncode == 0, err
        assert sorted({ev.channel for ev in lcm.EventLog(str(log), "r")}) == want, (pattern, err)


def test_logger_drops_a_message_with_a_duplicated_and_a_lost_fragment(tmp_path):
    """dat-logger's own udpm receiver: fragment 1 twice
    and fragment 3 never made a whole-looking message; it is not logged, and the
    complete one after it (its fragments in reverse order) is."""
    import lcm
    port = free_port_base(1)
    proc, log, tx = _start_logger(tmp_path, port)
    payload = bytes(range(256)) * 800  # 204800 B in 4 fragments of 60000 B
    try:
        for no in (0, 1, 1, 2):  # fragment 1 twice, fragment 3 never
            tx.sendto(_lc03("T_FRAG", payload, 77, no, 4, 60000), ("239.255.76.67", port))
        for no in (3, 2, 1, 0):  # the next message complete (in any order)
            tx.sendto(_lc03("T_FRAG", payload[::-1], 78, no, 4, 60000), ("239.255.76.67", port))
        time.sleep(0.5)
    finally:
        err = _stop_logger(proc, tx)
    assert proc.returncode == 0, err
    frags = [ev.data for ev in lcm.EventLog(str(log), "r") if ev.channel == "T_FRAG"]
    assert frags == [payload[::-1]], [len(f) for f in frags]


def restart_with_agent_that(tmp_path, opt: str, action: str):
    """dat-sil --restart-agent 1@300 with a --bin-dir dat-agent that runs the shell `action` when
    its command line has opt, and the real dat-agent otherwise: (bin dir, out dir, result)."""
    from sil_helpers import bin_dir_with
    bindir = bin_dir_with(tmp_path, "dat-agent", f"#!/bin/sh\ncase \" $* \" in *' {opt} '*) {action};; esac\n"
                                                 f"exec {BIN / 'dat-agent'} \"$@\"\n")
    out = tmp_path / "o"
    return bindir, out, run_sil(SMALL, out, "--restart-agent", "1@300", "--bin-dir", str(bindir))


def test_a_restart_the_agent_program_refuses_starts_nothing(tmp_path):
    """--restart-agent I@K: the fresh agent's command line (--rejoin) is checked by the agent
    program (--check-only) before anything starts. A program that refuses --rejoin (as
    dat-pil-agent does: a fresh image cannot join a run under way) failed the run only when
    the restart came, at step K; now dat-sil says so at once, exit 2, and starts nothing."""
    bindir, out, res = restart_with_agent_that(tmp_path, "--rejoin", "echo 'stand-in: cannot rejoin' >&2; exit 2")
    assert res.returncode == 2, res.stderr
    assert "stand-in: cannot rejoin\n" in res.stderr, res.stderr
    assert re.search(r"dat-sil: --restart-agent 1@300: agent 1's program .*/dat-agent refuses the restarted agent's "
                     r"command line \(--rejoin; it exited with code 2, above\); nothing started", res.stderr), res.stderr
    assert not out.exists() and "algorithm" not in res.stderr, res.stderr  # not even the run's first line
    res = run_sil(SMALL, out, "--bin-dir", str(bindir))  # the same program runs the scenario without a restart
    assert res.returncode == 0, res.stderr


def test_an_exit_75_before_the_run_started_is_no_restart(tmp_path):
    """--restart-agent I@K replaces agent I when it exits 75 (dat-agent's
    --exit-at-step K), which comes after the plant's start. A --bin-dir wrapper
    that exits 75 at once, before the run started, is not that stop: the launcher
    said "restarting agent 1 with fresh state at step 300" and the run went on
    with the agent restarted at step 0. It is a failed agent, named with when."""
    _, out, res = restart_with_agent_that(tmp_path, "--exit-at-step", "exit 75")
    assert res.returncode == 1, res.stderr
    assert "restarting agent" not in res.stderr, res.stderr
    assert re.search(r"dat-sil: FAILED: agent 1 \(pid \d+\) exited with code 75 before the run started, while the "
                     r"plant waited for every agent to join", res.stderr), res.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "agent died"


def test_agent_stops_on_its_runs_abort_and_ignores_another_runs_end(tmp_path):
    """A joining dat-agent (run 7) stays up on an EVENT "end" of another run
    (run 8) in its inbox and exits 0 at once on its own run's EVENT "abort"
    (not after its --join-timeout, which would be exit 3); the other run's
    event is counted as rejected for its run."""
    import lcm
    from dat import event_t
    base = free_port_base()
    argv = [str(BIN / "dat-agent"), "--id", "0", "--n", "2", "--algorithm", "1", "--p", "2",
            "--neighbors", "1", "--alpha", "2", "--beta", "1", "--gamma", "1", "--dt", "0.001",
            "--run", "7", "--port-base", str(base), "--join-timeout", "30"]
    proc = subprocess.Popen(argv, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    with reaped(proc):
        lc = lcm.LCM(f"udpm://239.255.76.67:{base + 2}?ttl=0")  # agent 0's inbox
        time.sleep(0.3)
        other = event_t()
        other.run, other.step, other.kind, other.reason = 8, 0, "end", ""
        for _ in range(3):
            lc.publish("DAT_EVENT", other.encode())
            time.sleep(0.05)
        time.sleep(0.3)
        assert proc.poll() is None, "another run's end stopped the agent"
        own = event_t()
        own.run, own.step, own.kind, own.reason = 7, 0, "abort", "test"
        t0 = time.monotonic()
        rc = None
        while rc is None and time.monotonic() - t0 < 5:
            lc.publish("DAT_EVENT", own.encode())
            try:
                rc = proc.wait(timeout=0.1)
            except subprocess.TimeoutExpired:
                pass
        _, err = proc.communicate(timeout=10)
    assert rc == 0, err
    assert "run=" in err, err


def _udp_sockets_of(pid: int) -> list[tuple[str, int]]:
    """The (address, port) each UDP socket of process pid is bound to (/proc/net/udp)."""
    import socket
    import struct
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            m = re.fullmatch(r"socket:\[(\d+)\]", os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            continue
        if m:
            inodes.add(m.group(1))
    bound = []
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        f = line.split()
        if f[9] in inodes:
            addr, port = f[1].split(":")
            bound.append((socket.inet_ntoa(struct.pack("=I", int(addr, 16))), int(port, 16)))
    return bound


def _bound_logger(url: str, log: Path):
    """dat-logger --quiet on url into log, once its socket is bound (it creates
    the file after that; nothing is sent); stop it with _stop_logger."""
    proc = subprocess.Popen([str(BIN / "dat-logger"), "--quiet", f"--lcm-url={url}", str(log)],
                            stderr=subprocess.PIPE, text=True, env=ENV)
    t0 = time.monotonic()
    while not log.exists() and proc.poll() is None and time.monotonic() - t0 < 10:
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()[1]
    return proc


@pytest.mark.parametrize("url, bound", [
    ("udpm://:{port}?ttl=0", ("239.255.76.67", "{port}")),
    ("udpm://239.255.76.67?ttl=0", ("239.255.76.67", 7667)),
], ids=["default-group", "default-port"])
def test_logger_udpm_url_defaults_are_liblcms(tmp_path, url, bound):
    """dat-logger's own udpm receiver takes liblcm's defaults for what a udpm://
    URL leaves out: the group 239.255.76.67 and the port 7667. Its socket is bound
    to them (/proc/net/udp; nothing is sent)."""
    port = free_port_base(1)
    url = url.format(port=port)
    want = (bound[0], int(str(bound[1]).format(port=port)))
    proc = _bound_logger(url, tmp_path / "d.lcm")
    try:
        got = _udp_sockets_of(proc.pid)
    finally:
        err = _stop_logger(proc)
    assert proc.returncode == 0, err
    assert got == [want], got


@pytest.mark.parametrize("query, want", [("?ttl=0", 4194304), ("?ttl=0&recv_buf_size=1048576", 1048576),
                                         ("?recv_buf_size=262144&ttl=0", 262144)],
                         ids=["default", "given-last", "given-first"])
def test_logger_socket_buffer_is_recv_buf_size(tmp_path, query, want):
    """dat-logger's own udpm socket asks SO_RCVBUF for the URL's recv_buf_size (4 MiB
    when the URL has none): the kernel grants min(asked, rmem_max), doubled (ss -m's rb).
    Before, recv_buf_size went through atoi, whose 0 for a bad value left the default."""
    port = free_port_base(1)
    proc = _bound_logger(f"udpm://239.255.76.67:{port}{query}", tmp_path / "b.lcm")
    try:
        ss = subprocess.run(["ss", "-u", "-a", "-n", "-m", "-p"], capture_output=True, text=True, timeout=10).stdout
    finally:
        err = _stop_logger(proc)
    assert proc.returncode == 0, err
    m = re.search(rf"239\.255\.76\.67:{port}\b[^\n]*pid={proc.pid}\b[^\n]*\n\s*skmem:\(r\d+,rb(\d+),", ss)
    assert m, ss
    rmem_max = int(Path("/proc/sys/net/core/rmem_max").read_text())
    assert int(m.group(1)) == 2 * min(want, rmem_max), (m.group(0), rmem_max)


def test_logger_stops_at_once_on_an_idle_bus(tmp_path):
    """At SIGINT dat-logger drains what it received before the stop, for at most 2 s; on
    a bus where nothing comes (the first 20 ms receive gets nothing) it stops at once, not
    after those 2 s (the bound here is generous: the drain ends after one empty 20 ms wait)."""
    port = free_port_base(1)
    proc, log, tx = _start_logger(tmp_path, port)
    time.sleep(0.5)  # (the last T_START long received)
    t0 = time.monotonic()
    err = _stop_logger(proc, tx)
    took = time.monotonic() - t0
    assert proc.returncode == 0, err
    assert took < 1.5, f"dat-logger took {took:.2f} s to stop on an idle bus"


def test_logger_counts_datagrams_that_are_not_lcm_messages(tmp_path):
    """dat-logger's own udpm receiver counts (and says at the end, --quiet or not) the
    datagrams that are not LCM messages or are malformed, and logs none of them: one too
    short for an LC02 header (with LC02's magic), one of another magic, an LC02 whose channel
    has no NUL, an LC03 fragment numbered count of count; the good message after them is logged."""
    import struct
    import lcm
    port = free_port_base(1)
    proc, log, tx = _start_logger(tmp_path, port)
    dest = ("239.255.76.67", port)
    try:
        tx.sendto(struct.pack(">I", 0x4C433032) + b"ab", dest)          # 6 bytes, LC02's magic
        tx.sendto(b"NOT AN LCM MESSAGE", dest)                          # another magic
        tx.sendto(struct.pack(">II", 0x4C433032, 1) + b"T_NONUL", dest)  # no NUL after the channel
        payload = bytes(100)
        tx.sendto(_lc03("T_FRAG", payload, 9, 0, 2, 60), dest)
        tx.sendto(struct.pack(">IIIIHH", 0x4C433033, 9, len(payload), 60, 2, 2) + payload[60:], dest)  # no 2 of 2
        tx.sendto(_lc02("T_AFTER", b"ok", 2), dest)
        time.sleep(0.5)
    finally:
        err = _stop_logger(proc, tx)
    assert proc.returncode == 0, err
    assert ("dat-logger: udpm://239.255.76.67:%d?ttl=0: 0 datagram(s) dropped by the kernel (socket receive "
            "buffer full), 4 not LCM or malformed; the log misses them\n" % port) in err, err
    chans = {ev.channel for ev in lcm.EventLog(str(log), "r")}
    assert chans == {"T_START", "T_AFTER"}, chans


def test_logger_write_error_at_the_last_flush_keeps_the_whole_events(tmp_path):
    """A write error at the logger's last flush (here a file size limit of exactly
    3 events, and 5 events still in stdio's buffer when it is stopped: --flush-interval
    of 1000 s) is exit 1 naming FILE and the reason, as one during the run; the log is
    cut back to the whole events that reached it (all 3: the limit is an event's end)
    and the message counts them."""
    import resource
    import socket
    import lcm
    port = free_port_base(1)
    ev_size = 28 + len("T_EVT") + 3  # an event: magic, number, time, 2 lengths, channel, data
    lim = 3 * ev_size
    log = tmp_path / "lim.lcm"

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (lim, lim))

    proc = subprocess.Popen([str(BIN / "dat-logger"), "--quiet", "--flush-interval=1000000",
                             f"--lcm-url=udpm://239.255.76.67:{port}?ttl=0", str(log)],
                            stderr=subprocess.PIPE, text=True, env=ENV, preexec_fn=limit)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    try:
        t0 = time.monotonic()
        while not log.exists() and proc.poll() is None and time.monotonic() - t0 < 10:
            time.sleep(0.05)  # FILE is created once the socket has joined the group
        assert log.exists(), proc.communicate()[1]
        time.sleep(0.2)
        for k in range(5):
            tx.sendto(_lc02("T_EVT", b"%03d" % k, k), ("239.255.76.67", port))
        time.sleep(0.5)
    finally:
        err = _stop_logger(proc, tx)
    assert proc.returncode == 1, err
    assert f"dat-logger: cannot write {log}: File too large\n" in err, err
    assert f"dat-logger: stopped; {log} keeps the 3 whole events written\n" in err, err
    assert log.stat().st_size == lim
    assert [ev.data for ev in lcm.EventLog(str(log), "r")] == [b"000", b"001", b"002"]


def test_logger_stamps_are_the_receipt_time_to_the_microsecond(tmp_path):
    """Each event's stamp is its receipt time: between the time just before it was sent
    and a little after (50 ms: a generous bound), neither earlier nor later; 20 messages
    sent over 0.5 s, so that a stamp wrong below the second shows."""
    import lcm
    port = free_port_base(1)
    proc, log, tx = _start_logger(tmp_path, port)
    sent = {}
    try:
        for k in range(20):
            t0 = time.time()
            tx.sendto(_lc02("T_WHEN", k.to_bytes(4, "big"), 100 + k), ("239.255.76.67", port))
            sent[k] = (t0, time.time())
            time.sleep(0.025)
        time.sleep(0.3)
    finally:
        err = _stop_logger(proc, tx)
    assert proc.returncode == 0, err
    got = {int.from_bytes(ev.data, "big"): ev.timestamp / 1e6 for ev in lcm.EventLog(str(log), "r")
           if ev.channel == "T_WHEN"}
    assert sorted(got) == list(range(20)), sorted(got)
    off = [(got[k] - sent[k][0], sent[k][1] + 0.05 - got[k]) for k in got]
    assert all(a >= -0.001 and b >= 0 for a, b in off), off


def test_logger_drain_through_liblcm_ends_within_its_2_s(tmp_path):
    """Through liblcm (a URL that is not udpm://), dat-logger drains after SIGINT while
    messages keep coming, for at most 2 s: here a file:// bus replaying, in real time, a
    log of 30 s with an event every 5 ms is still going when the logger is stopped; it
    stops within those 2 s (the bound here is generous), not at the replay's end."""
    import lcm
    src = tmp_path / "src.lcm"
    w = lcm.EventLog(str(src), "w", overwrite=True)
    for k in range(6000):
        w.write_event(1_000_000_000_000 + k * 5000, "T_REPLAY", k.to_bytes(4, "big"))
    w.close()
    log = tmp_path / "out.lcm"
    proc = subprocess.Popen([str(BIN / "dat-logger"), "--quiet", "--flush-interval=10",
                             f"--lcm-url=file://{src}?speed=1", str(log)],
                            stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 10:
            time.sleep(0.1)
            if log.exists() and any(True for _ in lcm.EventLog(str(log), "r")):
                break
        else:
            pytest.fail("dat-logger did not log the replay within 10 s")
        time.sleep(0.5)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert took < 8, f"dat-logger took {took:.2f} s to stop while the replay went on"
    got = [int.from_bytes(ev.data, "big") for ev in lcm.EventLog(str(log), "r")]
    assert got == list(range(len(got))) and len(got) < 6000, len(got)
