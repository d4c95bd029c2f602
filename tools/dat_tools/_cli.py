"""The console scripts' entry points (pyproject.toml [project.scripts]).

Each tool's module imports numpy and matplotlib, which takes up to about 0.6 s; a Ctrl-C
in that time was a traceback of the import.  Here the handler is set before the import:
it prints the same line as run_main does later ("dat-plot: interrupted") and exits 130.
Then the handler it had is back and run_main takes over.  A tool started with SIGINT
ignored (a shell script's `&` job) keeps it ignored.
"""
import importlib
import os
import signal


def _run(prog: str, module: str):
    def interrupted(signum, frame):
        os.write(2, f"\n{prog}: interrupted\n".encode())
        os._exit(130)

    prev = signal.getsignal(signal.SIGINT)
    if prev is signal.SIG_IGN:  # started with Ctrl-C ignored (a shell script's & job): it stays so
        return importlib.import_module(module).main()
    signal.signal(signal.SIGINT, interrupted)
    mod = importlib.import_module(module)
    signal.signal(signal.SIGINT, prev)
    return mod.main()


def export():
    return _run("dat-export", "dat_tools.export")


def plot():
    return _run("dat-plot", "dat_tools.plot")


def inspect():
    return _run("dat-inspect", "dat_tools.inspect")


def gains():
    return _run("dat-gains", "dat_tools.gains")


def summary():
    return _run("dat-summary", "dat_tools.summary")
