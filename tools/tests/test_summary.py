import json
import subprocess

from conftest import entry_point
from dat_tools import summary

GOOD = {"scenario": "paper-case1", "algorithm": 1, "n": 10, "p": 2, "dt": 0.001, "duration": 20.0,
        "steps": 20000, "wall_s": 3.9, "rtf": 5.123, "max_pos_err": 4.8213e-4, "max_vel_err": 0.02991,
        "dat_achieved": True, "max_sum_drift": 1e-12, "saturations": 0}


def write(tmp_path, d, name="summary.json"):
    p = tmp_path / name
    p.write_text(d if isinstance(d, str) else json.dumps(d))
    return p


def test_line(tmp_path, capsys):
    p = write(tmp_path, GOOD)
    assert summary.main([str(p)]) == 0
    out = capsys.readouterr().out
    assert out == ("result: scenario=paper-case1 max_pos_err=4.82e-04 max_vel_err=2.99e-02 "
                   "dat_achieved=true rtf=5.1\n")


def test_arith_status_and_no_window(tmp_path, capsys):
    """arith is shown; a failed run shows its status, and null errors (the run
    stopped before its error window) are n/a, not a number and not an error."""
    p = write(tmp_path, dict(GOOD, arith="fixed", status="ok"))
    assert summary.main([str(p)]) == 0
    assert capsys.readouterr().out.startswith("result: scenario=paper-case1 arith=fixed max_pos_err=4.82e-04 ")
    p = write(tmp_path, dict(GOOD, arith="double", status="agent error", max_pos_err=None, max_vel_err=None,
                             dat_achieved=False))
    assert summary.main([str(p)]) == 0
    assert capsys.readouterr().out == ('result: scenario=paper-case1 arith=double status="agent error" '
                                       "max_pos_err=n/a max_vel_err=n/a dat_achieved=false rtf=5.1\n")


def test_not_achieved_is_still_exit_0_and_dir_argument(tmp_path, capsys):
    write(tmp_path, dict(GOOD, dat_achieved=False, max_pos_err=3.0))
    assert summary.main([str(tmp_path)]) == 0
    assert "max_pos_err=3.00e+00 max_vel_err=2.99e-02 dat_achieved=false" in capsys.readouterr().out


def test_invalid(tmp_path, capsys):
    assert summary.main([str(tmp_path / "missing.json")]) == 1
    assert "No such file" in capsys.readouterr().err
    assert summary.main([str(write(tmp_path, "{not json"))]) == 1
    assert "invalid JSON" in capsys.readouterr().err
    bad = dict(GOOD)
    del bad["rtf"]
    assert summary.main([str(write(tmp_path, bad))]) == 1
    assert "missing key(s) rtf" in capsys.readouterr().err
    assert summary.main([str(write(tmp_path, dict(GOOD, dat_achieved="yes")))]) == 1
    assert summary.main([str(write(tmp_path, dict(GOOD, max_pos_err="small")))]) == 1
    assert summary.main([str(write(tmp_path, "[1, 2]"))]) == 1


def test_console_script(tmp_path):
    p = write(tmp_path, GOOD)
    r = subprocess.run([entry_point("dat-summary"), str(p)], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("result: scenario=paper-case1 ")
    r = subprocess.run([entry_point("dat-summary"), str(tmp_path / "x.json")], capture_output=True, text=True)
    assert r.returncode != 0
