#!/usr/bin/env python3
"""bl.py - the boundary layer (sat(s/eps) instead of sgn) on a scenario, with
tests/numerics/dat_numerics.c in every arithmetic (docs/boundary-layer.md).

    bl.py sweep BIN_DIR SCENARIO.scn EPS[,EPS...]    table: eps -> max_pos_err, max_vel_err,
                                                    the sgn run's max_vel_err / this one
    bl.py check BIN_DIR BASE.scn BL.scn             issue 3, acceptance 4: in every arithmetic
                                                    BL's max_vel_err <= BASE's / 10 and BL's
                                                    max_pos_err <= 1e-3; exit 1 if not met

BIN_DIR holds <arith>/dat-numerics (make numerics-build: build/numerics).
BASE must be the scenario with exact sgn (boundary_eps 0).
"""
import json
import os
import subprocess
import sys

ARITHS = ("double", "float", "fixed")
VEL_FACTOR = 10.0
POS_LIMIT = 1e-3


def run(bin_dir, arith, scn, eps=None):
    exe = os.path.join(bin_dir, arith, "dat-numerics")
    cmd = [exe, scn] + ([] if eps is None else ["--eps", repr(eps)])
    try:
        out = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600).stdout
    except FileNotFoundError:
        raise SystemExit(f"bl.py: {exe} not found (make numerics-build)")
    except subprocess.CalledProcessError as e:
        raise SystemExit(f"bl.py: {' '.join(cmd)} failed ({e.returncode}): {e.stderr.strip()}")
    except subprocess.TimeoutExpired:
        raise SystemExit(f"bl.py: {' '.join(cmd)} timed out")
    return json.loads(out)


def sweep(bin_dir, scn, eps_list):
    print(f"boundary-layer sweep of {scn} (max over the scenario's final error window)")
    print("| eps | " + " | ".join(f"{a} max_pos_err | {a} max_vel_err | {a} sgn/eps" for a in ARITHS) + " |")
    print("|---|" + "---|---|---|" * len(ARITHS))
    base = {a: run(bin_dir, a, scn, 0.0) for a in ARITHS}
    for e in eps_list:
        row = f"| {e:g} |"
        for a in ARITHS:
            r = base[a] if e == 0 else run(bin_dir, a, scn, e)
            sat = f", {r['saturations']} sat" if r["saturations"] else ""
            row += (f" {r['max_pos_err']:.3e} | {r['max_vel_err']:.3e} |"
                    f" {base[a]['max_vel_err'] / r['max_vel_err']:.2f}{sat} |")
        print(row, flush=True)
    return 0


def check(bin_dir, base_scn, bl_scn):
    ok = True
    for a in ARITHS:
        b = run(bin_dir, a, base_scn)
        r = run(bin_dir, a, bl_scn)
        if b["eps"] != 0:
            raise SystemExit(f"bl.py: {base_scn} has boundary_eps {b['eps']}, not the sgn version")
        if r["eps"] <= 0:
            raise SystemExit(f"bl.py: {bl_scn} has no boundary layer (boundary_eps 0)")
        factor = b["max_vel_err"] / r["max_vel_err"]
        good = factor >= VEL_FACTOR and r["max_pos_err"] <= POS_LIMIT
        ok = ok and good
        print(f"{a:6s}: sgn max_pos_err {b['max_pos_err']:.3e} max_vel_err {b['max_vel_err']:.3e} | "
              f"eps {r['eps']:g}: max_pos_err {r['max_pos_err']:.3e} max_vel_err {r['max_vel_err']:.3e} | "
              f"velocity error {factor:.2f}x lower (target >= {VEL_FACTOR:g}x), "
              f"position {'<=' if r['max_pos_err'] <= POS_LIMIT else '>'} {POS_LIMIT:g}: "
              f"{'met' if good else 'NOT MET'}")
    print("boundary layer acceptance (issue 3, 4): " + ("met" if ok else "NOT MET"))
    return 0 if ok else 1


def main(argv):
    if len(argv) == 4 and argv[0] == "sweep":
        try:
            eps = [float(x) for x in argv[3].split(",")]
        except ValueError:
            raise SystemExit(f"bl.py: bad eps list '{argv[3]}'")
        return sweep(argv[1], argv[2], eps)
    if len(argv) == 4 and argv[0] == "check":
        return check(argv[1], argv[2], argv[3])
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
