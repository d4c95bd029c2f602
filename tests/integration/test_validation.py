"""Hostile messages sent into a running lockstep run (issue 6, acceptance 5 and the
"messages from outside the run" part of isolation).

One 6-agent ring run (Algorithm 1) is started with a known port block; while it
steps, this test sends bad messages straight into agent 1's inbox and into the
plant's inbox, in LCM's udpm wire format (LC02 short messages, ttl=0), one kind
of defect per message:

  wrong fingerprint, truncated data, trailing bytes, agent id out of range,
  sender that is not a neighbour, step from the past, step far in the future,
  NaN and Inf values, another run's run id, another run's channel prefix.

Then it checks that each was rejected and counted (the agent's per-reason
counts it prints at exit, the summary's rejected_per_agent / rejected_by_plant)
and never used: the run's trajectory is byte-identical to the same scenario run
without the attack.

test_filter_step_window_edges runs one dat-agent alone, as its plant and
neighbours, and sends FILTERs at the edges of the step window (k - 2 .. k + 2).
The LoneAgent tests after it do the same for the other step rules (a skipped
SENSOR step, a SENSOR while waiting for neighbours, --rejoin), the FILTER
retransmission period and target, and the real-time figures (repeats are no new
data, FILTER steps count periods, jitter in microseconds).
"""

from __future__ import annotations

import json
import re
import socket
import struct
import subprocess
import time
from pathlib import Path

import pytest

from sil_helpers import BIN, ENV, SMALL as SCN_SMALL, export as export_run, free_port_base, reaped, scenario_with

GROUP = "239.255.76.67"
N = 6
VICTIM = 1                 # ring: neighbours 0 and 2
NOT_NEIGHBOR = 4


def scenario(tmp_path: Path) -> Path:
    return scenario_with(tmp_path, "validation", n=N, duration=40)


