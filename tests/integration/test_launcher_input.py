"""dat-sil and dat-batch given input they cannot use: refused before anything
starts (exit 2, a message naming what), no output directory, no process left."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time

import pytest

from sil_helpers import BIN, ENV, SMALL, scenario_with


def run(argv, **kw):
    return subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=120, env=ENV, **kw)


def test_a_scenario_from_a_pipe_is_refused_before_anything_starts(tmp_path):
    """dat-sil read a piped scenario (a <(...), /dev/stdin), started the logger and the
    agents, and then the plant, which reads the file again, found it empty: the run
    failed ('the plant exited with code 2') and left log.lcm and a summary."""
    out = tmp_path / "o"
    res = run(["bash", "-c", f'exec "$0" /dev/stdin --out "$1" < <(cat "$2")', BIN / "dat-sil", out, SMALL])
    assert res.returncode == 2, res.stderr
    assert ("dat-sil: /dev/stdin: not a regular file (a pipe); the plant reads the scenario again, so give a file; "
            "nothing started") in res.stderr, res.stderr
    assert not out.exists()
    res = run([BIN / "dat-sil", tmp_path, "--out", out])
    assert res.returncode == 2, res.stderr
    assert f"dat-sil: {tmp_path}: a directory, not a scenario file; nothing started" in res.stderr, res.stderr
    assert not out.exists()


def test_a_check_that_times_out_is_killed_with_its_children(tmp_path):
    """A --bin-dir dat-agent whose --check-only does not answer (a wrapper script that
    runs a program instead of exec'ing it): dat-sil killed only the script, and the
    program it ran stayed, an orphan holding dat-sil's stderr open (so a caller
    reading it, like this test, waited for that program's end)."""
    from sil_helpers import bin_dir_with

    marker = f"{time.time() % 1000:.6f}"
    real = BIN / "dat-agent"
    script = (f'#!/bin/sh\ncase "$*" in *--check-only*) sleep 1{marker}; exit 0;; esac\n'
              f'exec {real} "$@"\n')
    bindir = bin_dir_with(tmp_path, "dat-agent", script)
    out = tmp_path / "o"
    t0 = time.monotonic()
    res = run([BIN / "dat-sil", SMALL, "--out", out, "--bin-dir", bindir])
    assert res.returncode == 2, res.stderr
    assert "--check-only did not answer within 10 s; nothing started" in res.stderr, res.stderr
    assert time.monotonic() - t0 < 30
    assert not out.exists()
    left = subprocess.run(["pgrep", "-f", f"sleep 1{marker}"], capture_output=True, text=True).stdout.split()
    for pid in left:
        os.kill(int(pid), signal.SIGKILL)
    assert left == [], "the check's child was left running"


def test_too_few_file_descriptors_are_named_before_anything_starts(tmp_path):
    """Under `ulimit -n 20`, a run of n = 10 waited 5 s and then said that the logger
    did not start logging (dat-sil's own open of the log had failed with EMFILE),
    exit 1, leaving a half-made output directory; lower limits left an empty one."""
    out = tmp_path / "o"
    scn = scenario_with(tmp_path, "n10", n="10")
    for limit in (12, 16, 20, 26):
        t0 = time.monotonic()
        res = run(["bash", "-c", f'ulimit -n {limit} && exec "$0" "$1" --out "$2"', BIN / "dat-sil", scn, out])
        assert res.returncode == 2, (limit, res.stderr)
        assert (f"dat-sil: ulimit -n is {limit}, and a run of n = 10 needs about 27 file descriptors in dat-sil "
                "(the 12 inbox sockets, the run bus, the logs); raise it (ulimit -n 27 or more); nothing started"
                in res.stderr), (limit, res.stderr)
        assert time.monotonic() - t0 < 5
        assert not out.exists(), limit
    res = run(["bash", "-c", 'ulimit -n 27 && exec "$0" "$1" --out "$2"', BIN / "dat-sil", scn, out])
    assert res.returncode == 0, res.stderr
    assert "raised ulimit" not in res.stderr, res.stderr
    # a soft limit below the need, under a hard one that allows it: raised, and the run works
    res = run(["bash", "-c", 'ulimit -Sn 20 && ulimit -Hn 100 && exec "$0" "$1" --out "$2"', BIN / "dat-sil", scn, out])
    assert res.returncode == 0, res.stderr
    assert "dat-sil: note: raised ulimit -n from 20 to 27 (the run needs about that many file descriptors)" \
        in res.stderr, res.stderr


def test_a_refused_out_leaves_no_directory_it_made(tmp_path):
    """--out with a last part longer than the file system allows: refused (exit 2),
    but its parents, made first, were left behind (dat-sil and dat-batch)."""
    for prog in ("dat-sil", "dat-batch"):
        top = tmp_path / prog
        res = run([BIN / prog, SMALL, "--out", top / "a" / "b" / ("x" * 300)])
        assert res.returncode == 2, res.stderr
        assert "File name too long; nothing started" in res.stderr, res.stderr
        assert not top.exists(), list(top.rglob("*"))


@pytest.mark.parametrize("prog,args,message", [
    ("dat-sil", ["--out", "{o}", "--kill-agent", "1@5", "--kill-agent", "2@5"],
     "dat-sil: --kill-agent given twice; give it once"),
    ("dat-sil", ["--out", "{o}", "--restart-agent", "1@5", "--restart-agent", "2@5"],
     "dat-sil: --restart-agent given twice; give it once"),
    ("dat-sil", ["--out", "{o}", "--faults", "drop=0.1", "--faults", "dup=0.1"],
     "dat-sil: --faults given twice; give it once"),
    ("dat-sil", ["--out", "{o}", "--faults", "drop=0.1,drop=0.2"], "dat-sil: --faults: fault 'drop' given twice"),
    ("dat-sil", ["--out", "{o}", "--faults", ""], "dat-sil: --faults: fault spec '': empty"),
    ("dat-sil", ["--out", "{o}", "--faults", "drop=0.1,"], "dat-sil: --faults: fault spec 'drop=0.1,': an empty entry"),
    ("dat-sil", ["--out", "{o}", "--faults", "drop=0.1,,seed=2"], "an empty entry"),
    ("dat-sil", ["--out", "{o}", "--logger", "{tmp}"], "dat-sil: --logger {tmp} is not a program (a directory); "
                                                       "nothing started"),
    ("dat-sil", ["--out", "{o}", "--retransmit-ms", "0.001"], "dat-sil: --retransmit-ms '0.001': expected a number "
                                                               "in 1..1e+06 (ms)"),
    # decimal numbers only, as in the scenario files (strtod read 0x10 as 16)
    ("dat-sil", ["--out", "{o}", "--progress", "0x10"], "dat-sil: --progress '0x10': expected a number in 0..1e+06"),
    ("dat-batch", ["--out", "{o}", "--progress", " 5"], "dat-batch: --progress ' 5': expected a number in 0..1e+06"),
    ("dat-sil", ["--out", "{o}", "--port-base", "+30000"], "dat-sil: --port-base '+30000': expected an integer in "
                                                           "1024..65535"),
    ("dat-sil", ["--out", "{o}", "--faults", "drop=0x0.1"], "dat-sil: --faults: fault drop='0x0.1': expected a "
                                                            "probability in [0, 1)"),
    ("dat-sil", ["--out", "{o}", "--faults", "delay=inf:5"], "dat-sil: --faults: fault delay 'inf:5': expected P:STEPS"),
    # the same rule for the rest of dat-sil's numbers (strtol took a '+' and leading blanks)
    ("dat-sil", ["--out", "{o}", "--faults", "delay=0.1:+3"], "dat-sil: --faults: fault delay '0.1:+3': expected "
                                                              "P:STEPS"),
    ("dat-sil", ["--out", "{o}", "--faults", "delay=0.1: 3"], "dat-sil: --faults: fault delay '0.1: 3': expected "
                                                              "P:STEPS"),
    ("dat-sil", ["--out", "{o}", "--faults", "drop=+0.1"], "dat-sil: --faults: fault drop='+0.1': expected a "
                                                           "probability in [0, 1)"),
    ("dat-sil", ["--out", "{o}", "--kill-agent", "+1@5"], "dat-sil: --kill-agent '+1@5': expected AGENT@STEP"),
    ("dat-sil", ["--out", "{o}", "--restart-agent", "1@ 5"], "dat-sil: --restart-agent '1@ 5': expected AGENT@STEP"),
    ("dat-sil", ["--out", "{o}", "--realtime", "--rt-priority", "+5"], "dat-sil: --rt-priority needs --realtime and "
                                                                       "a priority in 0..99"),
    ("dat-sil", ["--out", "{o}", "--url", "udpm://239.255.76.67:+7667"], "dat-sil: --url "
                                                                         "'udpm://239.255.76.67:+7667': bad port"),
    ("dat-sil", ["--out", "{o}", "--url", "udpm://239.255.76.67:7667?ttl=+0"], "dat-sil: --url bad ttl"),
])
def test_options_given_twice_empty_or_unusable_are_refused(tmp_path, prog, args, message):
    """The later of two --kill-agent (--restart-agent, --faults) silently won, an empty --faults entry
    or a repeated fault key meant nothing or the last, a directory as --logger passed
    the check and failed the run after its start (exit 1), and --retransmit-ms 0.001
    made the agents' wait 0 ms: a busy poll that failed the run, blaming the agents."""
    subst = {"o": str(tmp_path / "o"), "tmp": str(tmp_path)}
    res = run([BIN / prog, SMALL, *[a.format(**subst) for a in args]])
    assert res.returncode == 2, res.stderr
    assert message.format(**subst) in res.stderr, res.stderr
    assert not (tmp_path / "o").exists() and not (tmp_path / "o2").exists()


def test_a_logger_that_fails_at_once_leaves_no_directory_made_for_the_run(tmp_path):
    """A logger that exits before it logs anything: the run is discarded with every
    directory dat-sil made for --out, its parents too (the first version of the
    undo removed the output directory only: its own record of it failed first)."""
    top = tmp_path / "new"
    res = run([BIN / "dat-sil", SMALL, "--out", top / "a" / "b", "--logger", "/bin/false"])
    assert res.returncode == 1, res.stderr
    assert "the logger (/bin/false) exited with code 1 before it logged anything" in res.stderr, res.stderr
    assert not top.exists(), list(top.rglob("*"))


def test_a_logger_that_fails_after_creating_its_empty_log_leaves_no_directory(tmp_path):
    """A logger that creates its (empty) log file and then exits 1, before it logged
    anything: dat-sil removes that part log, and so the directories it made for
    --out. Kills the mutant of discard_unstarted that keeps the part log (its
    unlink dropped: the new --out was left holding an empty .log-bus.lcm), which
    survived the suite before (/bin/false creates no file)."""
    logger = tmp_path / "logger"
    logger.write_text('#!/bin/sh\nfor a; do last=$a; done\n: > "$last"\nexit 1\n')
    logger.chmod(0o755)
    top = tmp_path / "new"
    res = run([BIN / "dat-sil", SMALL, "--out", top / "a", "--logger", logger])
    assert res.returncode == 1, res.stderr
    assert f"the logger ({logger}) exited with code 1 before it logged anything" in res.stderr, res.stderr
    assert not top.exists(), list(top.rglob("*"))


def test_a_control_logger_that_fails_at_once_leaves_no_directory(tmp_path):
    """--log-control with a logger (a --bin-dir wrapper) that runs for the run bus and
    exits 1 at once for the control tap: nothing but the loggers was started, and the
    run is discarded whole, the run bus's partial log (which holds dat-sil's probes)
    and the directories dat-sil made for --out too, as when the first logger fails
    (above). discard_unstarted removed only empty partial logs, so the run bus's was
    left, and with it the new --out."""
    from sil_helpers import bin_dir_with

    bindir = bin_dir_with(tmp_path, "dat-logger", f'#!/bin/sh\ncase "$*" in *:7667\\?*) exec {BIN / "dat-logger"} "$@";; '
                                                  'esac\nexit 1\n')
    top = tmp_path / "new"
    res = run([BIN / "dat-sil", SMALL, "--out", top / "a", "--bin-dir", bindir, "--log-control"])
    assert res.returncode == 1, res.stderr
    m = re.search(r"^dat-sil: the logger \(\S+/dat-logger\) exited with code 1 before it logged anything on "
                  r"udpm://239\.255\.76\.67:(\d+)\?ttl=0$", res.stderr, re.M)
    assert m and m.group(1) != "7667", res.stderr  # the control tap's logger, the run bus's ran
    assert not top.exists(), list(top.rglob("*"))


def test_a_bus_that_cannot_be_created_leaves_no_directory(tmp_path):
    """dat-sil in a network namespace of its own with no interface up (unshare -n):
    liblcm cannot create the run bus (no multicast route; its connect() sends
    nothing). The run fails before anything starts (exit 1, 'cannot create LCM on
    URL; nothing started') and the directories it made for --out are removed (they
    were left, empty)."""
    probe = run(["unshare", "-n", "true"])
    if probe.returncode != 0:
        pytest.skip(f"unshare -n is not permitted here: {probe.stderr.strip()}")
    top = tmp_path / "new"
    res = run(["unshare", "-n", BIN / "dat-sil", SMALL, "--out", top / "a"])
    assert res.returncode == 1, res.stderr
    assert res.stderr.endswith("dat-sil: cannot create LCM on udpm://239.255.76.67:7667?ttl=0; nothing started\n"), \
        res.stderr
    assert not top.exists(), list(top.rglob("*"))


def test_log_control_s_extra_descriptors_are_counted_before_anything_starts(tmp_path):
    """--log-control needs a second bus, a second log and the report pipe: n = 10
    needs about 32 descriptors with it (27 without). Under `ulimit -n 27` such a run
    is refused before anything starts, naming that need; under 32 it runs. Kills the
    mutant 'log_control ? 17 : 12' -> 'log_control ? 12 : 12' (the run started under
    27), which survived the suite before (no descriptor test used --log-control)."""
    out = tmp_path / "o"
    scn = scenario_with(tmp_path, "n10", n="10")
    res = run(["bash", "-c", 'ulimit -n 27 && exec "$0" "$1" --out "$2" --log-control', BIN / "dat-sil", scn, out])
    assert res.returncode == 2, res.stderr
    assert ("dat-sil: ulimit -n is 27, and a run of n = 10 with --log-control needs about 32 file descriptors in "
            "dat-sil (the 12 inbox sockets, the run bus, the logs); raise it (ulimit -n 32 or more); nothing started"
            in res.stderr), res.stderr
    assert not out.exists()
    res = run(["bash", "-c", 'ulimit -n 32 && exec "$0" "$1" --out "$2" --log-control --progress 0', BIN / "dat-sil",
               scn, out])
    assert res.returncode == 0, res.stderr


def test_rt_priority_99_is_within_its_range(tmp_path):
    """--rt-priority takes 0..99, as its message says: 99 passes that check, and the
    command line is refused by the next one (--retransmit-ms 0.5), or, where this
    process may not use SCHED_FIFO, because priority 99 is not permitted, never as
    outside 0..99. Kills the mutant valid_prio 'p <= 99' -> 'p < 99', which survived
    test_launcher_input, test_cli and test_transport -k 'option or priority or refused
    or bad' before."""
    out = tmp_path / "o"
    res = run([BIN / "dat-sil", SMALL, "--out", out, "--realtime", "--rt-priority", "99", "--retransmit-ms", "0.5"])
    assert res.returncode == 2, res.stderr
    assert res.stderr == "dat-sil: --retransmit-ms '0.5': expected a number in 1..1e+06 (ms)\n" or \
        res.stderr.startswith("dat-sil: --rt-priority 99: SCHED_FIFO is not permitted here; nothing started"), res.stderr
    assert not out.exists()


def test_a_signal_during_the_agent_s_check_is_named_and_leaves_no_directory(tmp_path):
    """SIGTERM while dat-sil waits for agent 0's --check-only (a --bin-dir wrapper whose
    check takes 3 s): the check is cut short, dat-sil says it stopped before the run
    started, exits 130 and has made no output directory. Kills the mutants
    check_agent_argv 'if (waited == 2) { return 0;' -> 'return 2;' (exit 2 without a
    word) and the one that drops main's 'if (stopped_before_start()) { /* during those
    checks */ return 130; }' (the directory claimed, then left), which survived
    test_cli and test_sil -k 'signal_during_the_checks or sigterm_at_any_moment' before."""
    from sil_helpers import bin_dir_with

    real = BIN / "dat-agent"
    bindir = bin_dir_with(tmp_path, "dat-agent", f'#!/bin/sh\ncase "$*" in *--check-only*) sleep 3;; esac\n'
                                                 f'exec {real} "$@"\n')
    out = tmp_path / "o"
    proc = subprocess.Popen([str(BIN / "dat-sil"), str(SMALL), "--out", str(out), "--bin-dir", str(bindir)], env=ENV,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
    try:
        time.sleep(1.0)
        proc.send_signal(signal.SIGTERM)
        t0 = time.monotonic()
        err = proc.communicate(timeout=30)[1]
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert err.endswith("dat-sil: Terminated before the run started: nothing started\n"), err
    assert time.monotonic() - t0 < 1.5, "waited for the check's end"
    assert not out.exists()


def test_what_a_bin_dir_check_leaves_behind_is_killed(tmp_path):
    """A --bin-dir (another build's directory) whose dat-scenario is a wrapper that
    starts a program in the background, then execs the real check, which passes: what
    it left in the check's process group is killed once the check is done, so nothing
    holds dat-sil's stderr open and the run completes at once (a caller reading
    stderr, like this test, waited for the leftover's end). Kills the mutant that
    drops run_check's 'kill(-pid, SIGKILL); /* what the check left behind ... */',
    which survived test_cli and test_launcher_input -k 'bin_dir or check' before."""
    from sil_helpers import bin_dir_with

    marker = f"{time.time() % 1000:.6f}"
    script = f'#!/bin/sh\nsleep 2{marker} &\nexec {BIN / "dat-scenario"} "$@"\n'
    bindir = bin_dir_with(tmp_path, "dat-scenario", script)
    out = tmp_path / "o"
    t0 = time.monotonic()
    try:
        res = subprocess.run([str(BIN / "dat-sil"), str(SMALL), "--out", str(out), "--bin-dir", str(bindir),
                              "--progress", "0"], capture_output=True, text=True, timeout=30, env=ENV)
        took = time.monotonic() - t0
    finally:
        left = subprocess.run(["pgrep", "-f", f"sleep 2{marker}"], capture_output=True, text=True).stdout.split()
        for pid in left:
            os.kill(int(pid), signal.SIGKILL)
    assert res.returncode == 0, res.stderr
    assert left == [], "the check's child was left running"
    assert took < 20, f"took {took:.1f} s"


@pytest.mark.parametrize("what", ["dat-scenario exits 1", "dat-logger a directory"])
def test_a_bin_dir_that_cannot_check_or_log_is_named_for_what_it_is(tmp_path, what):
    """A --bin-dir (another build's directory) whose dat-scenario --check exits 1 (not its
    code 2 for a refused scenario) is named with that exit, not as refusing the scenario;
    one whose dat-logger is a directory is named as such, without '--logger' (no
    --logger was given). Both are refused before anything starts. Kill the mutants
    check_with_bin_dir 'WIFEXITED(st) && WEXITSTATUS(st) == 2' -> 'WIFEXITED(st)' and
    main's 'k == 2 && !own_logger' -> 'k == 2', which survived test_cli and
    test_launcher_input -k 'bin_dir or check' / -k 'not_a_program or refused or
    unusable or missing' before."""
    bindir = tmp_path / "bin"
    bindir.mkdir()
    for prog in ("dat-agent", "dat-plant", "dat-logger", "dat-scenario"):
        (bindir / prog).symlink_to(BIN / prog)
    if what == "dat-scenario exits 1":
        (bindir / "dat-scenario").unlink()
        (bindir / "dat-scenario").write_text("#!/bin/sh\nexit 1\n")
        (bindir / "dat-scenario").chmod(0o755)
        want = f"dat-sil: {bindir}/dat-scenario --check exited with code 1; nothing started\n"
    else:
        (bindir / "dat-logger").unlink()
        (bindir / "dat-logger").mkdir()
        want = f"dat-sil: {bindir}/dat-logger is not a program (a directory); nothing started\n"
    out = tmp_path / "o"
    res = run([BIN / "dat-sil", SMALL, "--out", out, "--bin-dir", bindir])
    assert res.returncode == 2, res.stderr
    assert res.stderr == want, res.stderr
    assert not out.exists()
