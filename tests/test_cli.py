"""The `windmill` command: JSON keys that scripts depend on, --set overrides, the main job,
and clean failures (exit code 2 with a located message, no traceback) for bad models."""
import json
import math
import subprocess
import sys

import pytest

from windmill_fe.cli.main import main, parse_speed, parse_speeds


def run_cli(capsys, *args):
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_speed_parsing_units():
    assert parse_speed("3000rpm") == pytest.approx(100 * math.pi, rel=1e-15)
    assert parse_speed("50 Hz") == pytest.approx(100 * math.pi, rel=1e-15)
    assert parse_speed("12.5") == 12.5
    assert parse_speeds(["0:10:3", "20"]) == [0.0, 5.0, 10.0, 20.0]


def test_modal_json_keys_and_values(capsys):
    # jeffcott_4dof uncoupled: rotor |λ| = ω_r = 1 rad/s with ζ_r = 0.05 exactly (2-DOF arithmetic)
    code, out, _ = run_cli(capsys, "modal", "jeffcott_4dof", "--speed", "0", "--speed", "1",
                           "--modes", "4", "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["speeds_rad_s"] == [0.0, 1.0]
    assert len(doc["modes"]) == 2 and len(doc["modes"][0]) == 4
    assert set(doc["modes"][0][0]) == {"frequency_hz", "damping_ratio", "log_dec", "whirl"}
    rotor = [m for m in doc["modes"][0] if abs(m["damping_ratio"] - 0.05) < 1e-12]
    assert len(rotor) == 2
    wd = 1.0 * math.sqrt(1 - 0.05 ** 2) / (2 * math.pi)  # damped frequency of the rotor
    assert rotor[0]["frequency_hz"] == pytest.approx(wd, rel=1e-12)
    assert all(m["whirl"] in ("forward", "backward", "none") for m in doc["modes"][1])


def test_set_override_changes_result(capsys):
    # k_r = 4 instead of 1 -> rotor undamped frequency doubles: ω = 2 rad/s, ζ = c/(2 sqrt(k m)) = 0.025
    code, out, _ = run_cli(capsys, "modal", "jeffcott_4dof", "--json", "--modes", "4",
                           "--set", "elements[1].k=4.0")
    assert code == 0
    modes = json.loads(out)["modes"][0]
    zetas = sorted(m["damping_ratio"] for m in modes)
    assert any(abs(z - 0.025) < 1e-12 for z in zetas)


def test_campbell_json_has_critical_speeds(capsys):
    code, out, _ = run_cli(capsys, "campbell", "rig_setup_A", "--speeds", "0:2000rpm:21",
                           "--modes", "4", "--json")
    assert code == 0
    doc = json.loads(out)
    assert len(doc["speeds_rad_s"]) == 21 and len(doc["modes"]) == 21
    crit = doc["critical_speeds"]
    assert crit and {"mode", "engine_order", "speed_rad_s", "speed_rpm", "frequency_hz",
                     "whirl"} <= set(crit[0])
    # the rotor's first forward critical of set-up A is its ω_r ≈ 17.1 Hz (Table 6.1): 1x line
    fwd = [c for c in crit if c["whirl"] == "forward"]
    assert fwd[0]["frequency_hz"] == pytest.approx(17.1, rel=0.02)
    assert fwd[0]["speed_rpm"] == pytest.approx(fwd[0]["frequency_hz"] * 60, rel=1e-6)


def test_run_writes_outputs(tmp_path, capsys):
    code, out, _ = run_cli(capsys, "run", "rig_setup_A", "-o", str(tmp_path))
    assert code == 0
    for name in ("summary.txt", "campbell.png", "unbalance.png", "campbell.npz", "modes_0.npz"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert "critical speeds" in out


def test_bad_model_exits_2_with_location(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("nodes:\n  - {id: 1, x: 0}\nelements:\n  - {type: timoshenko_bem, nodes: [1]}\n")
    code, out, err = run_cli(capsys, "check", str(bad))
    assert code == 2
    assert f"{bad}:4:" in err and "timoshenko_beam" in err and "Traceback" not in err


def test_bad_override_exits_2(capsys):
    code, _, err = run_cli(capsys, "modal", "jeffcott_4dof", "--set", "elements[99].k=1")
    assert code == 2 and "--set" in err and "out of range" in err


def test_console_script_entry_point():
    out = subprocess.run([sys.executable, "-m", "windmill_fe.cli", "types"], capture_output=True,
                         text=True, check=True).stdout
    assert "timoshenko_beam" in out and "ring_contact" in out