class Injector:
    """Sends LC02 short messages to a port of the run's group, ttl=0 (this host only)."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        self.sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
        self.sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        self.seq = 0

    def send(self, port: int, channel: str, payload: bytes):
        pkt = struct.pack(">II", 0x4C433032, self.seq) + channel.encode() + b"\0" + payload
        self.seq += 1
        self.sock.sendto(pkt, (GROUP, port))


def run_sil(scn: Path, out: Path, port_base: int, timeout=120):
    return subprocess.Popen([str(BIN / "dat-sil"), str(scn), "--out", str(out), "--progress", "0",
                             "--port-base", str(port_base)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)


def run_once_stepping(proc, out: Path, port_base: int) -> int:
    """The run id of a run_sil() run (its first stderr line, which must name
    port_base), once it steps: TRUTH reaches its run-bus log."""
    first = proc.stderr.readline()
    m = re.search(r"run (\d+), ports (\d+)\.\.", first)
    assert m and int(m.group(2)) == port_base, first
    t0 = time.monotonic()
    bus_log = out / ".log-bus.lcm"
    while not (bus_log.exists() and bus_log.stat().st_size > 20_000):
        assert proc.poll() is None and time.monotonic() - t0 < 30, "run did not start stepping"
        time.sleep(0.02)
    return int(m.group(1))


def bad_messages(run: int, prefix: str):
    """(target, channel, payload, reason) of every hostile message; target is
    'agent' (agent VICTIM's inbox) or 'plant'."""
    from dat import command_t, filter_t, sensor_t

    def sensor(step=10**6, **kw):
        m = sensor_t()
        m.run, m.step, m.t, m.agent, m.dim = run, step, step * 1e-3, VICTIM, 2
        m.num_neighbors, m.neighbor = 2, [0, 2]
        m.rel_pos = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
        m.pos = m.vel = m.r = m.vr = m.ar = [0.0, 0.0, 0.0]
        for k, v in kw.items():
            setattr(m, k, v)
        return m.encode()

    def filt(step=10**6, agent=0, **kw):
        m = filter_t()
        m.run, m.step, m.agent, m.dim, m.w = run, step, agent, 2, [0.0, 0.0, 0.0]
        for k, v in kw.items():
            setattr(m, k, v)
        return m.encode()

    def command(step=10**6, agent=0, **kw):
        m = command_t()
        m.run, m.step, m.agent, m.dim, m.status = run, step, agent, 2, 0
        m.u, m.w = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        m.saturations, m.rejected = 0, 0
        for k, v in kw.items():
            setattr(m, k, v)
        return m.encode()

    nan, inf = float("nan"), float("inf")
    sch, fch, cch = f"{prefix}SENSOR_{VICTIM}", f"{prefix}FILTER_0", f"{prefix}COMMAND_0"
    return [
        # agent VICTIM
        ("agent", sch, filt(), "decode"),                              # wrong fingerprint
        ("agent", sch, sensor()[:40], "decode"),                       # truncated
        ("agent", sch, sensor() + b"\0\0\0\0", "decode"),              # trailing bytes
        ("agent", fch, filt(agent=99), "agent"),                       # agent id out of range
        ("agent", fch, filt(agent=-1), "agent"),
        ("agent", fch, filt(agent=N), "agent"),                        # the first id beyond n - 1
        ("agent", f"{prefix}FILTER_{NOT_NEIGHBOR}", filt(agent=NOT_NEIGHBOR), "neighbor"),
        ("agent", sch, sensor(agent=VICTIM + 1), "agent"),             # addressed to another agent
        ("agent", sch, sensor(step=1), "step"),                        # from the past
        ("agent", sch, sensor(step=10**12), "step"),                   # far future
        ("agent", fch, filt(step=1), "step"),
        ("agent", fch, filt(step=10**12), "step"),
        ("agent", sch, sensor(pos=[nan, 0.0, 0.0]), "nonfinite"),
        ("agent", sch, sensor(ar=[0.0, inf, 0.0]), "nonfinite"),
        ("agent", sch, sensor(rel_pos=[[0.0, 0.0, 0.0], [0.0, nan, 0.0]]), "nonfinite"),
        ("agent", sch, sensor(t=nan), "nonfinite"),
        ("agent", fch, filt(w=[0.0, -inf, 0.0]), "nonfinite"),
        ("agent", fch, filt(w=[nan, 0.0, 0.0]), "nonfinite"),
        ("agent", sch, sensor(run=run + 1), "run"),                    # another run's id
        ("agent", f"DAT_{run + 1}_SENSOR_{VICTIM}", sensor(run=run + 1), "run"),  # another run's channel
        # the plant
        ("plant", cch, filt(), "decode"),                              # wrong fingerprint
        ("plant", cch, command()[:30], "decode"),                      # truncated
        ("plant", cch, command() + b"\1", "decode"),                   # trailing bytes
        ("plant", cch, command(agent=99), "agent"),                    # agent id out of range
        ("plant", cch, command(step=10**12), "step"),                  # far future
        ("plant", cch, command(u=[nan, 0.0, 0.0], step=10**12), "step"),
        ("plant", cch, command(run=run + 1), "run"),                   # another run's id
        ("plant", f"DAT_{run + 1}_COMMAND_0", command(run=run + 1), "run"),
        ("plant", f"{prefix}HELLO", filt(), "decode"),                 # garbage hello
        ("plant", f"{prefix}NOSUCH", command(), "decode"),             # a channel the plant does not read
    ]


def agent_reject_counts(err: str, agent: int) -> dict[str, int]:
    m = re.search(rf"^agent {agent}: rejected (\d+) messages:(.*)$", err, re.M)
    if not m:
        return {}
    return {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", m.group(2))}


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("clean")
    scn = scenario(tmp)
    out = tmp / "run"
    proc = run_sil(scn, out, free_port_base(N + 2))
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    return scn, export_run(out), json.loads((out / "summary.json").read_text())


def run_attacked(scn: Path, out: Path, ports: int, messages, rounds: int = 5) -> tuple[dict, str]:
    """A lockstep run of scn into out on a free block of `ports` ports; once it steps,
    messages(run, prefix, base) (a list of (port, channel, payload)) are sent `rounds`
    times, 50 ms apart. The run must still go on after them and complete (exit 0,
    status ok, every step). Returns its summary.json and its stderr."""
    base = free_port_base(ports)
    proc = run_sil(scn, out, base)
    inj = Injector()
    with reaped(proc):
        run = run_once_stepping(proc, out, base)
        msgs = messages(run, f"DAT_{run}_", base)
        for _ in range(rounds):
            for port, ch, payload in msgs:
                inj.send(port, ch, payload)
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before the messages were sent: make it longer"
        _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["steps_done"] == s["steps"], s
    return s, err


def test_bad_messages_are_rejected_counted_and_never_used(clean, tmp_path):
    scn, clean_csv, clean_summary = clean
    assert clean_summary["rejected"] == 0
    out = tmp_path / "attacked"
    msgs = []  # bad_messages(run, prefix), as sent

    def messages(run, prefix, base):
        msgs.extend(bad_messages(run, prefix))
        return [(base + 2 + VICTIM if target == "agent" else base, ch, payload) for target, ch, payload, _ in msgs]

    rounds = 5
    s, err = run_attacked(scn, out, N + 2, messages, rounds)
    # never used: the trajectory is exactly the clean run's
    assert export_run(out) == clean_csv
    # counted, by reason, by the attacked agent: in summary.json and in what it prints at exit
    want: dict[str, int] = {}
    want_plant: dict[str, int] = {}
    for target, _ch, _p, why in msgs:
        w = want if target == "agent" else want_plant
        w[why] = w.get(why, 0) + rounds
    by_reason = s["rejected_by_reason_per_agent"][VICTIM]
    printed = agent_reject_counts(err, VICTIM)
    assert printed == {k: v for k, v in by_reason.items() if v}, (printed, by_reason)
    for why, k in want.items():
        assert by_reason[why] >= k, (why, by_reason, want)
    for why, k in want_plant.items():
        assert s["rejected_by_plant_reason"][why] >= k, (why, s["rejected_by_plant_reason"], want_plant)
    assert s["rejected_per_agent"][VICTIM] >= sum(want.values()), s["rejected_per_agent"]
    # nobody else was attacked
    others = [r for i, r in enumerate(s["rejected_per_agent"]) if i != VICTIM]
    assert others == [0] * (N - 1), s["rejected_per_agent"]
    assert all(sum(r.values()) == 0 for i, r in enumerate(s["rejected_by_reason_per_agent"]) if i != VICTIM)
    n_plant = sum(1 for t, *_ in msgs if t == "plant") * rounds
    assert s["rejected_by_plant"] >= n_plant, (s["rejected_by_plant"], n_plant)


def run_injecting(tmp_path: Path, name: str, messages, rounds: int = 5, **keys) -> dict:
    """run_attacked() on a 20 s lockstep run of small-alg1 (keys replaced) named name.
    Returns its summary.json."""
    return run_attacked(scenario_with(tmp_path, name, duration=20, **keys), tmp_path / "run", 5, messages, rounds)[0]


def test_the_plant_counts_a_wrong_dim_command_and_another_scenarios_hello_by_their_reasons(tmp_path):
    """Into the plant's inbox during a run: a COMMAND of agent 0 with dim 3 (the run's
    p is 2), and HELLOs of agent 0 that are not this scenario's agent 0 (algorithm 2;
    one neighbour instead of its two): rejected_by_plant_reason counts them as "dim"
    and "hello", none as "agent" or "decode", and the run goes on. Kills the mutants
    '? PR_DIM : PR_AGENT' -> '? PR_AGENT : PR_AGENT' in on_command and
    'h.run != c->run ? PR_RUN : PR_HELLO' -> '... : PR_DECODE' in on_hello (and the one
    that drops 'h.num_neighbors == g_scn.degree[h.agent]'), which survived
    test_bad_messages_are_rejected_counted_and_never_used before."""
    from dat import command_t, hello_t

    def messages(run, prefix, base):
        cmd = command_t()
        cmd.run, cmd.step, cmd.agent, cmd.dim, cmd.status = run, 10**6, 0, 3, 0
        cmd.u, cmd.w = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        cmd.saturations, cmd.rejected = 0, 0

        def hello(algorithm, neighbors):
            h = hello_t()
            h.run, h.agent, h.pid, h.algorithm, h.dim = run, 0, 0, algorithm, 2
            h.num_neighbors, h.neighbor, h.arith = len(neighbors), neighbors, "double"
            return h.encode()

        return [(base, f"{prefix}COMMAND_0", cmd.encode()), (base, f"{prefix}HELLO", hello(2, [1, 2])),
                (base, f"{prefix}HELLO", hello(1, [1]))]

    rounds = 5
    why = run_injecting(tmp_path, "plant-reasons", messages, rounds)["rejected_by_plant_reason"]
    assert why["dim"] >= rounds and why["hello"] >= 2 * rounds, why
    assert why["agent"] == 0 and why["decode"] == 0, why


def test_the_plant_counts_bad_rtstats_by_their_reasons(tmp_path):
    """Into the plant's inbox during a lockstep run, RTSTATS_0 messages (an agent's
    end-of-run statistics) that are bad: truncated, with agent id n (the first beyond
    n - 1) and -1, and with another run's id on this run's channel. rejected_by_plant_reason
    counts them as "decode", "agent" (both ids) and "run", and the run goes on. No test
    sent a bad RTSTATS before: the reasons in on_rtstats (and 'm.agent >= g_scn.n')
    were unchecked."""
    from dat import rtstats_t

    def stats(run_id, agent):
        m = rtstats_t()
        m.run, m.agent = run_id, agent
        m.periods = m.missed = m.no_sensor = m.stale_filter = 0
        m.jitter_p50_us = m.jitter_p99_us = m.jitter_max_us = 0.0
        m.rejected, m.missed_by_stretch = [0] * 7, [0] * 5
        return m.encode()

    def messages(run, prefix, base):
        return [(base, f"{prefix}RTSTATS_0", payload)
                for payload in (stats(run, 0)[:20], stats(run, N), stats(run, -1), stats(run + 1, 0))]

    rounds = 5
    why = run_injecting(tmp_path, "plant-rtstats", messages, rounds, n=N)["rejected_by_plant_reason"]
    assert why["decode"] >= rounds and why["agent"] >= 2 * rounds and why["run"] >= rounds, why


def test_summary_rejected_is_the_plants_and_the_agents_together(tmp_path):
    """Undecodable messages into agent 1's inbox and into the plant's during a run:
    summary.json's rejected is rejected_by_plant plus every agent's count
    (docs/summary.md: "by the plant and by the agents"). Kills the mutant that drops
    'total_rej += c->agent_rejected[i]' from write_summary (rejected was the plant's
    alone), which survived test_validation -k bad_messages before."""
    s = run_injecting(tmp_path, "rejected-total",
                      lambda run, prefix, base: [(base + 2 + 1, f"{prefix}SENSOR_1", b"not a sensor message"),
                                                 (base, f"{prefix}COMMAND_0", b"not a command")])
    assert s["rejected_per_agent"][1] > 0 and s["rejected_by_plant"] > 0, s
    assert s["rejected"] == s["rejected_by_plant"] + sum(s["rejected_per_agent"]), s


def plant_with_fake_agents(tmp_path: Path, commands, *extra: str, scn: Path = SCN_SMALL,
                           track: bool = False) -> tuple[subprocess.CompletedProcess, dict]:
    """dat-plant by hand (n = 3, ring; small-alg1 unless scn), this test its three agents:
    every 20 ms each agent's HELLO and then commands(run) (a list of encoded COMMAND_<i>
    payloads by agent, None: none) go into the plant's inbox, until the plant exits
    (--join-timeout and --agent-timeout 0.5 unless extra says otherwise). With track,
    commands(run, k) instead, k the step of the latest SENSOR_0 in agent 0's inbox (-1
    before the first). Returns its result and its summary.json."""
    from dat import hello_t, sensor_t

    base = free_port_base(5)
    run = 4343 + base % 1000
    prefix = f"DAT_{run}_"
    hellos = []
    for i in range(3):
        h = hello_t()
        h.run, h.agent, h.pid, h.algorithm, h.dim = run, i, 0, 1, 2
        h.neighbor = sorted({(i + 1) % 3, (i + 2) % 3})
        h.num_neighbors, h.arith = 2, "double"
        hellos.append(h.encode())
    inbox = None
    if track:
        inbox = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        inbox.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        inbox.bind((GROUP, base + 2))
        inbox.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                         struct.pack("4s4s", socket.inet_aton(GROUP), socket.inet_aton("0.0.0.0")))
        inbox.setblocking(False)
    out = tmp_path / "plant"
    out.mkdir()
    proc = subprocess.Popen([str(BIN / "dat-plant"), str(scn), "--run", str(run), "--prefix", prefix,
                             "--out", str(out), "--port-base", str(base), "--join-timeout", "0.5",
                             "--agent-timeout", "0.5", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    inj = Injector()
    k = -1
    with reaped(proc):
        t0 = time.monotonic()
        while proc.poll() is None and time.monotonic() - t0 < 20:
            while inbox is not None:
                try:
                    pkt = inbox.recv(65536)
                except BlockingIOError:
                    break
                nul = pkt.index(b"\0", 8)
                if pkt[8:nul].decode() == f"{prefix}SENSOR_0":
                    k = max(k, sensor_t.decode(pkt[nul + 1:]).step)
            cmds = commands(run, k) if track else commands(run)
            for i in range(3):
                inj.send(base, f"{prefix}HELLO", hellos[i])
            for i in range(3):
                if cmds[i] is not None:
                    inj.send(base, f"{prefix}COMMAND_{i}", cmds[i])
            time.sleep(0.02)
        _, err = proc.communicate(timeout=20)
    if inbox is not None:
        inbox.close()
    res = subprocess.CompletedProcess(proc.args, proc.returncode, "", err)
    return res, json.loads((out / "summary.json").read_text())


def fake_command(run: int, agent: int, step: int, u0: float = 0.0) -> bytes:
    from dat import command_t
    m = command_t()
    m.run, m.step, m.agent, m.dim, m.status = run, step, agent, 2, 0
    m.u, m.w = [u0, 0.0, 0.0], [0.0, 0.0, 0.0]
    m.saturations, m.rejected = 0, 0
    return m.encode()


def test_lockstep_plant_rejects_a_command_one_step_ahead(tmp_path):
    """Lockstep: the three agents answer the plant's step 0 only with COMMANDs of step
    1: each is from the future (reason "step"), never taken for step 0, so the run stops
    at step 0 naming all three as silent. Kills the mutant 'm.step > c->pl.step' ->
    'm.step > c->pl.step + 1' in on_command (step 0 was done with step 1's commands),
    which survived test_validation -k bad_messages (its future is step 10^12) before."""
    res, s = plant_with_fake_agents(tmp_path, lambda run: [fake_command(run, i, 1) for i in range(3)])
    assert res.returncode == 3, res.stderr
    assert res.stderr == "plant: step 0 (t = 0.000 s): no command from agent(s) 0, 1, 2 within 0.5 s\n", res.stderr
    assert (s["status"], s["steps_done"]) == ("agent silent", 0), s
    assert s["rejected_by_plant_reason"]["step"] >= 3, s["rejected_by_plant_reason"]


def test_lockstep_agent_whose_only_command_is_non_finite_is_named_for_it(tmp_path):
    """Lockstep: agents 0 and 1 answer step 0, agent 2 only with a COMMAND whose u is
    NaN: the plant rejects it ("nonfinite") and, at the agent timeout, names agent 2 for
    its non-finite command (as dat-batch does), not as silent. Kills the mutants that
    disable that naming in lockstep_step ('!c->have_cmd[i] && c->nonfinite_cmd_step[i]
    == c->pl.step' -> '!c->have_cmd[i] && 0 && ...') or drop 'c->nonfinite_cmd_step[i] =
    m.step' in on_command, which survived test_sil -k 'diverging_loop or overflowing_w
    or stopped_agent_is_named_by' and test_validation -k bad_messages before (no test
    sent a non-finite command of the current step)."""
    res, s = plant_with_fake_agents(tmp_path, lambda run: [fake_command(run, 0, 0), fake_command(run, 1, 0),
                                                           fake_command(run, 2, 0, float("nan"))])
    assert res.returncode == 3, res.stderr
    msg = "agent 2: step 0 (t = 0.000 s): non-finite command (the plant rejects it)"
    assert res.stderr == f"plant: {msg}\n", res.stderr
    assert (s["status"], s["error"], s["steps_done"]) == ("agent error", msg, 0), s
    assert "silent" not in s and s["rejected_by_plant_reason"]["nonfinite"] >= 1, s


def test_lockstep_plant_resends_sensors_every_retransmit_ms(tmp_path):
    """--retransmit-ms 50 and three agents that join but never answer step 0: over the
    0.5 s agent timeout the plant re-sends each one's SENSOR(0) every 50 ms (up to 27
    in all; over 6, more than two rounds, is the bound: a loaded machine), not every
    0.5 s. Kills the mutant 'retransmit /= 1000.0' -> 'retransmit /= 100.0' in main's
    option parsing, which survived test_transport -k fault and test_cli -k plant before."""
    res, s = plant_with_fake_agents(tmp_path, lambda run: [None, None, None], "--retransmit-ms", "50")
    assert res.returncode == 3, res.stderr
    assert (s["status"], s["steps_done"]) == ("agent silent", 0), s
    assert 6 < s["retransmits"] <= 33, s["retransmits"]


def test_realtime_plant_takes_no_command_of_a_step_it_has_not_sent(tmp_path):
    """Real time at dt = 0.5 s: three agents that join and answer each SENSOR(k) only
    with COMMANDs of step k + 1, a step the plant has not sent yet. Each is rejected
    ("step"), so no agent counts as alive and the run stops naming all three as silent
    after --agent-timeout 1 (with them taken, the run completed). Kills the mutant
    'm.step > c->pl.step' -> 'm.step > c->pl.step + 1' in on_command's real-time branch,
    which survived test_validation -k bad_messages and test_transport -k
    realtime_mode_reports before."""
    scn = scenario_with(tmp_path, "slow-rt", dt="0.5", duration="3", error_window="1")
    res, s = plant_with_fake_agents(tmp_path, lambda run, k: [fake_command(run, i, k + 1) if k >= 0 else None
                                                              for i in range(3)],
                                    "--realtime", "--agent-timeout", "1", scn=scn, track=True)
    assert res.returncode == 3, res.stderr
    assert re.search(r"^plant: step \d+ \(t = [\d.]+ s\): no command from agent\(s\) 0, 1, 2 for 1 s$",
                     res.stderr, flags=re.M), res.stderr
    assert s["status"] == "agent silent" and s["silent"]["agents"] == [0, 1, 2], s
    assert s["rejected_by_plant_reason"]["step"] >= 3, s["rejected_by_plant_reason"]


# ---------------------------------------------------------------- the FILTER step window, at its edges

def _recv_lc02(sock: socket.socket, channel: str, timeout: float) -> bytes:
    """The payload of the next LC02 message on channel (others skipped)."""
    end = time.monotonic() + timeout
    while True:
        left = end - time.monotonic()
        assert left > 0, f"no {channel} within {timeout} s"
        sock.settimeout(left)
        try:
            pkt = sock.recv(65536)
        except socket.timeout:
            continue
        nul = pkt.index(b"\0", 8)
        if struct.unpack(">I", pkt[:4])[0] == 0x4C433032 and pkt[8:nul].decode() == channel:
            return pkt[nul + 1:]


def test_filter_step_window_edges():
    """A neighbour can be at most one step ahead of the agent or repeat the
    previous step (agent_main.c on_filter): with the agent at step k, a
    FILTER(k + 1) is kept and used, a FILTER(k - 1) is ignored without a count,
    FILTER(k + 2) and FILTER(k - 2) are rejected with reason step.  dat-agent
    runs alone; this test is its plant (SENSOR, EVENT end; COMMANDs read on the
    plant's inbox) and its neighbours 0 and 2.  Checked at k = 0 and k = 1."""
    from dat import command_t, event_t, filter_t, sensor_t

    base = free_port_base(N + 2)
    run = 4242 + base % 1000
    prefix = f"DAT_{run}_"
    plant = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    plant.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    plant.bind((GROUP, base))
    plant.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                     struct.pack("4s4s", socket.inet_aton(GROUP), socket.inet_aton("0.0.0.0")))
    inbox = base + 2 + VICTIM
    inj = Injector()

    def sensor(step):
        m = sensor_t()
        m.run, m.step, m.t, m.agent, m.dim = run, step, step * 1e-3, VICTIM, 2
        m.num_neighbors, m.neighbor = 2, [0, 2]
        m.rel_pos = [[0.5, 0.0, 0.0], [-0.25, 0.0, 0.0]]
        m.pos = m.vel = m.r = m.vr = [0.0, 0.0, 0.0]
        m.ar = [0.125, 0.0, 0.0]
        inj.send(inbox, f"{prefix}SENSOR_{VICTIM}", m.encode())

    def filt(step, agent):
        m = filter_t()
        m.run, m.step, m.agent, m.dim, m.w = run, step, agent, 2, [0.0625 * agent, 0.0, 0.0]
        inj.send(inbox, f"{prefix}FILTER_{agent}", m.encode())

    def command(step):
        while True:
            c = command_t.decode(_recv_lc02(plant, f"{prefix}COMMAND_{VICTIM}", 10))
            if c.step == step and c.status == 0:
                return c

    argv = [str(BIN / "dat-agent"), "--id", str(VICTIM), "--n", str(N), "--algorithm", "1", "--p", "2",
            "--neighbors", "0,2", "--alpha", "20", "--beta", "400", "--gamma", "5", "--dt", "0.001",
            "--run", str(run), "--prefix", prefix, "--url", f"udpm://{GROUP}:{base + 1}?ttl=0",
            "--port-base", str(base), "--plant-timeout", "30", "--join-timeout", "30"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
                            stdin=subprocess.DEVNULL)
    with reaped(proc):
        _recv_lc02(plant, f"{prefix}HELLO", 10)  # its inbox is open
        # step 0, done normally
        sensor(0)
        filt(0, 0)
        filt(0, 2)
        command(0)
        # at step 0: neighbour 0's edges; FILTER(1) is kept for step 1
        for step in (2, -2, -1, 1):
            filt(step, 0)
        time.sleep(0.1)
        # step 1 completes with the kept FILTER_0(1) and neighbour 2's alone
        sensor(1)
        filt(1, 2)
        command(1)
        # at step 1: neighbour 2's edges (FILTER(2) is a step ahead: kept, unused)
        for step in (3, -1, 0, 2):
            filt(step, 2)
        time.sleep(0.2)
        e = event_t()
        e.run, e.step, e.kind, e.reason = run, 1, "end", ""
        inj.send(inbox, f"{prefix}EVENT", e.encode())
        _, err = proc.communicate(timeout=10)
    plant.close()
    assert proc.returncode == 0, err
    # exactly the four beyond the window, with reason step
    assert agent_reject_counts(err, VICTIM) == {"step": 4}, err


# ---------------------------------------------------------------- one dat-agent alone, this test its plant and neighbours

class LoneAgent:
    """dat-agent VICTIM (neighbours 0 and 2, p = 2, Algorithm 1) run alone: this test
    sends its SENSOR, its neighbours' FILTER and the EVENT end into its inbox and
    reads what it sends to the plant's inbox (LC02, ttl=0), as in
    test_filter_step_window_edges."""

    def __init__(self, *extra: str):
        self.base = free_port_base(N + 2)
        self.run = 4343 + self.base % 1000
        self.prefix = f"DAT_{self.run}_"
        self.plant = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        self.plant.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.plant.bind((GROUP, self.base))
        self.plant.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                              struct.pack("4s4s", socket.inet_aton(GROUP), socket.inet_aton("0.0.0.0")))
        self.inbox = self.base + 2 + VICTIM
        self.inj = Injector()
        argv = [str(BIN / "dat-agent"), "--id", str(VICTIM), "--n", str(N), "--algorithm", "1", "--p", "2",
                "--neighbors", "0,2", "--alpha", "20", "--beta", "400", "--gamma", "5", "--dt", "0.01",
                "--run", str(self.run), "--prefix", self.prefix, "--url", f"udpm://{GROUP}:{self.base + 1}?ttl=0",
                "--port-base", str(self.base), "--plant-timeout", "30", "--join-timeout", "30", *extra]
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
                                     stdin=subprocess.DEVNULL)

    def sensor(self, step):
        from dat import sensor_t
        m = sensor_t()
        m.run, m.step, m.t, m.agent, m.dim = self.run, step, step * 1e-2, VICTIM, 2
        m.num_neighbors, m.neighbor = 2, [0, 2]
        m.rel_pos = [[0.5, 0.0, 0.0], [-0.25, 0.0, 0.0]]
        m.pos = m.vel = m.r = m.vr = [0.0, 0.0, 0.0]
        m.ar = [0.125, 0.0, 0.0]
        self.inj.send(self.inbox, f"{self.prefix}SENSOR_{VICTIM}", m.encode())

    def filt(self, step, agent):
        from dat import filter_t
        m = filter_t()
        m.run, m.step, m.agent, m.dim, m.w = self.run, step, agent, 2, [0.0625 * agent, 0.0, 0.0]
        self.inj.send(self.inbox, f"{self.prefix}FILTER_{agent}", m.encode())

    def neighbours(self, step):
        """FILTER(step) of both neighbours, 0 then 2."""
        self.filt(step, 0)
        self.filt(step, 2)

    def complete(self, step):
        """Both neighbours' FILTER(step), then the agent's COMMAND(step) (returned)."""
        self.neighbours(step)
        return self.command(step)

    def recv(self, channel, timeout=10):
        return _recv_lc02(self.plant, f"{self.prefix}{channel}", timeout)

    def command(self, step):
        from dat import command_t
        while True:
            c = command_t.decode(self.recv(f"COMMAND_{VICTIM}"))
            if c.step == step and c.status == 0:
                return c

    def end(self):
        from dat import event_t
        e = event_t()
        e.run, e.step, e.kind, e.reason = self.run, 0, "end", ""
        self.inj.send(self.inbox, f"{self.prefix}EVENT", e.encode())


