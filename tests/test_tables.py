"""The contract tables (DESIGN.md §3) as text: what the writers put in each file, what
the readers refuse and how they say it.

Other tools read posture.csv, joints2d.csv, gait_events.csv and posture_sd.csv, so the
text itself is checked against rows written out by hand here (not against a file the
same code made): the header, fixed decimals per column, empty fields for unknown
values, ``\\n`` line ends.  A bad file is one line naming the file and the problem
(README: bad input), never a traceback or a half-read table.
"""

from __future__ import annotations

import numpy as np
import pytest

from mocap_bench.errors import MocapError
from mocap_bench.io.tables import (EVENTS_HEADER, JOINTS_HEADER, POSTURE_HEADER, SD_HEADER,
                                   PostureTable, read_events_csv, read_joints_csv,
                                   read_posture_csv, read_sd_csv, savgol_derivative,
                                   velocities, write_events_csv, write_joints_csv,
                                   write_posture_csv, write_sd_csv)
from mocap_bench.motion.gait import GaitEvent

NAN = float("nan")


def _posture() -> PostureTable:
    ang = np.array([[1.23456, -2.0, 30.5, 4.0, -5.55555, 6.0, 7.0, 8.0, 9.0, 10.0],
                    [NAN] * 10])
    vel = np.array([[0.125, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, -9.876], [NAN] * 10])
    return PostureTable(np.array([3, 4]), np.array([0.12, 0.16]), ["tracking", "lost"],
                        np.array([[101.234, 55.5], [NAN, NAN]]), np.array([12.345, NAN]),
                        ang, vel)


def test_posture_csv_text_is_the_contract(tmp_path):
    """posture.csv row by row: time to 0.1 ms, x / y / phase to 0.01, angles to 0.001
    deg, velocities to 0.01 deg/s, unknown values empty, lines ending in \\n."""
    p = tmp_path / "posture.csv"
    write_posture_csv(p, _posture())
    raw = p.read_bytes()
    assert b"\r" not in raw
    lines = raw.decode().split("\n")
    assert lines[0] == ",".join(POSTURE_HEADER) and lines[-1] == "" and len(lines) == 4
    assert lines[1] == ("3,0.1200,tracking,101.23,55.50,12.35,"
                        "1.235,-2.000,30.500,4.000,-5.556,6.000,7.000,8.000,9.000,10.000,"
                        "0.12,1.00,2.00,3.00,4.00,5.00,6.00,7.00,8.00,-9.88")
    assert lines[2] == "4,0.1600,lost" + "," * 23


def test_joints_events_and_sd_text_is_the_contract(tmp_path):
    """joints2d.csv to 0.01 px, gait_events.csv's instants to 0.1 ms, posture_sd.csv's
    spreads to 0.001 deg and ESS to 0.1, each with its header and \\n line ends."""
    kps = np.zeros((1, 17, 2))
    kps[0, 0] = (10.126, 20.0)
    kps[0, 16] = (NAN, 3.14159)
    write_joints_csv(tmp_path / "j.csv", np.array([7]), kps)
    j = (tmp_path / "j.csv").read_bytes()
    assert b"\r" not in j
    row = j.decode().split("\n")[1].split(",")
    assert j.decode().split("\n")[0] == ",".join(JOINTS_HEADER)
    assert row[:3] == ["7", "10.13", "20.00"] and row[-2:] == ["", "3.14"] and len(row) == 35

    ev = [GaitEvent(5, "l", "foot_strike", 0.2123456), GaitEvent(9, "r", "foot_off")]
    write_events_csv(tmp_path / "e.csv", ev, 25.0)
    e = (tmp_path / "e.csv").read_bytes()
    assert e.decode() == (",".join(EVENTS_HEADER) + "\n5,0.2123,l,foot_strike\n"
                          "9,0.3600,r,foot_off\n")

    sd = np.array([[0.12345] + [1.0] * 9])
    ess = np.array([[12.34, 50.0, NAN, 3.0]])
    write_sd_csv(tmp_path / "s.csv", np.array([11]), sd, ess)
    s = (tmp_path / "s.csv").read_bytes()
    assert s.decode() == (",".join(SD_HEADER) + "\n11,0.123," + ",".join(["1.000"] * 9)
                          + ",12.3,50.0,,3.0\n")


def test_tables_read_back_with_their_types(tmp_path):
    """Frame numbers come back as integers from every table; posture_sd.csv gives its
    frames, ten spreads and four ESS columns apart; an events file with its header
    only is a walk with no events."""
    write_posture_csv(tmp_path / "p.csv", _posture())
    t = read_posture_csv(tmp_path / "p.csv")
    assert t.frame.dtype.kind == "i" and t.frame.tolist() == [3, 4]
    assert t.velocities.shape == (2, 10) and t.velocities[0, 9] == pytest.approx(-9.88)
    write_sd_csv(tmp_path / "s.csv", np.array([11, 12]), np.full((2, 10), 2.0),
                 np.array([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]]))
    f, sd, ess = read_sd_csv(tmp_path / "s.csv")
    assert f.dtype.kind == "i" and f.tolist() == [11, 12]
    assert sd.shape == (2, 10) and ess.tolist() == [[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]]
    (tmp_path / "e.csv").write_text(",".join(EVENTS_HEADER) + "\n")
    assert read_events_csv(tmp_path / "e.csv") == []


