"""dat-agent's and dat-plant's own command lines, run by hand (dat-sil checks
what it passes them by the same bounds, test_sil): a typo in a number is exit 2
naming the option and its range, never a silent 0 from atoi/strtod (an agent
id 0, a run 0, a port block at 0, a timeout of 0); a --url with ttl > 0 is
refused without --multi-host, as by dat-sil. Each refusal comes before any
socket is opened; nothing here sends anything."""

from __future__ import annotations

import signal
import subprocess
import time

import pytest

from sil_helpers import BIN, ENV, SCN, SMALL, free_port_base, scenario_with

# a complete, valid agent command line; each case below replaces one value
AGENT = {"--id": "1", "--n": "4", "--algorithm": "1", "--p": "2", "--neighbors": "0,2",
         "--alpha": "2", "--beta": "1", "--gamma": "1", "--dt": "0.001", "--run": "7",
         "--port-base": "40000"}


def agent_argv(**change) -> list[str]:
    opts = dict(AGENT)
    opts.update({f"--{k.replace('_', '-')}": v for k, v in change.items()})
    argv = [str(BIN / "dat-agent")]
    for k, v in opts.items():
        argv += [k, v]
    return argv


def run(argv: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(argv, capture_output=True, text=True, timeout=10, env=ENV,
                          stdin=subprocess.DEVNULL)


@pytest.mark.parametrize("opt,value,message", [
    ("--id", "x", "expected an integer in 0..65535"),
    ("--id", "1.5", "expected an integer in 0..65535"),
    ("--n", "4x", "expected an integer in 2..65535"),
    ("--algorithm", "3", "expected an integer in 1..2"),
    ("--p", "", "expected an integer in 1..3"),
    ("--run", "-1", "expected an integer in 0..2147483647"),
    ("--port-base", "40000abc", "expected an integer in 1024..65535"),
    ("--alpha", "two", "expected a finite number"),
    ("--dt", "1ms", "expected a finite number"),
    ("--eps", "nan", "expected a finite number"),
    ("--gamma", "inf", "expected a finite number"),
    ("--plant-timeout", "0", "expected a number in 0.001..1e+06"),
    ("--retransmit-ms", "5x", "expected a number in 1..1e+06"),
    ("--rt-priority", "high", "expected an integer in 0..99"),
    ("--kill-at-step", "-3", "expected an integer in 0..9223372036854775807"),
])
def test_agent_bad_number_is_a_usage_error(opt, value, message):
    res = run(agent_argv(**{opt[2:].replace("-", "_"): value}))
    assert res.returncode == 2, res.stderr
    assert res.stderr == f"dat-agent: {opt} '{value}': {message}\n"


@pytest.mark.parametrize("drop,message", [
    ("--n", "dat-agent: --n N (at least 2) is required"),
    ("--id", "dat-agent: --id I in 0..3 (n = 4) is required"),
    ("--neighbors", "dat-agent: --neighbors j,k,... (at least one) is required"),
    ("--run", "dat-agent: --run RUN is required"),
    # a gain or dt left out (the core's check said only "gains must be finite and > 0")
    ("--algorithm", "dat-agent: --algorithm 1|2 is required"),
    ("--p", "dat-agent: --p P is required"),
    ("--alpha", "dat-agent: --alpha A is required"),
    ("--beta", "dat-agent: --beta B is required"),
    ("--gamma", "dat-agent: --gamma G is required"),
    ("--dt", "dat-agent: --dt DT is required"),
])
def test_agent_missing_option_is_named(drop, message):
    """A required option left out is named before the usage text (only the usage was printed)."""
    argv = [str(BIN / "dat-agent")]
    for k, v in AGENT.items():
        if k != drop:
            argv += [k, v]
    res = run(argv)
    assert res.returncode == 2
    assert res.stderr.startswith(message + "\nusage: dat-agent "), res.stderr


def test_agent_algorithm_2_needs_kappa():
    res = run(agent_argv(algorithm="2"))
    assert res.returncode == 2
    assert res.stderr.startswith("dat-agent: --kappa K (Algorithm 2) is required\nusage: dat-agent "), res.stderr
    res = run(agent_argv(algorithm="2", kappa="0"))  # given, but not a gain: the core's reason
    assert res.returncode == 2 and "agent 1: invalid configuration: " in res.stderr, res.stderr


@pytest.mark.parametrize("prog", ["dat-sil", "dat-plant", "dat-agent", "dat-batch", "dat-scenario", "dat-logger"])
def test_every_program_has_help_on_stdout(prog):
    """--help: the usage on stdout (dat-sil --help | less shows it), exit 0,
    nothing on stderr; dat-plant and dat-logger refused it as an unknown option."""
    res = run([str(BIN / prog), "--help"])
    assert (res.returncode, res.stderr) == (0, ""), res.stderr
    assert res.stdout.startswith(f"usage: {prog} "), res.stdout


def test_sil_help_gives_the_defaults():
    out = run([str(BIN / "dat-sil"), "--help"]).stdout
    for text in ("default udpm://239.255.76.67:7667?ttl=0", "default 5; 0: no watch", "default 10 in the plant, 5 in the agents",
                 "default 1; 0: none", "default 10 where permitted", "1 s, n/33 s if longer"):
        assert text in out, text


def test_batch_and_scenario_help_describe_their_options():
    """dat-batch --help and dat-scenario --help were usage lines only: no option described."""
    out = run([str(BIN / "dat-batch"), "--help"]).stdout
    for text in ("--no-log           write no log.lcm", "--run ID           the run number", "default 200",
                 "default 31", "default: the scenario's truth_every", "Exit: 0 run completed"):
        assert text in out, text
    out = run([str(BIN / "dat-scenario"), "--help"]).stdout
    for text in ("--check    exit 0 if FILE is a valid scenario", "--bounds   with --json", "bounds_half",
                 "1 stdout cannot be written"):
        assert text in out, text


def test_options_that_would_be_ignored_are_refused(tmp_path):
    """dat-scenario --check --bounds (bounds are part of --json's output) and
    dat-batch --core-bench --out (the bench writes no run) were accepted and
    the option ignored."""
    res = run([str(BIN / "dat-scenario"), "--check", "--bounds", str(SMALL)])
    assert res.returncode == 2 and res.stderr == ("dat-scenario: --bounds adds the input bounds to --json's output; "
                                                  "it is not for --check\n"), res.stderr
    res = run([str(BIN / "dat-batch"), str(SMALL), "--core-bench", "--out", str(tmp_path / "o")])
    assert res.returncode == 2 and "--core-bench writes no run" in res.stderr, res.stderr
    assert not (tmp_path / "o").exists()


def test_agent_id_beyond_n_is_named():
    res = run(agent_argv(id="4"))
    assert res.returncode == 2 and res.stderr.startswith("dat-agent: --id I in 0..3 (n = 4) is required\n"), res.stderr


# ids are digits, as --id takes one, and upsilon0 decimal numbers, as in the other options
# and the scenario files: strtod read a '+', leading blanks, 0x0, inf and 1e0 in these lists; and a
# trailing comma (an empty last entry, as "1,,0") was taken for the end of the list, and an empty
# --upsilon0 '' for none given (upsilon0 stayed 0)
@pytest.mark.parametrize("value", ["0.5,2", "+0,2", "0, 2", "0x0,2", "0,2e", "1e0,2", "0,99999", "0,2,", ""])
def test_agent_neighbors_must_be_ids(value):
    res = run(agent_argv(neighbors=value))
    assert res.returncode == 2
    assert res.stderr == f"dat-agent: --neighbors '{value}': expected agent ids separated by commas\n"


@pytest.mark.parametrize("value", ["0,x", "0x1,0", "inf,0", "0, 1", "1,,0", "1,0,", "1,", "", "0,0,0,0"])
def test_agent_upsilon0_must_be_decimal_numbers(value):
    res = run(agent_argv(upsilon0=value))
    assert res.returncode == 2
    assert res.stderr == f"dat-agent: bad --upsilon0 '{value}'\n"
    res = run(agent_argv(upsilon0="-0.5,1e-3,.25") + ["--check-only"])  # the shapes it takes
    assert res.returncode == 0, res.stderr


# agent 1 of n = 4: its neighbours are distinct ascending ids in 0..3 other than 1; a repeated
# id would leave one of the core's neighbour slots that no FILTER ever fills (the agent waits
# for it forever)
@pytest.mark.parametrize("value", ["0,0", "0,2,2", "2,0", "0,1", "0,4"])
def test_agent_neighbors_must_be_distinct_ascending_other_ids(value):
    """Kills the mutant 'neighbor[j] <= neighbor[j - 1]' -> '<' (a repeated neighbour id
    taken), which survived the suite before."""
    res = run(agent_argv(neighbors=value) + ["--check-only"])
    assert res.returncode == 2, res.stderr
    assert res.stderr == "agent 1: --neighbors must be ascending ids in 0..3 other than 1\n"


def test_agent_port_block_must_end_at_65535():
    """n = 4: the block is base .. base + 5 (plant, tap, agents 0..3), so --port-base 65530
    is the highest that fits and 65531 is refused (agent 3's inbox would be port 65536,
    htons: port 0).  Kills the mutant 'port_base + DTP_PORTS(n) > 65536' -> '> 65537',
    which survived the suite before."""
    res = run(agent_argv(port_base="65530") + ["--check-only"])
    assert res.returncode == 0, res.stderr
    res = run(agent_argv(port_base="65531") + ["--check-only"])
    assert res.returncode == 2
    assert res.stderr == "agent 1: --port-base must leave room for 6 ports in 1024..65535\n"


def test_agent_takes_up_to_the_firmwares_neighbour_count():
    """DAT_MAX_NEIGHBORS (8) neighbours are a configuration the firmware holds (exit 0 with
    --check-only), 9 are refused naming the limit.  Kills the mutant 'nnb > DAT_MAX_NEIGHBORS'
    -> 'nnb >= DAT_MAX_NEIGHBORS' in agent_main.c, which survived test_cli before."""
    res = run(agent_argv(id="0", n="10", neighbors="1,2,3,4,5,6,7,8") + ["--check-only"])
    assert res.returncode == 0, res.stderr
    res = run(agent_argv(id="0", n="10", neighbors="1,2,3,4,5,6,7,8,9") + ["--check-only"])
    assert res.returncode == 2
    assert res.stderr == "agent 0: 9 neighbours, the firmware supports at most 8\n"


def test_agent_unexpected_argument_is_named():
    """An operand after the options (a value whose option was left out) is exit 2 naming it
    before the usage, not ignored.  Kills the mutant that drops 'optind != argc' from
    agent_main.c's check, which survived test_cli before."""
    res = run(agent_argv() + ["--check-only", "0.5"])
    assert res.returncode == 2
    assert res.stderr.startswith("dat-agent: unexpected argument '0.5'\nusage: dat-agent "), res.stderr


def _udp_port_bound(port: int) -> bool:
    """Whether some socket of this host is bound to UDP port (read from /proc, binding nothing)."""
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            lines = open(table).read().splitlines()[1:]
        except OSError:
            continue
        if any(line.split()[1].endswith(f":{port:04X}") for line in lines):
            return True
    return False


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_agent_stopped_by_a_signal_exits_128_plus_it(sig):
    """dat-agent's exit code 128 + N when stopped by signal N with no other error (its head
    comment; dat-sil tells a stopped agent from a failed one by it): a SIGTERM or SIGHUP
    while it waits for the plant is exit 143 or 129.  Kills the mutant 'rc = 128 +
    (int)g_signal' -> 'rc = 128' in agent_main.c, which survived test_cli before."""
    base = free_port_base(6)
    p = subprocess.Popen(agent_argv(port_base=str(base)), stderr=subprocess.PIPE, text=True, env=ENV,
                         stdin=subprocess.DEVNULL)
    try:
        for _ in range(400):  # its inbox (agent 1: base + 3) is bound after its signal handlers are set
            if _udp_port_bound(base + 3) or p.poll() is not None:
                break
            time.sleep(0.025)
        assert p.poll() is None, p.communicate()[1]
        p.send_signal(sig)
        err = p.communicate(timeout=10)[1]
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 128 + sig, err


def test_agent_takes_no_end_event_with_trailing_bytes():
    """An EVENT whose decode leaves bytes over (a message of another type or a corrupted one
    that happens to start like an event) is a decode rejection, not an end of the run: the
    agent stops only at the well-formed "end" after it, and says it rejected the first.
    Kills the mutant that deletes the reject(a, DAT_REJ_DECODE) of agent_main.c's on_event
    for what dat_lcm_event_ok refuses (the refusal went uncounted), which survived
    test_cli, test_transport and test_validation -k reject before."""
    import socket
    from dat import event_t
    ev = event_t()
    ev.run, ev.step, ev.kind, ev.reason = 7, -1, "end", ""
    data = ev.encode()
    base = free_port_base(6)
    p = subprocess.Popen(agent_argv(port_base=str(base)), stderr=subprocess.PIPE, text=True, env=ENV,
                         stdin=subprocess.DEVNULL)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # as the plant sends: the run's group, ttl 0
    tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    try:
        for _ in range(400):  # agent 1's inbox: base + 3
            if _udp_port_bound(base + 3) or p.poll() is not None:
                break
            time.sleep(0.025)
        assert p.poll() is None, p.communicate()[1]
        tx.sendto(_lc02("DAT_EVENT", data + b"\0", 1), ("239.255.76.67", base + 3))
        time.sleep(0.3)
        assert p.poll() is None, p.communicate()[1]  # still waiting for its plant
        tx.sendto(_lc02("DAT_EVENT", data, 2), ("239.255.76.67", base + 3))
        err = p.communicate(timeout=10)[1]
    finally:
        tx.close()
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 0, err
    assert "agent 1: rejected 1 messages: decode=1\n" in err, err


def _lc02(channel: str, payload: bytes, seq: int) -> bytes:
    """One LCM datagram (LC02: magic, sequence number, channel, payload), as the agents' inboxes take them."""
    import struct
    return struct.pack(">II", 0x4C433032, seq) + channel.encode() + b"\0" + payload


def test_agent_ttl_above_zero_needs_multi_host():
    res = run(agent_argv(url="udpm://239.255.76.67:7667?ttl=1"))
    assert res.returncode == 2
    assert "agent 1: --url ttl=1 would send multicast off this host (add --multi-host" in res.stderr


def test_agent_check_only_checks_everything_and_starts_nothing():
    """--check-only (dat-sil's check of a --restart-agent command line before the run): exit 0
    for a command line the agent would run, with nothing bound (it would wait for the plant
    for --join-timeout otherwise); exit 2 with the same reason as a run for one it refuses,
    also one only the core rejects."""
    t0 = time.monotonic()
    res = run(agent_argv(join_timeout="5") + ["--check-only"])
    assert res.returncode == 0 and res.stderr == "" and time.monotonic() - t0 < 5, res.stderr
    res = run(agent_argv(alpha="-2") + ["--check-only"])
    assert res.returncode == 2 and "agent 1: invalid configuration" in res.stderr, res.stderr
    res = run(agent_argv(url="udpm://239.255.76.67:7667?ttl=1") + ["--check-only"])
    assert res.returncode == 2 and "would send multicast off this host" in res.stderr, res.stderr


@pytest.mark.parametrize("dt", ["0", "-0.001"])
def test_agent_dt_not_above_0_gets_the_core_s_reason(dt):
    """dt <= 0 is the core's to refuse ('dt must be finite and > 0'), not a period that
    'rounds to 0' in the build's format (dat_port_config checks the format only for
    dt > 0).  Kills the mutant that drops config_dt's 'dt > 0.0 &&', which survived the
    suite before."""
    res = run(agent_argv(dt=dt) + ["--check-only"])
    assert res.returncode == 2
    assert res.stderr == "agent 1: invalid configuration: dt must be finite and > 0\n"


def test_agent_gain_checked_by_the_core():
    """A number that parses but breaks the core's rules gets the core's reason;
    a large one the scenario allows is not refused by the option parser."""
    res = run(agent_argv(alpha="-2"))
    assert res.returncode == 2
    assert "agent 1: invalid configuration" in res.stderr
    res = run(agent_argv(alpha="2e12", url="udpm://239.255.76.67:7667?ttl=1"))  # refused later, at the url
    assert res.returncode == 2 and "would send multicast off this host" in res.stderr


def plant_argv(tmp_path, *extra: str) -> list[str]:
    (tmp_path / "out").mkdir(exist_ok=True)
    return [str(BIN / "dat-plant"), str(SMALL), "--run", "7", "--out", str(tmp_path / "out"),
            "--port-base", "40000", *extra]


@pytest.mark.parametrize("what", ["missing", "file"])
def test_plant_out_must_be_a_directory_before_anything_starts(tmp_path, what):
    """dat-plant by hand with an --out it cannot write: said at once, exit 2 (it
    ran the whole join and failed at the end, writing summary.json)."""
    out = tmp_path / "nodir"
    if what == "file":
        out.write_text("x\n")
    argv = plant_argv(tmp_path)
    argv[argv.index("--out") + 1] = str(out)
    res = run(argv)
    assert res.returncode == 2
    assert res.stderr == f"plant: --out {out}: {'No such file or directory' if what == 'missing' else 'not a directory'}\n"


@pytest.mark.parametrize("opt,value,message", [
    ("--run", "1x", "expected an integer in 0..2147483647"),
    ("--port-base", "12ab", "expected an integer in 1024..65535"),
    ("--join-timeout", "soon", "expected a number in 0.001..1e+06"),
    ("--agent-timeout", "0", "expected a number in 0.001..1e+06"),
    ("--retransmit-ms", "-5", "expected a number in 1..1e+06"),
    ("--progress", "1s", "expected a number in 0..1e+06"),
    ("--rt-priority", "100", "expected an integer in 0..99"),
])
def test_plant_bad_number_is_a_usage_error(tmp_path, opt, value, message):
    res = run(plant_argv(tmp_path, opt, value))
    assert res.returncode == 2, res.stderr
    assert res.stderr == f"dat-plant: {opt} '{value}': {message}\n"


@pytest.mark.parametrize("drop", ["--out", "--run", "SCENARIO"])
def test_plant_missing_out_run_or_scenario_is_the_usage(tmp_path, drop):
    """dat-plant by hand without --out, --run or its scenario: the usage line, exit 2,
    before anything is opened (--join-timeout 0.2: a plant that starts anyway ends
    soon). Kills the mutant 'run < 0 || !out_dir' -> 'run < 0' in main (without --out
    it said "plant: --out (null): Bad address"), which survived test_cli and
    test_sil before."""
    argv = plant_argv(tmp_path, "--join-timeout", "0.2")
    if drop == "SCENARIO":
        argv.remove(str(SMALL))
    else:
        del argv[argv.index(drop):argv.index(drop) + 2]
    res = run(argv)
    assert res.returncode == 2, res.stderr
    assert res.stderr == "usage: dat-plant SCENARIO --run RUN --out DIR --port-base PORT [options]\n"


def test_plant_port_block_must_end_at_65535(tmp_path):
    """n = 3: the block is base .. base + 4 (plant, tap, agents 0..2), so --port-base
    65532 is refused (agent 2's inbox would be port 65536), before any socket is opened
    (--join-timeout 0.2: a plant that starts anyway ends soon). Kills the mutant
    'port_base + DTP_PORTS(g_scn.n) > 65536' -> '> 65537' in main, which survived
    test_cli, test_sil and test_transport before."""
    argv = plant_argv(tmp_path, "--join-timeout", "0.2")
    argv[argv.index("--port-base") + 1] = "65532"
    res = run(argv)
    assert res.returncode == 2, res.stderr
    assert res.stderr == "plant: --port-base must leave room for 5 ports in 1024..65535\n"


def test_plant_ttl_above_zero_needs_multi_host(tmp_path):
    res = run(plant_argv(tmp_path, "--url", "udpm://239.255.76.67:7667?ttl=1"))
    assert res.returncode == 2
    assert "plant: --url ttl=1 would send multicast off this host (add --multi-host" in res.stderr


REPEATED_TTL = "udpm://239.255.76.67:7667?ttl=0&ttl=1"  # liblcm takes the last one: never looked at first only


def test_repeated_ttl_is_refused_by_every_program(tmp_path):
    expect = "bad ttl (expected ttl=N once, N in 0..255)"
    res = run(agent_argv(url=REPEATED_TTL))
    assert res.returncode == 2 and f"agent 1: --url {expect}" in res.stderr, res.stderr
    res = run(plant_argv(tmp_path, "--url", REPEATED_TTL))
    assert res.returncode == 2 and f"plant: --url {REPEATED_TTL}: {expect}" in res.stderr, res.stderr
    res = run([str(BIN / "dat-sil"), str(SMALL), "--out", str(tmp_path / "o"), "--url", REPEATED_TTL,
               "--multi-host"])
    assert res.returncode == 2 and f"dat-sil: --url {expect}" in res.stderr, res.stderr
    assert not (tmp_path / "o").exists()


def test_sil_logger_given_by_name_says_a_path_is_needed(tmp_path, monkeypatch):
    """--logger lcm-logger (a name; PATH is not searched) was 'missing executable: lcm-logger',
    although lcm-logger is on PATH: now the message says to give its path. Nothing starts."""
    monkeypatch.chdir(tmp_path)
    res = run([str(BIN / "dat-sil"), str(SMALL), "--out", str(tmp_path / "o"), "--logger", "lcm-logger"])
    assert res.returncode == 2
    assert res.stderr == ("dat-sil: --logger lcm-logger: no such executable file here; give its path, "
                          "e.g. --logger /usr/bin/lcm-logger (PATH is not searched)\n")
    res = run([str(BIN / "dat-sil"), str(SMALL), "--out", str(tmp_path / "o"), "--logger", "./nope"])
    assert res.returncode == 2 and res.stderr == "dat-sil: missing executable: ./nope\n"
    res = run([str(BIN / "dat-sil"), str(SMALL), "--out", str(tmp_path / "o"), "--logger", ""])
    assert res.returncode == 2
    assert res.stderr == "dat-sil: --logger: empty; give the logger's path, e.g. --logger /usr/bin/lcm-logger\n"
    assert not (tmp_path / "o").exists()


def test_logger_bad_flush_interval_is_a_usage_error(tmp_path):
    res = run([str(BIN / "dat-logger"), "--flush-interval=1x", "--lcm-url=udpm://239.255.76.67:7667?ttl=0",
               str(tmp_path / "log.lcm")])
    assert res.returncode == 2
    assert res.stderr == "dat-logger: --flush-interval '1x': expected a number in 0..1e+06\n"
    assert not (tmp_path / "log.lcm").exists()


LOGGER_URL = "--lcm-url=udpm://239.255.76.67:7667?ttl=0"


@pytest.mark.parametrize("args, rc, message", [
    # the regex was compiled after FILE was created: exit 1 and a 0-byte FILE left behind
    ([LOGGER_URL, "--channel=("], 2, "dat-logger: cannot subscribe to '(' (not a regular expression: "),
    (["--lcm-url=memq://", "--channel=("], 2, "dat-logger: cannot subscribe to '(' (not a regular expression: "),
    # a malformed udpm URL was exit 2, but after FILE was created
    (["--lcm-url=udpm://239.255.76.67:99999?ttl=0"], 2, "dat-logger: bad URL udpm://239.255.76.67:99999?ttl=0\n"),
    (["--lcm-url=udpm://239.255.76.67:+7667?ttl=0"], 2, "dat-logger: bad URL udpm://239.255.76.67:+7667?ttl=0\n"),
    # a bus liblcm cannot create is not a usage error (exit 1), but it left FILE too
    (["--lcm-url=bogus://x"], 1, "dat-logger: cannot create LCM on bogus://x?recv_buf_size=4194304\n"),
    (["--bogus", LOGGER_URL], 2, "dat-logger: unknown argument '--bogus'\n"),
    (["--flush-interval=-1", LOGGER_URL], 2, "dat-logger: --flush-interval '-1': expected a number in 0..1e+06\n"),
    (["--quiet"], 2, "usage: dat-logger "),
    # port 0 (a port the kernel picks, no sender's), 65536 (htons makes it 0) and
    # trailing junk after the port were not refused
    (["--lcm-url=udpm://239.255.76.67:0?ttl=0"], 2, "dat-logger: bad URL udpm://239.255.76.67:0?ttl=0\n"),
    (["--lcm-url=udpm://239.255.76.67:65536?ttl=0"], 2, "dat-logger: bad URL udpm://239.255.76.67:65536?ttl=0\n"),
    (["--lcm-url=udpm://239.255.76.67:7667x?ttl=0"], 2, "dat-logger: bad URL udpm://239.255.76.67:7667x?ttl=0\n"),
    # a second FILE: an unknown argument, not the FILE instead of the first
    ([LOGGER_URL, "first.lcm"], 2, "dat-logger: unknown argument '"),
    # recv_buf_size was atoi's: "abc" or "4M" ran with the kernel's default buffer, without a word
    (["--lcm-url=udpm://239.255.76.67:7667?ttl=0&recv_buf_size=abc"], 2,
     "dat-logger: bad URL udpm://239.255.76.67:7667?ttl=0&recv_buf_size=abc: recv_buf_size must be a whole number "
     "of bytes, 1 to 2147483647\n"),
    (["--lcm-url=udpm://239.255.76.67:7667?recv_buf_size=4M&ttl=0"], 2,
     "dat-logger: bad URL udpm://239.255.76.67:7667?recv_buf_size=4M&ttl=0: recv_buf_size must be"),
    (["--lcm-url=udpm://239.255.76.67:7667?ttl=0&recv_buf_size=0"], 2, "recv_buf_size must be a whole number"),
    (["--lcm-url=udpm://239.255.76.67:7667?ttl=0&recv_buf_size=2147483648"], 2, "recv_buf_size must be a whole"),
], ids=["regex", "regex-memq", "udpm-port", "udpm-port-plus", "no-provider", "unknown", "flush-interval", "no-url",
        "udpm-port-0", "udpm-port-65536", "udpm-port-junk", "two-files", "rcvbuf-text", "rcvbuf-suffix", "rcvbuf-0",
        "rcvbuf-2g"])
def test_logger_argument_errors_create_no_file(tmp_path, args, rc, message):
    """dat-logger refuses a bad argument before FILE is created (and opens no socket for it);
    a bus that cannot be opened is exit 1, also with no FILE."""
    log = tmp_path / "lg.lcm"
    res = run([str(BIN / "dat-logger"), *args, str(log)])
    assert res.returncode == rc, res.stderr
    assert message in res.stderr, res.stderr
    assert not log.exists()
    assert list(tmp_path.iterdir()) == []


def test_logger_without_file_is_the_usage(tmp_path):
    """dat-logger without FILE is the usage (exit 2), before any bus is opened."""
    res = run([str(BIN / "dat-logger"), "--quiet", LOGGER_URL])
    assert res.returncode == 2 and res.stderr.startswith("usage: dat-logger "), res.stderr


def test_logger_short_options_are_lcm_loggers(tmp_path):
    """-q and -f are lcm-logger's short --quiet and --force: an existing FILE is
    overwritten, and the end says nothing on stderr."""
    log = tmp_path / "lg.lcm"
    log.write_bytes(b"old")
    url = f"--lcm-url=udpm://239.255.76.67:{free_port_base(1)}?ttl=0"
    p = subprocess.Popen([str(BIN / "dat-logger"), "-q", "-f", url, str(log)],
                         stderr=subprocess.PIPE, text=True, env=ENV, stdin=subprocess.DEVNULL)
    for _ in range(200):  # FILE is truncated once the bus is open
        if log.stat().st_size == 0 or p.poll() is not None:
            break
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    err = p.communicate(timeout=10)[1]
    assert p.returncode == 0 and err == "", err
    assert log.read_bytes() == b""

def test_logger_existing_file_is_kept_and_a_long_channel_regex_is_not_cut(tmp_path):
    """An existing FILE without --force is exit 2 and left as it was. A --channel of
    over 597 characters was cut in a 600-byte buffer before '$' (another regex: here
    one without its ')', refused); it is compiled whole."""
    import signal
    log = tmp_path / "lg.lcm"
    log.write_bytes(b"keep")
    res = run([str(BIN / "dat-logger"), LOGGER_URL, str(log)])
    assert res.returncode == 2 and res.stderr == f"dat-logger: {log} exists (use --force)\n", res.stderr
    assert log.read_bytes() == b"keep"
    log2 = tmp_path / "lg2.lcm"
    p = subprocess.Popen([str(BIN / "dat-logger"), "--quiet", LOGGER_URL, "--channel=(" + "A" * 600 + ")", str(log2)],
                         stderr=subprocess.PIPE, text=True, env=ENV, stdin=subprocess.DEVNULL)
    for _ in range(100):  # the file is created once the bus is open
        if log2.exists() or p.poll() is not None:
            break
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    err = p.communicate(timeout=10)[1]
    assert p.returncode == 0 and err == "", err
    assert log2.exists() and log2.stat().st_size == 0


def test_scenario_tool_help_bom_and_directory(tmp_path):
    """dat-scenario --help is exit 0; a file that starts with a UTF-8 byte order
    mark (some editors write one) reads as without it; a directory is named as
    one, not as a bare 'read error'."""
    res = run([str(BIN / "dat-scenario"), "--help"])
    assert res.returncode == 0 and res.stdout.startswith("usage: dat-scenario")
    bom = tmp_path / "bom.scn"
    bom.write_bytes(b"\xef\xbb\xbf" + SMALL.read_bytes())
    res = run([str(BIN / "dat-scenario"), "--json", str(bom)])
    assert res.returncode == 0, res.stderr
    plain = run([str(BIN / "dat-scenario"), "--json", str(SMALL)])
    assert res.stdout.replace(str(bom), "F") == plain.stdout.replace(str(SMALL), "F")
    res = run([str(BIN / "dat-scenario"), "--check", str(tmp_path)])
    assert res.returncode == 2 and res.stderr == f"{tmp_path}: read error: Is a directory\n"


def test_scenario_json_that_cannot_be_written_is_an_error():
    """dat-scenario --json into /dev/full (a full disk) or a closed stdout lost the JSON and
    still exited 0 (dat-gains then read nothing); now one line naming stdout, exit 1.
    --check writes nothing, so a closed stdout does not matter to it."""
    import os
    with open("/dev/full", "w") as full:
        res = subprocess.run([str(BIN / "dat-scenario"), "--json", "--bounds", str(SMALL)], stdout=full,
                             stderr=subprocess.PIPE, text=True, timeout=60)
    assert res.returncode == 1 and res.stderr == "dat-scenario: cannot write stdout: No space left on device\n"
    res = subprocess.run([str(BIN / "dat-scenario"), "--json", str(SMALL)], stderr=subprocess.PIPE, text=True,
                         timeout=60, preexec_fn=lambda: os.close(1))
    assert res.returncode == 1 and res.stderr == "dat-scenario: cannot write stdout: Bad file descriptor\n"
    res = subprocess.run([str(BIN / "dat-scenario"), "--check", str(SMALL)], stderr=subprocess.PIPE, text=True,
                         timeout=60, preexec_fn=lambda: os.close(1))
    assert res.returncode == 0 and res.stderr == ""


def test_default_name_follows_the_name_rule(tmp_path):
    """Without a name key the name is the file's: 'my café,x.scn' gave the name 'my café,x',
    which reached summary.json and the result line (scenario=my café,x ..., split on spaces),
    while name = 'my case' is refused. Other characters than letters, digits and -_. are _."""
    import json
    f = tmp_path / "my café,x.scn"
    f.write_text("".join(line for line in SMALL.read_text().splitlines(True) if not line.startswith("name")))
    res = run([str(BIN / "dat-scenario"), "--json", str(f)])
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["name"] == "my_caf___x"   # é is two bytes in UTF-8, then the comma
    dot = tmp_path / ".scn"   # no name at all: 'scenario' (the empty name sent make's outputs into build/batch/)
    dot.write_text(f.read_text())
    res = run([str(BIN / "dat-scenario"), "--json", str(dot)])
    assert res.returncode == 0 and json.loads(res.stdout)["name"] == "scenario", res.stderr


@pytest.mark.skipif(not (BIN.parent / "host-fixed" / "dat-agent").exists(), reason="no fixed build")
def test_bin_dir_of_another_build_checks_in_its_arithmetic(tmp_path):
    """The double build's dat-sil with the fixed build's agents (--bin-dir): alpha = 1e-5 is
    fine in double and rounds to 0 in fixed point. It passed the launcher's check, started the
    plant and the agents, each of which refused it, and failed with exit 1 and a log. Now the
    other build's dat-scenario --check is run first: its message, exit 2, nothing started."""
    fixed = BIN.parent / "host-fixed"
    scn = tmp_path / "a5.scn"
    scn.write_text("".join(("alpha = 1e-5\n" if line.startswith("alpha") else line)
                           for line in SMALL.read_text().splitlines(True)))
    line = 1 + [ln.startswith("alpha") for ln in SMALL.read_text().splitlines()].index(True)
    out = tmp_path / "o"
    res = run([str(BIN / "dat-sil"), str(scn), "--out", str(out), "--bin-dir", str(fixed)])
    assert res.returncode == 2, res.stderr
    assert res.stderr == (f"{scn}:{line}: agent 0 (i = 1): invalid configuration: alpha = 1e-05 rounds to 0 in "
                          f"the fixed build\ndat-sil: the programs of --bin-dir {fixed} (another build) refuse the "
                          "scenario (their dat-scenario --check, above); nothing started\n")
    assert not out.exists()


@pytest.mark.skipif(not (BIN.parent / "host-fixed" / "dat-agent").exists(), reason="no fixed build")
def test_bin_dir_of_another_build_needs_its_check_and_replaces_this_builds(tmp_path):
    """A --bin-dir without dat-scenario (wrappers, or a partial copy of another build): this
    build's check, and a note that says so. And this build's own check gives way to the other
    build's: the fixed dat-sil with the double agents runs alpha = 1e-5, which the double build
    holds (it refused it in fixed point)."""
    import os
    import shutil
    fixed = BIN.parent / "host-fixed"
    scn = tmp_path / "a5.scn"
    scn.write_text("".join(("alpha = 1e-5\n" if line.startswith("alpha") else
                            "duration = 0.05\n" if line.startswith("duration") else line)
                           for line in SMALL.read_text().splitlines(True)))
    partial = tmp_path / "partial"
    partial.mkdir()
    for prog in ("dat-agent", "dat-plant", "dat-logger"):
        shutil.copy2(fixed / prog, partial / prog)
    res = run([str(fixed / "dat-sil"), str(scn), "--out", str(tmp_path / "o1"), "--bin-dir", str(partial)])
    assert res.returncode == 2 and res.stderr == (
        f"dat-sil: note: --bin-dir {partial} has no dat-scenario (No such file or directory): the scenario is "
        f"checked in this build's arithmetic\ndat-sil: {scn}:6: agent 0 (i = 1): invalid configuration: alpha = "
        "1e-05 rounds to 0 in the fixed build; nothing started\n"), res.stderr
    assert not (tmp_path / "o1").exists()
    res = subprocess.run([str(fixed / "dat-sil"), str(scn), "--out", str(tmp_path / "o2"), "--bin-dir", str(BIN),
                          "--progress", "0"], capture_output=True, text=True, timeout=120, env=ENV,
                         stdin=subprocess.DEVNULL)
    assert res.returncode == 0, res.stderr
    assert os.path.exists(tmp_path / "o2" / "summary.json")


def test_a_signal_during_the_checks_is_named_and_starts_nothing(tmp_path):
    """The signal handlers came after the scenario's checks: a SIGTERM or SIGHUP while a large
    scenario's inputs were checked (n = 1000 over 200 s: seconds) killed dat-sil with 143 or
    129 and no word. Now: 'Terminated before the run started: nothing started', exit 130."""
    import signal
    import time
    scn = tmp_path / "big.scn"
    scn.write_text("algorithm = 1\nn = 1000\np = 2\nalpha = 20\nbeta = 400\ngamma = 5\nduration = 200\n"
                   "ar = 0.1*(sin(5*t) + mod(t,2))*i, 0.1*(cos(5*t) + mod(t,2))*i\n")
    for sig, name in ((signal.SIGTERM, "Terminated"), (signal.SIGHUP, "Hangup")):
        p = subprocess.Popen([str(BIN / "dat-sil"), str(scn), "--out", str(tmp_path / "o")], env=ENV,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
        time.sleep(0.2)
        p.send_signal(sig)
        err = p.communicate(timeout=120)[1]
        assert p.returncode == 130 and err.endswith(f"dat-sil: {name} before the run started: nothing started\n"), err
        assert not (tmp_path / "o").exists()


BAD = sorted((SCN / "bad").glob("*.scn"))


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_scenario_check_of_bad_scenario_is_one_clean_line(path):
    """dat-scenario --check (and --json) refuse every bad scenario with exit 2 and
    exactly its expected "file:line: message", as dat-sil and dat-batch do; the
    message is one line of printable ASCII (bytes of the file as \\xNN)."""
    expect = path.read_bytes().splitlines()[0].decode("ascii")[len("# expect: "):]
    for mode in ("--check", "--json"):
        res = subprocess.run([str(BIN / "dat-scenario"), mode, str(path)], capture_output=True, timeout=10,
                             stdin=subprocess.DEVNULL)
        assert res.returncode == 2 and res.stdout == b"", (mode, res.stderr)
        assert res.stderr == f"{path}:{expect}\n".encode(), (mode, res.stderr)
        assert all(0x20 <= c < 0x7f for c in res.stderr[:-1]), res.stderr


def test_scenario_inputs_checked_at_every_step_but_large_finite_ones_pass(tmp_path):
    """The input check looks at every step up to t = duration (not just t = 0), and
    a^r, r, v^r that are large but finite at every step pass."""
    lines = [ln for ln in SMALL.read_text().splitlines() if not ln.startswith(("ar ", "duration "))]

    def check(ar):
        f = tmp_path / "s.scn"
        f.write_text("\n".join(lines + ["duration = 2", f"ar = {ar}"]) + "\n")
        return run([str(BIN / "dat-scenario"), "--check", str(f)])
    assert check("0, 1e300").returncode == 0
    assert check("1/(t-1.5), 0").returncode == 2
    # the last step (t = duration = 2 s) counts: the final TRUTH's state is of it
    res = check("0, 1/(2-t)")
    assert res.returncode == 2 and res.stderr.endswith(
        ": ar: component 1 is not finite at t = 2 s (step 2000) for agent 0 (i = 1)\n"), res.stderr
    assert check("0, 1/(2.001-t)").returncode == 0
    # at the first step where one is not finite: the first agent, then its first component
    res = check("1/(t-1)^(i-1), 1/(t-1)^(3-i)")
    assert res.returncode == 2 and res.stderr.endswith(
        ": ar: component 1 is not finite at t = 1 s (step 1000) for agent 0 (i = 1)\n"), res.stderr


def test_batch_no_log_with_log_control_is_a_usage_error(tmp_path):
    res = run([str(BIN / "dat-batch"), str(SMALL), "--out", str(tmp_path / "o"), "--no-log", "--log-control"])
    assert res.returncode == 2
    assert "dat-batch: --log-control logs the control messages into the log, which --no-log does not write" in res.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("opt", ["--kill-agent", "--restart-agent"])
def test_fault_agent_out_of_range_is_a_usage_error(tmp_path, opt):
    # 4294967296 used to wrap to agent 0 through (int)
    res = run([str(BIN / "dat-sil"), str(SMALL), "--out", str(tmp_path / "o"), opt, "4294967296@5"])
    assert res.returncode == 2 and res.stderr == f"dat-sil: {opt} '4294967296@5': expected AGENT@STEP\n", res.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("length,ok", [(4096, True), (4097, False)])
def test_scenario_line_length_limit_is_exact(tmp_path, length, ok):
    """A line of 4096 characters (here a comment) is read; one of 4097 is refused, naming the line."""
    text = SMALL.read_text()
    scn = tmp_path / "long-line.scn"
    scn.write_text("#" + "x" * (length - 1) + "\n" + text)
    res = run([str(BIN / "dat-scenario"), "--check", str(scn)])
    if ok:
        assert res.returncode == 0, res.stderr
    else:
        assert res.returncode == 2
        assert res.stderr == f"{scn}:1: line longer than 4096 characters\n"


def test_a_long_cr_only_file_is_named_as_cr_only(tmp_path):
    """A CR-only file longer than one line's limit is still named for its line
    endings (it was 'line longer than 4096 characters')."""
    scn = tmp_path / "cr-long.scn"
    for tail in (b"", b"\n"):  # also with one LF at the very end
        scn.write_bytes((SMALL.read_text() + ("#" + "x" * 200 + "\n") * 25).replace("\n", "\r").encode() + tail)
        res = run([str(BIN / "dat-scenario"), "--check", str(scn)])
        assert res.returncode == 2
        assert res.stderr == f"{scn}:1: line endings are CR only; use LF or CRLF\n", tail


def test_a_crlf_file_with_a_long_first_line_is_a_long_line(tmp_path):
    """CRLF line endings are fine: a first line longer than 4096 characters in a
    CRLF file is named as too long, not as CR-only (its CR ends the line)."""
    scn = tmp_path / "crlf-long.scn"
    scn.write_bytes((("#" + "x" * 5000 + "\n") + SMALL.read_text()).replace("\n", "\r\n").encode())
    res = run([str(BIN / "dat-scenario"), "--check", str(scn)])
    assert res.returncode == 2
    assert res.stderr == f"{scn}:1: line longer than 4096 characters\n"


@pytest.mark.parametrize("prog", ["dat-sil", "dat-batch"])
def test_an_empty_out_is_named(prog, tmp_path):
    """--out "" said "cannot create : File name too long"."""
    res = subprocess.run([str(BIN / prog), str(SMALL), "--out", ""], capture_output=True, text=True, timeout=60,
                         env=ENV, cwd=tmp_path)
    assert res.returncode == 2
    assert f"{prog}: --out is empty: give the run's directory; nothing started" in res.stderr, res.stderr
    assert list(tmp_path.iterdir()) == []


def test_scenario_bounds_t_is_the_first_time_a_maximum_is_reached(tmp_path):
    """dat-scenario --json --bounds: bounds_t is the first time (s) each maximum
    is reached.  With constant a_i^r = (i, 0) (agents 1..3), ||a^r|| = 3 and
    max ||a_i^r - a_j^r|| = 2 hold from t = 0 to the end: bounds_t says 0 for
    both, not the last step (1 s).  Kills the mutant keep_max 'v > *bar' ->
    'v >= *bar' (every tie moved the time to the last one)."""
    import json
    scn = scenario_with(tmp_path, "const-ar", ar="i, 0", r0="0, 0", vr0="0, 0")
    res = run([str(BIN / "dat-scenario"), "--json", "--bounds", str(scn)])
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    assert d["bounds"]["ar_bar"] == 3 and d["bounds"]["ard_bar"] == 2
    assert d["bounds_t"]["ar_bar"] == 0 and d["bounds_t"]["ard_bar"] == 0
    # r and v^r grow (v^r = a^r t): reached at the end
    assert d["bounds_t"]["vr_bar"] == 1 and d["bounds_t"]["r_bar"] == 1
    assert d["bounds_half"]["ar_bar"] == 3


@pytest.mark.parametrize("extra", [["--truth-every", "5"], ["--no-log"], ["--log-control"]])
def test_batch_core_bench_refuses_each_run_option(extra):
    """dat-batch --core-bench writes no run: --truth-every, --no-log and
    --log-control are refused each alone (exit 2, nothing printed on stdout),
    not silently ignored.  Kills the mutant that drops 'truth_every > 0' from
    that check (--core-bench --truth-every 5 ran the bench, exit 0), which
    survived the suite before."""
    res = run([str(BIN / "dat-batch"), str(SMALL), "--core-bench", "--bench-steps", "5", "--repeat", "1", *extra])
    assert res.returncode == 2 and res.stdout == "", (res.returncode, res.stdout)
    assert res.stderr == ("dat-batch: --core-bench writes no run: --out, --no-log, --log-control and --truth-every "
                          "are not for it\n"), res.stderr


@pytest.mark.parametrize("opt, top", [("--bench-steps", "100000"), ("--repeat", "10000")])
def test_batch_core_bench_sizes_are_bounded(opt, top):
    """--bench-steps 1..100000 and --repeat 1..10000 (the recording and the
    samples are allocated up front): one past the top is exit 2 with the range.
    Kills the mutant that raises --bench-steps' top to 1000000, which survived
    the suite before."""
    res = run([str(BIN / "dat-batch"), str(SMALL), "--core-bench", opt, str(int(top) + 1)])
    assert res.returncode == 2 and res.stdout == "", (res.returncode, res.stdout)
    assert res.stderr == f"dat-batch: {opt} '{int(top) + 1}': expected an integer in 1..{top}\n", res.stderr


def test_scenario_takes_one_file(tmp_path):
    """Two files are a usage error, exit 2, nothing on stdout, either order.
    Kills the mutant that drops '|| path' from the argument loop (--check A B
    checked only B, the later path replacing the earlier: a bad A passed),
    which survived the suite before."""
    bad = tmp_path / "bad.scn"
    bad.write_text("name = bad\nn = 0\n")
    for mode in ("--check", "--json"):
        for files in ((bad, SMALL), (SMALL, bad), (SMALL, SMALL)):
            res = run([str(BIN / "dat-scenario"), mode, *map(str, files)])
            assert (res.returncode, res.stdout) == (2, ""), (mode, files, res.returncode, res.stdout)
            assert res.stderr == "usage: dat-scenario --check|--json [--bounds] FILE\n", res.stderr


def test_scenario_json_core_is_the_core_s_values_in_the_float_build():
    """--json's "core" holds what agent 0's core stores in this build's
    arithmetic: in the float build dt = 0.001 is 0.001f = 0.0010000000474974513,
    not the scenario's 0.001 (which "dt" at the top level keeps).  Kills the
    mutant that prints scn.dt as core.dt (equivalent in the double build),
    which survived the suite before."""
    import json
    import os
    from pathlib import Path
    from sil_helpers import REPO
    float_bin = Path(os.environ.get("DAT_BIN_FLOAT", REPO / "build" / "host-float"))
    if not (float_bin / "dat-scenario").exists():
        pytest.skip("no float build (make ARITH=float build)")
    res = run([str(float_bin / "dat-scenario"), "--json", str(SMALL)])
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    assert d["dt"] == 0.001
    assert d["core"]["arith"] == "float"
    assert d["core"]["dt"] == 0.0010000000474974513  # float(0.001)
    assert (d["core"]["alpha"], d["core"]["beta"], d["core"]["gamma"]) == (20, 400, 5)


def test_scenario_check_and_json_together_are_a_usage_error():
    """dat-scenario takes one of --check and --json: both together are exit 2
    (usage), nothing on stdout.  Kills the mutant 'check == json' ->
    '(!check && !json)' (both accepted, the JSON printed), which survived the
    suite before."""
    res = run([str(BIN / "dat-scenario"), "--check", "--json", str(SMALL)])
    assert (res.returncode, res.stdout) == (2, ""), (res.returncode, res.stdout)
    assert res.stderr == "usage: dat-scenario --check|--json [--bounds] FILE\n", res.stderr


def test_batch_takes_one_scenario(tmp_path):
    """Two scenarios are a usage error: exit 2, nothing started (no DIR).  Kills
    the mutant 'optind + 1 != argc' -> 'optind + 1 > argc' (dat-batch A B --out
    DIR ran A and ignored B), which survived the suite before."""
    for argv in ([str(SMALL), str(SMALL), "--out", str(tmp_path / "o")],
                 [str(SMALL), "--core-bench", str(SMALL)]):
        res = run([str(BIN / "dat-batch"), *argv])
        assert (res.returncode, res.stdout) == (2, ""), (argv, res.returncode, res.stdout)
        assert res.stderr.startswith("usage: dat-batch SCENARIO --out DIR"), res.stderr
    assert not (tmp_path / "o").exists()