def test_a_sensor_that_skips_a_step_is_rejected():
    """The plant starts step k + 1 only after step k: at step 0, a SENSOR(2) is refused
    with reason step (agent_main.c on_sensor: k must be cur_step + 1), and step 1 then
    goes as usual.  Kills the mutant that also takes cur_step + 2 ('k != expect' ->
    'k != expect && k != expect + 1': the agent jumped to step 2 and refused step 1),
    which survived the suite before."""
    a = LoneAgent()
    with reaped(a.proc):
        a.recv("HELLO")  # its inbox is open
        a.sensor(0)
        a.complete(0)
        a.sensor(2)
        time.sleep(0.1)
        a.sensor(1)
        a.complete(1)
        a.end()
        _, err = a.proc.communicate(timeout=10)
    a.plant.close()
    assert a.proc.returncode == 0, err
    assert agent_reject_counts(err, VICTIM) == {"step": 1}, err


def test_realtime_counts_a_repeated_sensor_or_filter_as_no_new_data():
    """--realtime (dt = 10 ms): one SENSOR(0) and one FILTER(1) from each neighbour, each
    used fresh by exactly one execution, then every one of them sent again (a repeat is
    not newer: rt_on_sensor / rt_on_filter keep only a larger step).  So the RTSTATS
    figures are no_sensor = periods - 1 and stale_filter = 2 (periods - 1), whenever the
    first ones arrive.  Kills the mutants 'k <= rt_sensor_step' -> '<' (no_sensor =
    periods - 2), 'msg.step <= s->rt_step' -> '<' (stale_filter one less) and
    'rt_stale_filter += !s->rt_fresh' -> '+= s->rt_fresh' (stale_filter 2), which
    survived the suite before."""
    from dat import rtstats_t
    a = LoneAgent("--realtime")
    with reaped(a.proc):
        a.recv("HELLO")
        a.sensor(0)
        a.neighbours(1)
        time.sleep(0.3)
        a.sensor(0)
        a.neighbours(1)
        time.sleep(0.3)
        a.end()
        st = rtstats_t.decode(a.recv(f"RTSTATS_{VICTIM}"))
        _, err = a.proc.communicate(timeout=10)
    a.plant.close()
    assert a.proc.returncode == 0, err
    assert st.periods >= 10, (st.periods, err)  # 0.6 s at 10 ms, a loaded host takes fewer
    assert st.no_sensor == st.periods - 1, (st.periods, st.no_sensor)
    assert st.stale_filter == 2 * (st.periods - 1), (st.periods, st.stale_filter)