def _posture_text(rows: list[str], header: str = ",".join(POSTURE_HEADER)) -> str:
    return header + "\n" + "".join(r + "\n" for r in rows)


GOOD = "3,0.1200,tracking,1,2,3," + ",".join(["1.0"] * 20)
BAD_TABLES = [
    # (file text or None for no file, reader, what the line must say)
    (None, read_posture_csv, "no such file"),
    (b"\xff\xfe\x00bad", read_posture_csv, "not a CSV text file"),
    ("", read_posture_csv, "header does not match the contract (frame,time_s,...)"),
    (_posture_text([GOOD], "frame,time,status"), read_posture_csv,
     "header does not match the contract (frame,time_s,...)"),
    (_posture_text([]), read_posture_csv, "no rows"),
    (_posture_text([GOOD, "4,0.16,tracking", GOOD, "5,0.2"]), read_posture_csv,
     "line 3 has the wrong number of fields"),
    (_posture_text([GOOD, GOOD.replace("1.0", "abc", 1)]), read_posture_csv,
     "a value is not a number"),
    (_posture_text([GOOD.replace("3,0.12", "x,0.12", 1)]), read_posture_csv,
     "a value is not a number"),
    (_posture_text([GOOD.replace("3,0.12", "2.5,0.12", 1)]), read_posture_csv,
     "frame numbers must be present and whole"),
    (_posture_text([GOOD.replace("3,0.12", ",0.12", 1)]), read_posture_csv,
     "frame numbers must be present and whole"),
    (_posture_text([GOOD, GOOD.replace("tracking", "walking")]), read_posture_csv,
     "unknown status 'walking'"),
    (",".join(JOINTS_HEADER) + "\n1," + ",".join(["x"] * 34) + "\n", read_joints_csv,
     "a value is not a number"),
    (",".join(JOINTS_HEADER) + "\n1.5," + ",".join(["1"] * 34) + "\n", read_joints_csv,
     "frame numbers must be present and whole"),
    (",".join(SD_HEADER) + "\n1," + ",".join(["?"] * 14) + "\n", read_sd_csv,
     "a value is not a number"),
    (",".join(EVENTS_HEADER) + "\n5,0.2,x,foot_strike\n", read_events_csv,
     "bad row ['5', '0.2', 'x', 'foot_strike']"),
    (",".join(EVENTS_HEADER) + "\n5,0.2,l,heel_strike\n", read_events_csv,
     "bad row ['5', '0.2', 'l', 'heel_strike']"),
    (",".join(EVENTS_HEADER) + "\n5.5,0.2,l,foot_off\n", read_events_csv,
     "bad frame number or time '5.5', '0.2'"),
    (",".join(EVENTS_HEADER) + "\n5,soon,l,foot_off\n", read_events_csv,
     "bad frame number or time '5', 'soon'"),
]


@pytest.mark.parametrize("text,reader,says", BAD_TABLES)
def test_bad_tables_are_one_line_naming_the_file_and_the_problem(tmp_path, text, reader, says):
    p = tmp_path / "table.csv"
    if isinstance(text, bytes):
        p.write_bytes(text)
    elif text is not None:
        p.write_text(text)
    with pytest.raises(MocapError) as e:
        reader(p)
    msg = str(e.value)
    assert msg == f"{p}: {says}" and "\n" not in msg


def test_savgol_derivative_by_default_is_scipys_five_point_fit():
    """The default window is scipy.signal.savgol_filter's 5-point quadratic derivative,
    ends included, on an integer series too."""
    from scipy.signal import savgol_filter

    y = np.array([0, 3, 1, 4, 1, 5, 9, 2, 6, 5, 3, 5])
    assert np.allclose(savgol_derivative(y), savgol_filter(y.astype(float), 5, 2, deriv=1))


def test_velocities_over_timestamps_ignore_frames_whose_time_stands_still():
    """A timestamp that stands still over three frames (a frozen clock) gives no
    velocity where the time's own derivative is zero rather than a division by zero;
    elsewhere the chain rule holds (10 deg/s)."""
    t = np.array([0.0, 0.04, 0.04, 0.04, 0.16, 0.20, 0.24, 0.28])
    v = velocities(np.repeat(np.c_[10.0 * t], 10, axis=1), 25.0, window=3, time_s=t)
    assert np.isnan(v[2]).all()
    assert np.allclose(np.delete(v, 2, axis=0), 10.0)
