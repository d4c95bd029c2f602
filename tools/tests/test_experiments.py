"""tools/experiments/discrete_loop.py's command line (README, "Why the step protocol exchanges
filter outputs within the step", runs it as `discrete_loop.py 1 1`)."""
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "tools" / "experiments" / "discrete_loop.py"


def run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=60)


def test_help_prints_the_usage():
    # --help was int('--help'): a ValueError traceback
    for flag in ("--help", "-h"):
        p = run(flag)
        assert p.returncode == 0, p.stderr
        assert "discrete_loop.py ALG [DELAY]" in p.stdout and p.stderr == ""


def test_bad_arguments_are_a_usage_line():
    for args in ((), ("3",), ("x",), ("1", "2"), ("1", "1", "1")):
        p = run(*args)
        assert p.returncode == 1, (args, p.returncode)
        assert p.stderr.startswith("usage: discrete_loop.py ALG [DELAY]"), (args, p.stderr)
        assert "Traceback" not in p.stderr