def test_a_sensor_for_the_next_step_while_waiting_for_neighbours_is_rejected():
    """Waiting for its neighbours' FILTER(0), the agent refuses a SENSOR(1) with reason
    step (the plant starts step 1 only after every COMMAND(0)): step 0 then completes
    with the FILTERs, and step 1 as usual.  Kills the mutant that drops on_sensor's
    '!first && state != ST_DONE' (step 0 abandoned for step 1, its COMMAND never sent),
    which survived the suite before."""
    a = LoneAgent()
    with reaped(a.proc):
        a.recv("HELLO")
        a.sensor(0)
        time.sleep(0.1)
        a.sensor(1)
        time.sleep(0.1)
        a.complete(0)
        a.sensor(1)
        a.complete(1)
        a.end()
        _, err = a.proc.communicate(timeout=10)
    a.plant.close()
    assert a.proc.returncode == 0, err
    assert agent_reject_counts(err, VICTIM) == {"step": 1}, err


def test_realtime_filter_steps_count_the_periods_also_on_one_sensor_sample():
    """In real time a FILTER's step is the sender's task count (agent_main.c rt_task), so
    that a neighbour takes each period's w_j as new also while the sensor sample stays
    the same: after one SENSOR(0), the FILTER_1 that neighbour 0's inbox receives have
    the steps 1, 2, 3, ... .  Kills the mutant that numbers them with the sensor step
    (all 0: every one after the first dropped by the neighbour as not newer), which
    survived the suite before."""
    from dat import filter_t
    a = LoneAgent("--realtime")
    nbr = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    nbr.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    nbr.bind((GROUP, a.base + 2 + 0))  # neighbour 0's inbox
    nbr.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                   struct.pack("4s4s", socket.inet_aton(GROUP), socket.inet_aton("0.0.0.0")))
    with reaped(a.proc):
        a.recv("HELLO")
        a.sensor(0)
        steps = [filter_t.decode(_recv_lc02(nbr, f"{a.prefix}FILTER_{VICTIM}", 10)).step for _ in range(5)]
        a.end()
        _, err = a.proc.communicate(timeout=10)
    a.plant.close()
    nbr.close()
    assert a.proc.returncode == 0, err
    assert steps == [1, 2, 3, 4, 5], steps


