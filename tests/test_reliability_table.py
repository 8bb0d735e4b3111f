"""Reliability of the setpoint table on the robot side: a table proven to belong to its
sidecar, sidecar and cell checks, the export's write order and the robot's [limits]."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
from cli_run import run

import gaitopt as g
from gaitopt.controller import allowed_ranges, load_table
from gaitopt.core import fileio
from gaitopt.core.errors import InputError
from gaitopt.core.robot import default_robot_path
from gaitopt.export import setpoint_table as export
from gaitopt.export import setpoints, write_setpoints

ROBOT = g.load_robot()
GAIT = g.Gait.from_degrees(10, 5, 180, 1.0)


def _export(path, gait=GAIT, **kw):
    write_setpoints(setpoints(gait, ROBOT, strides=1, **kw), path, force=True)
    return path


def _rebind(path):
    """Make the sidecar vouch for the table as it now is (hash and rows), as a careless or
    malicious exporter would: the checks behind the binding must still catch a bad cell."""
    side = path.with_suffix(".json")
    meta = json.loads(side.read_text())
    meta.update(csv_sha256=hashlib.sha256(path.read_bytes()).hexdigest(),
                rows=path.read_bytes().count(b"\n") - 1)
    side.write_text(json.dumps(meta))


def _controller(capsys, path, *extra):
    code, out, err = run(capsys, "controller", str(path), "--ideal", *extra)
    return code, out, err


def _one_line_exit_2(code, out, err, *needles):
    assert code == 2 and out == "", (code, out, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, (n, err)


# ------------------------------------------------------------------ the binding
def test_a_sidecar_copied_from_another_export_is_refused(tmp_path, capsys):
    a = _export(tmp_path / "a.csv")
    b = _export(tmp_path / "b.csv", claw_overlap=0.02)  # same rows, other claw timing
    assert json.loads(b.with_suffix(".json").read_text())["rows"] == \
        json.loads(a.with_suffix(".json").read_text())["rows"]
    b.with_suffix(".json").write_bytes(a.with_suffix(".json").read_bytes())
    _one_line_exit_2(*_controller(capsys, b), "does not match its sidecar", "csv_sha256")
    c = _export(tmp_path / "c.csv", gait=g.Gait.from_degrees(0, -5, 180, 2.0))  # other rows
    c.with_suffix(".json").write_bytes(a.with_suffix(".json").read_bytes())
    _one_line_exit_2(*_controller(capsys, c), "data rows", "says")
    code, _, err = _controller(capsys, a)
    assert code == 0, err


def test_a_table_cut_at_a_row_boundary_is_refused(tmp_path, capsys):
    a = _export(tmp_path / "a.csv")
    lines = a.read_bytes().splitlines(keepends=True)
    a.write_bytes(b"".join(lines[:len(lines) // 2]))
    _one_line_exit_2(*_controller(capsys, a), f"has {len(lines) // 2 - 1} data rows",
                     f"says {len(lines) - 1}")


def test_export_writes_the_table_before_its_sidecar(tmp_path, capsys, monkeypatch):
    """A crash between the two writes leaves the new table beside the old sidecar, which the
    controller refuses; a crash before the first leaves the old pair, which still runs."""
    out = _export(tmp_path / "t.csv")
    old = {p: p.read_bytes() for p in (out, out.with_suffix(".json"))}
    real = fileio.atomic_path
    for crash_at in (1, 2):
        for p, data in old.items():
            p.write_bytes(data)
        calls: list[Path] = []

        def crashing(path, _real=real, _calls=calls, _at=crash_at):
            _calls.append(path)
            if len(_calls) == _at:
                raise KeyboardInterrupt  # the process dies here
            return _real(path)

        monkeypatch.setattr(export, "atomic_path", crashing)
        with pytest.raises(KeyboardInterrupt):
            write_setpoints(setpoints(g.Gait.from_degrees(0, -5, 180, 2.0), ROBOT, strides=1),
                            out, force=True)
        monkeypatch.setattr(export, "atomic_path", real)
        assert [p.suffix for p in calls] == [".csv", ".json"][:crash_at], "table first"
        assert out.with_suffix(".json").read_bytes() == old[out.with_suffix(".json")]
        code, _, err = _controller(capsys, out)
        if crash_at == 1:
            assert out.read_bytes() == old[out] and code == 0, err
        else:
            assert out.read_bytes() != old[out]
            _one_line_exit_2(code, "", err, "its sidecar t.json")
        assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv", "t.json"]


# ------------------------------------------------------------------ sidecar and table types
def _meta_edit(**changes):
    def edit(meta):
        meta.update(changes)
        return meta
    return edit


SIDECARS = {
    "list": lambda m: [],
    "null": lambda m: None,
    "number": lambda m: 3,
    "robot is a string": _meta_edit(robot="x"),
    "claw_overlap_s string": _meta_edit(claw_overlap_s="x"),
    "claw_overlap_s null": _meta_edit(claw_overlap_s=None),
    "gait_start_s string": _meta_edit(gait_start_s="x"),
    "gait is a list": _meta_edit(gait=[1, 2, 3, 4]),
    "gait tp string": lambda m: dict(m, gait=dict(m["gait"], tp="2")),
    "gait Am huge": lambda m: dict(m, gait=dict(m["gait"], Am=1e300)),
    "rate_hz bool": _meta_edit(rate_hz=True),
    "rows float": _meta_edit(rows=10.5),
    "csv_sha256 number": _meta_edit(csv_sha256=5),
    "counts_per_rev other encoder": _meta_edit(counts_per_rev=4096),
    "format other": _meta_edit(format="something else"),
    "ramp missing": lambda m: {k: v for k, v in m.items() if k != "ramp"},
    "gait beyond the robot's limits": lambda m: dict(m, gait=dict(m["gait"], Om=34.0)),
}


@pytest.mark.parametrize("edit", SIDECARS.values(), ids=SIDECARS.keys())
def test_bad_sidecars_are_one_line_errors(tmp_path, capsys, edit):
    a = _export(tmp_path / "a.csv")
    side = a.with_suffix(".json")
    side.write_text(json.dumps(edit(json.loads(side.read_text()))))
    _one_line_exit_2(*_controller(capsys, a), "sidecar")


@pytest.mark.parametrize("content", [b"\x00\x01\xff\n" * 300, b"t,phi_L\n\xff\xfe,1\n0,1\n",
                                     b"\x00\n" * 50, b""],
                         ids=["junk", "bad utf-8", "NUL", "empty"])
@pytest.mark.parametrize("rebind", [False, True], ids=["as-is", "rebound"])
def test_binary_or_non_utf8_tables_are_one_line_errors(tmp_path, capsys, content, rebind):
    a = _export(tmp_path / "a.csv")
    a.write_bytes(content)
    if rebind:
        _rebind(a)
    code, out, err = _controller(capsys, a)
    _one_line_exit_2(code, out, err, "a.csv" if content else "a.json")


def test_a_sidecar_that_is_not_utf8_or_json(tmp_path, capsys):
    a = _export(tmp_path / "a.csv")
    for data in (b"\xff\xfe{}", b"{not json", b"[" * 100000):
        a.with_suffix(".json").write_bytes(data)
        _one_line_exit_2(*_controller(capsys, a), "sidecar")


# ------------------------------------------------------------------ cell ranges
def _set_cell(path, row, column, value):
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[row - 1].split(",")
    cells[header.index(column)] = value
    lines[row - 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    _rebind(path)


CELLS = {  # (row as a line number, column, value, what the message must say)
    "encoder overflow": (40, "enc_L", "1e19", "does not match phi_L"),
    "encoder off by a count": (500, "enc_R", None, "does not match phi_R"),
    "encoder not whole": (41, "enc_S", "0.5", "enc_S"),
    "arm angle astronomic": (40, "phi_L", "1e300", "outside"),
    "sprawl beyond the gait": (700, "phi_S", None, "sidecar's sprawl range"),
    "theta_m inconsistent": (900, "theta_m", "0.3", "home + phi_S / Ns"),
    "arm length beyond the stroke": (900, "u_L", "0.5", "stroke"),
    "time not starting at 0": (2, "t", "0.5", "start at 0"),
}


@pytest.mark.parametrize("row,column,value,needle", CELLS.values(), ids=CELLS.keys())
def test_cells_out_of_range_name_row_and_column(tmp_path, capsys, row, column, value, needle):
    a = _export(tmp_path / "a.csv")
    table = load_table(a, ROBOT)
    if value is None and column.startswith("enc"):
        value = str(int(table.columns[column][row - 2]) + 2)
    if column == "phi_S" and value is None:
        lo, hi, _ = allowed_ranges(table.sidecar, ROBOT)["phi_S"]
        phi = hi + 0.01
        _set_cell(a, row, "enc_S", str(round(phi * 4 * ROBOT.encoder_ppr / (2 * math.pi))))
        value = repr(phi)
    _set_cell(a, row, column, value)
    code, out, err = _controller(capsys, a)
    _one_line_exit_2(code, out, err, needle, f"row {row}" if column != "t" else "row 2")
    if column != "t":
        assert f"column {column}" in err


def test_allowed_ranges_hold_every_exported_table():
    """The ranges are a bound of what export writes (a tight one: the extremes are reached
    within a count) for gaits across the robot's limits."""
    cpr = 4 * ROBOT.encoder_ppr / (2 * math.pi)
    for gd in ((0, -5, 180, 2.0), (15, 10, 120, 1.5), (20, 15, 200, 4.0), (0, 35, 180, 1.0)):
        t = setpoints(g.Gait.from_degrees(*gd), ROBOT, strides=2, check_hardware=False)
        for col, (lo, hi, _) in allowed_ranges(t.sidecar, ROBOT).items():
            v = t.data[col]
            assert lo - 1e-6 <= v.min() and v.max() <= hi + 1e-6, (gd, col)
            assert v.min() - lo < 2 / cpr + 1e-9 and hi - v.max() < 2 / cpr + 1e-9, (gd, col)


