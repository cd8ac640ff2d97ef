"""Tests of the Python package against the repository's fixtures: the SITL flight of PX4's pyulog
fixture (BSD-3) and a thrust-stand table written here from a known curve."""

import pathlib
import shutil
import sys

import pytest

import rotormix

ROOT = pathlib.Path(__file__).resolve().parents[2]
SITL = ROOT / "tool" / "tests" / "fixtures" / "ulog" / "sample_px4_events.ulg"


def test_diagnose_a_ulog_gives_the_report_dict():
    report = rotormix.diagnose(SITL)
    assert report["format"].startswith("rotormix-diagnosis")
    assert report["verdict"] in ("consistent", "mismatch")
    assert "gyro_x" in report["channels"] or "dw_x" in report["channels"]


def test_diagnose_refuses_a_broken_log_with_its_file(tmp_path):
    empty = tmp_path / "empty.ulg"
    empty.write_bytes(b"")
    with pytest.raises(ValueError, match="empty.ulg"):
        rotormix.diagnose(empty)


def test_convert_gives_the_recording_table():
    table = rotormix.convert(SITL)
    for column in ("t", "u1", "gyro_x", "acc_z", "q_w"):
        assert column in table.columns
    assert len(table) > 50
    assert table["t"].is_monotonic_increasing
    arrow = rotormix.convert(SITL, kind="arrow")
    assert arrow.num_rows == len(table)


def test_fit_rotor_recovers_a_known_curve(tmp_path):
    # thrust = 2 u^2 + 1 u + 0.1 N, torque = 0.02 * thrust N m, u from 1000 to 2000 us.
    lines = ["command_us thrust_N torque_Nm"]
    for i in range(41):
        u = i / 40
        f = 2 * u * u + u + 0.1
        lines.append(f"{1000 + 1000 * u:.1f} {f:.6f} {0.02 * f:.6f}")
    stand = tmp_path / "stand.txt"
    stand.write_text("\n".join(lines) + "\n")
    fit = rotormix.fit_rotor(stand, columns="u=1:us,thrust=2:N,torque=3:Nm", u_range="1000,2000")
    k2, k1, k0 = fit["thrust"]["coefficients"]
    assert abs(k2 - 2) < 1e-3 and abs(k1 - 1) < 1e-3 and abs(k0 - 0.1) < 1e-3
    assert abs(fit["kappa"] - 0.02) < 1e-4
    px4 = next(a for a in fit["autopilots"] if a["autopilot"] == "PX4")
    assert 0 <= px4["parameters"]["THR_MDL_FAC"] <= 1


def test_dask_example_runs_on_a_local_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    sys.path.insert(0, str(ROOT / "python" / "examples"))
    import dask_fleet

    for i in range(2):
        shutil.copy(SITL, tmp_path / f"flight{i}.ulg")
    (tmp_path / "broken.ulg").write_bytes(b"not a ulog")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    with distributed.Client(cluster) as client:
        rows = dask_fleet.diagnose_folder(client, tmp_path)
    cluster.close()
    assert [pathlib.Path(r["flight"]).name for r in rows] == ["broken.ulg", "flight0.ulg", "flight1.ulg"]
    assert rows[0]["verdict"] == "error" and "broken.ulg" in rows[0]["error"]
    assert rows[1]["verdict"] == rows[2]["verdict"] != "error"