def test_realtime_jitter_is_reported_in_microseconds():
    """A real-time agent stopped (SIGSTOP) for 0.3 s after its first period: the period
    that spans the stop is late by about 0.3 s = 3e5 us, which RTSTATS' jitter_max_us
    reports (and the stop's timer periods as missed).  Kills the mutant that scales the
    jitter by 1e3 instead of 1e6 (milliseconds reported as microseconds), which
    survived the suite before."""
    import os
    import signal
    from dat import rtstats_t
    a = LoneAgent("--realtime")
    with reaped(a.proc):
        a.recv("HELLO")
        a.sensor(0)
        time.sleep(0.1)
        os.kill(a.proc.pid, signal.SIGSTOP)
        time.sleep(0.3)
        os.kill(a.proc.pid, signal.SIGCONT)
        time.sleep(0.1)
        a.end()
        st = rtstats_t.decode(a.recv(f"RTSTATS_{VICTIM}"))
        _, err = a.proc.communicate(timeout=10)
    a.plant.close()
    assert a.proc.returncode == 0, err
    assert 2.5e5 <= st.jitter_max_us < 1e7, st.jitter_max_us  # 0.25 s .. 10 s, in us
    assert st.missed >= 20, st.missed  # 0.3 s at 10 ms


def _inbox_of(a: LoneAgent, agent: int) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.bind((GROUP, a.base + 2 + agent))
    s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                 struct.pack("4s4s", socket.inet_aton(GROUP), socket.inet_aton("0.0.0.0")))
    return s