# ------------------------------------------------------------------ export and [limits]
@pytest.mark.parametrize("argv,needle", [
    (["--Om", "-40"], "limits.sprawl_min_deg"), (["--Om", "30", "--Am", "6"],
                                                  "limits.sprawl_max_deg"),
    (["--tp", "10"], "limits.tp_max"), (["--tp", "1e300"], "limits.tp_max"),
    (["--strides", "100000000"], "--strides"), (["--strides", "5000"], "rows"),
    (["--rate", "1e300"], "--rate")])
def test_export_refuses_what_the_robot_cannot_do(tmp_path, capsys, argv, needle):
    out = tmp_path / "x.csv"
    code, stdout, err = run(capsys, "export", *argv, "-o", str(out))
    _one_line_exit_2(code, stdout, err, needle)
    assert list(tmp_path.iterdir()) == []


def test_export_accepts_a_gait_on_its_limits(tmp_path, capsys):
    out = tmp_path / "edge.csv"
    code, _, err = run(capsys, "export", "--Om", "15", "--Am", "20", "--tp", "4", "-o", str(out))
    assert code == 0, err
    code, _, err = run(capsys, "controller", str(out), "--ideal")
    assert code == 0, err


def test_the_robot_files_rate_is_named_by_its_key(tmp_path, capsys):
    rob = tmp_path / "r.toml"
    rob.write_text(default_robot_path().read_text().replace("rate_hz = 1000.0", "rate_hz = 5.0"))
    code, out, err = run(capsys, "export", "--robot", str(rob), "-o", str(tmp_path / "x.csv"))
    _one_line_exit_2(code, out, err, "controller.rate_hz", str(rob))
    with pytest.raises(InputError, match="^rate = 5 Hz"):
        setpoints(GAIT, ROBOT, rate=5)


def test_encoder_ppr_must_be_a_whole_number(tmp_path):
    rob = tmp_path / "r.toml"
    rob.write_text(default_robot_path().read_text().replace("encoder_ppr = 512",
                                                            "encoder_ppr = 0.5"))
    with pytest.raises(InputError, match="drive.encoder_ppr = 0.5 must be a whole number"):
        g.load_robot(rob)


def test_table_bounds_agree_between_cli_and_library():
    from gaitopt.cli import options

    assert options.MAX_ROWS == export.MAX_ROWS and options.MAX_STRIDES == export.MAX_STRIDES
    with pytest.raises(InputError, match="rows"):
        setpoints(GAIT, ROBOT, strides=export.MAX_STRIDES, rate=1e5)
    np.testing.assert_equal(export.MAX_ROWS, 1_000_000)