def _count_filters(sock: socket.socket, channel: str, step: int) -> int:
    """How many FILTER(step) on channel the socket holds (read without waiting)."""
    from dat import filter_t
    sock.setblocking(False)
    n = 0
    while True:
        try:
            pkt = sock.recv(65536)
        except BlockingIOError:
            return n
        nul = pkt.index(b"\0", 8)
        n += pkt[8:nul].decode() == channel and filter_t.decode(pkt[nul + 1:]).step == step


def test_a_waiting_agent_resends_its_filter_every_period_to_the_missing_neighbour_only():
    """--retransmit-ms 20: at step 2 (steps 0 and 1 done normally, so both slots hold a
    FILTER of an earlier step) with neighbour 0's FILTER(2) in and neighbour 2's missing
    for 0.5 s, the agent re-sends its FILTER(2) to neighbour 2 every 20 ms (at least 10
    times, at most once per period) and to neighbour 0 never (it got the first one).
    Kills the mutants 'last_progress >= retransmit' -> '>= 10 * retransmit' (every
    200 ms), missing_neighbors looking at the other step's slot ('step & 1' ->
    '(step + 1) & 1': neighbour 0 called missing too) and missing_neighbors without its
    'step[p] != step' (neighbour 2's FILTER(0) taken for FILTER(2): no re-send), which
    survived the suite before (the faulty runs only got slower)."""
    a = LoneAgent("--retransmit-ms", "20")
    n0, n2 = _inbox_of(a, 0), _inbox_of(a, 2)
    with reaped(a.proc):
        a.recv("HELLO")
        for k in (0, 1):
            a.sensor(k)
            a.complete(k)
        t0 = time.monotonic()
        a.sensor(2)
        a.filt(2, 0)
        time.sleep(0.5)
        a.filt(2, 2)
        a.command(2)
        span = time.monotonic() - t0
        time.sleep(0.05)
        ch = f"{a.prefix}FILTER_{VICTIM}"
        to0, to2 = _count_filters(n0, ch, 2), _count_filters(n2, ch, 2)
        a.end()
        _, err = a.proc.communicate(timeout=10)
    a.plant.close()
    n0.close()
    n2.close()
    assert a.proc.returncode == 0, err
    assert to0 == 1, (to0, to2)
    assert 10 <= to2 <= span / 0.020 + 2, (to2, span)


def test_a_rejoined_agent_keeps_the_step_rules_after_its_first_sensor():
    """--rejoin (a restarted agent) takes its first SENSOR at whatever step the run is
    at (here 5), and from then on the usual rules: a SENSOR(7) after step 5 and a
    FILTER(8) at step 5 are refused with reason step, step 6 goes as usual.  Kills the
    mutants that keep the rejoin exception after the first SENSOR (on_sensor's
    'first && rejoin' -> 'rejoin': any step taken; on_filter's 'rejoin && state ==
    ST_JOINING' -> 'rejoin': any FILTER step kept), which survived the suite before."""
    a = LoneAgent("--rejoin")
    with reaped(a.proc):
        a.recv("HELLO")
        a.sensor(5)
        a.complete(5)
        a.sensor(7)
        a.filt(8, 0)
        time.sleep(0.1)
        a.sensor(6)
        a.complete(6)
        a.end()
        _, err = a.proc.communicate(timeout=10)
    a.plant.close()
    assert a.proc.returncode == 0, err
    assert agent_reject_counts(err, VICTIM) == {"step": 2}, err
