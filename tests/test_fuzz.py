"""Property-based fuzz (hypothesis) of every command's options and every file reader.

The properties, for any input: the exit status is 0, 1, 2 or 3; a non-zero exit prints one
line on stderr, no traceback and no "internal error"; numbers in that line have at most 6
significant digits; no file that existed changes, and no file (or hidden temporary) is
created, unless the command succeeded; a resumed sweep that succeeds is byte-identical to an
uninterrupted run.

The examples are derandomised (the same ones every run) and bounded so that the whole file
takes about a minute; ``HYPOTHESIS_PROFILE=thorough`` runs ten times as many, randomised.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from cli_run import exit_status
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import gaitopt as g
from gaitopt import sweep as sw
from gaitopt.cli.app import main
from gaitopt.controller import load_table
from gaitopt.core.robot import default_robot_path

settings.register_profile("ci", max_examples=50, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow,
                                                 HealthCheck.data_too_large])
settings.register_profile("thorough", max_examples=500, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow,
                                                 HealthCheck.data_too_large])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
#: The per-test example counts below are scaled by this (ten times for "thorough").
SCALE = 10 if os.environ.get("HYPOTHESIS_PROFILE") == "thorough" else 1


class ReachedSolver(BaseException):
    """Raised by the stand-in optimiser: the input was accepted (the solver is not run)."""


@pytest.fixture(autouse=True)
def _no_ipopt(monkeypatch):
    from gaitopt.optim import optimizer

    def stand_in(*a, **k):
        raise ReachedSolver

    monkeypatch.setattr(optimizer, "optimize", stand_in)
    from gaitopt.plan import library  # the planner's gait library is not built either

    monkeypatch.setattr(library, "GaitLibrary", stand_in)


# ------------------------------------------------------------------ the properties
def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


_NUMBER = re.compile(r"(?<![\w.])[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?(?![\w.])")


def _significant(number: str) -> int:
    mantissa = re.split(r"[eE]", number)[0]
    return len(mantissa.replace("-", "").replace("+", "").replace(".", "").strip("0"))


def cli(argv: list[str], folder: Path) -> tuple[int, str, str]:
    """Run the CLI in-process and check the properties; returns (status, stdout, stderr)."""
    before = _files(folder)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code: int | None
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exit_status(exc)
        except ReachedSolver:
            code = None
    text = err.getvalue()
    if code is None:  # the options were accepted; nothing may have been written yet
        assert _files(folder) == before
        return 0, out.getvalue(), text
    assert code in (0, 1, 2, 3), (argv, code, text)
    assert "Traceback" not in text and "internal error" not in text, (argv, text)
    if code != 0:
        lines = text.strip().splitlines()
        assert len(lines) == 1, (argv, text)
        shown = lines[0].replace(str(folder), "<dir>")
        shown = re.sub(r"'[^']*'|\"[^\"]*\"|\S*/\S*", "", shown)  # quoted input, paths
        long = [m.group(0) for m in _NUMBER.finditer(shown) if _significant(m.group(0)) > 6]
        assert not long, (argv, lines[0])
        assert _files(folder) == before, (argv, text)
    hidden = [n for n in _files(folder) if Path(n).name.startswith(".")]
    assert not hidden, (argv, hidden)
    return code, out.getvalue(), text


# ------------------------------------------------------------------ values
NASTY = ["nan", "inf", "-inf", "1e300", "-1e300", "0", "-0", "1e-9", "abc", "", "1,2", "0x10",
         "1e19", "99999999999999999999", "-1", "0.30000000000000004", "1e-320", " 2 "]


def damage_csv(data: st.DataObject, text: bytes, garble_bytes: int) -> bytes:
    """A CSV with up to two data rows damaged: a cell made nasty, a row dropped or garbled
    (``garble_bytes`` random bytes at most), or the file cut at a row."""
    lines = text.split(b"\n")
    for _ in range(data.draw(st.integers(0, 2))):
        if len(lines) < 4:
            break
        kind = data.draw(st.sampled_from(["cell", "drop", "garble", "truncate"]))
        i = data.draw(st.integers(1, len(lines) - 2))
        if kind == "cell":
            cells = lines[i].split(b",")
            cells[data.draw(st.integers(0, len(cells) - 1))] = data.draw(
                st.sampled_from(NASTY)).encode()
            lines[i] = b",".join(cells)
        elif kind == "drop":
            lines.pop(i)
        elif kind == "garble":
            lines[i] = data.draw(st.binary(max_size=garble_bytes))
        else:
            lines = lines[:i]
    return b"\n".join(lines)
numbers = st.one_of(st.sampled_from(NASTY), st.floats().map(repr),
                    st.floats(-50, 50).map(lambda v: f"{v:.3f}"),
                    st.integers(-10**6, 10**6).map(str))
small_ints = st.sampled_from(["1", "2", "0", "-1", "3", "x", "1.5", "100001", "9" * 30])


def options(spec: dict[str, st.SearchStrategy]) -> st.SearchStrategy[list[str]]:
    """Each option present or not, with a value drawn from its strategy."""
    def build(chosen: list[tuple[str, str | None]]) -> list[str]:
        argv: list[str] = []
        for flag, value in chosen:
            argv += [flag] if value is None else [flag, value]
        return argv

    def flagged(flag: str) -> Callable[[str | None], tuple[str, str | None]]:
        return lambda v: (flag, v)

    parts = [st.one_of(st.none(), s.map(flagged(flag))) for flag, s in spec.items()]
    return st.tuples(*parts).map(lambda t: build([c for c in t if c is not None]))


def near(lo: float, hi: float) -> st.SearchStrategy[str]:
    """Mostly values inside [lo, hi] (so the deeper checks are reached), else anything."""
    return st.one_of(st.floats(lo, hi).map(lambda v: f"{v:.4g}"),
                     st.floats(lo, hi).map(lambda v: f"{v:.4g}"), numbers)


GAIT = {"--Am": near(0, 20), "--Om": near(-10, 40), "--phim": near(0, 360),
        "--tp": near(0.05, 25)}
ROBOT = {"--F": numbers, "--C": numbers}


@contextlib.contextmanager
def folder_with(existing: dict[str, bytes] | None = None):
    with tempfile.TemporaryDirectory(prefix="fuzz-") as d:
        p = Path(d)
        for name, data in (existing or {}).items():
            (p / name).write_bytes(data)
        yield p


# ------------------------------------------------------------------ command options
@given(opts=options({**GAIT, **ROBOT, "--steps": small_ints, "--theta-b0": numbers,
                     "--method": st.sampled_from(["rk4", "cvodes", "euler"]),
                     "--json": st.none()}),
       csv=st.booleans(), force=st.booleans())
def test_fuzz_simulate(opts, csv, force):
    with folder_with({"old.csv": b"old"}) as d:
        argv = ["simulate", *opts] + (["--csv", str(d / "old.csv")] if csv else [])
        cli(argv + (["--force"] if force else []), d)


@given(opts=options({**GAIT, **ROBOT, "--strides": st.one_of(st.just("1"), small_ints),
                     "--rate": st.sampled_from(["1000", "100", "9", "1e5", "nan", "x", "200"]),
                     "--claw-overlap": near(0, 0.3), "--force": st.none()}))
@settings(max_examples=80 * SCALE)
def test_fuzz_export(opts):
    with folder_with({"t.csv": b"old table", "t.json": b"old sidecar"}) as d:
        code, _, _ = cli(["export", *opts, "-o", str(d / "t.csv")], d)
        if code == 0:  # what was written is a pair the controller accepts
            load_table(d / "t.csv", g.load_robot())


ranges = st.one_of(
    st.sampled_from(["0:1:0", "1:0:1", "a:b:c", "0:1e9:1e-9", "1e300:1e301:1", "1:2:3:4", ",",
                     "1,,2", "nan", "-5:15:5", "0", "1,2,3", "0:1:0.5", "5:-5:-5"]),
    st.tuples(st.integers(-20, 20), st.integers(-20, 20), st.integers(1, 20)).map(
        lambda t: f"{t[0]}:{t[1]}:{t[2] if t[1] >= t[0] else -t[2]}"),
    numbers)


@given(opts=options({"--Am": ranges, "--Om": ranges, "--tp": ranges, "--C": ranges,
                     "--theta-b0": ranges, "--steps": small_ints, "--zip": st.none(),
                     "--chunk-size": small_ints, "--threads": small_ints,
                     "--resume": st.none(), "--force": st.none()}))
def test_fuzz_sweep(opts):
    with folder_with({"s.csv": b"old sweep"}) as d:
        cli(["sweep", *opts, "-o", str(d / "s.csv")], d)


@given(opts=options({"--heading": numbers, "--speed": numbers, "--velocity": st.tuples(
                         numbers, numbers).map(" ".join), "--starts": small_ints,
                     "--swing-weight": numbers, "--motor-weight": numbers, **ROBOT,
                     "--strides": small_ints, "--json": st.none()}))
@settings(max_examples=60 * SCALE)
def test_fuzz_optimize(opts):
    argv: list[str] = []
    for a in opts:  # "--velocity" takes two values
        argv += a.split(" ") if " " in a and not a.startswith(" ") else [a]
    with folder_with() as d:
        cli(["optimize", *argv], d)


@given(name=st.sampled_from(["fig8", "fig9", "fig10", "fig99", ""]),
       steps=st.sampled_from(["4", "6", "3", "201", "x", "-1"]),
       dpi=st.sampled_from(["50", "49", "601", "x", "60"]), suffix=st.sampled_from(
           [".png", ".png", ".jpg", ""]))
@settings(max_examples=20 * SCALE)
def test_fuzz_figure(name, steps, dpi, suffix):
    with folder_with({"f.png": b"old"}) as d:
        cli(["figure", name, "-o", str(d / f"new{suffix}"), "--steps", steps, "--dpi", dpi,
             "--quick"], d)


@given(steps=st.sampled_from(["1", "0", "201", "x", "2"]),
       tp=st.sampled_from(["0.5", "1", "-1", "nan", "1e300", "0.01", "20"]),
       fps=st.sampled_from(["1", "2", "0", "61", "nan", "x", "4"]),
       suffix=st.sampled_from([".gif", ".gif", ".png", ".mp4"]))
@settings(max_examples=20 * SCALE)
def test_fuzz_animate(steps, tp, fps, suffix):
    with folder_with({"a.gif": b"old"}) as d:
        cli(["animate", "--steps", steps, "--tp", tp, "--fps", fps, "-o",
             str(d / f"a{suffix}")], d)


# ------------------------------------------------------------------ file readers
TOML_VALUES = ["nan", "inf", "-1", "0", "1e300", '"x"', "[]", "true", "0.5", "[[1, 2], [3]]",
               "{a = 1}", "-0.0", "12345678901234567890", '"1:2:0"', "[1, 2, 3]", "2"]


@st.composite
def mutated_text(draw, base: str) -> bytes:
    """A text file with a few mutations: values replaced, lines dropped or added, bytes
    garbled, truncated."""
    lines = base.splitlines()
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["value", "drop", "add", "garble", "truncate"]))
        i = draw(st.integers(0, max(len(lines) - 1, 0)))
        if kind == "value" and "=" in lines[i]:
            key = lines[i].split("=")[0]
            lines[i] = f"{key}= {draw(st.sampled_from(TOML_VALUES))}"
        elif kind == "drop" and lines:
            lines.pop(i)
        elif kind == "add":
            lines.insert(i, draw(st.sampled_from(["junk = 1", "[junk]", "x", "=", "[body]"])))
    data = ("\n".join(lines) + "\n").encode()
    if draw(st.booleans()) and draw(st.booleans()):
        k = draw(st.integers(0, len(data) - 1))
        data = data[:k] + draw(st.binary(min_size=1, max_size=4)) + data[k + 1:]
    if draw(st.booleans()) and draw(st.booleans()):
        data = data[:draw(st.integers(0, len(data)))]
    return data


ROBOT_TEXT = default_robot_path().read_text()


@given(data=mutated_text(ROBOT_TEXT), cmd=st.sampled_from(["simulate", "export"]))
@settings(max_examples=60 * SCALE)
def test_fuzz_robot_file(data, cmd):
    with folder_with({"r.toml": data}) as d:
        argv = ([cmd, "--robot", str(d / "r.toml")]
                + (["--steps", "2"] if cmd == "simulate" else ["-o", str(d / "t.csv"),
                                                               "--strides", "1"]))
        cli(argv, d)


PROBLEM_TEXT = """name = "p"
[target]
heading_deg = 90
speed = "max"
[weights]
swing = 0.0
motor_speed = 0.0
[bounds]
Am_deg = [0, 30]
Om_deg = [-5, 35]
phim_deg = [0, 360]
tp_s = [0.5, 4.0]
[solver]
nodes_per_phase = 4
starts = 6
verify_steps = 20
"""


@given(data=mutated_text(PROBLEM_TEXT))
@settings(max_examples=60 * SCALE)
def test_fuzz_problem_file(data):
    with folder_with({"p.toml": data}) as d:
        cli(["optimize", "--problem", str(d / "p.toml")], d)


GRID_TEXT = """steps = 4
zip = false
[sweep]
Om = "-5:15:5"
tp = [1, 1.5, 2]
C = "17.5"
"""


@given(data=mutated_text(GRID_TEXT))
@settings(max_examples=60 * SCALE)
def test_fuzz_grid_file(data):
    with folder_with({"g.toml": data}) as d:
        cli(["sweep", "--grid", str(d / "g.toml"), "-o", str(d / "s.csv")], d)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz-table")
    g.write_setpoints(g.setpoints(g.Gait.from_degrees(10, 5, 180, 1.0), g.load_robot(),
                                  strides=1), d / "t.csv")
    return (d / "t.csv").read_bytes(), json.loads((d / "t.json").read_text())


JSON_VALUES = [None, [], {}, "x", -1, 1e300, True, [1, [2]], {"a": None}, 0, 2.5, "1e3"]


@given(data=st.data())
@settings(max_examples=60 * SCALE)
def test_fuzz_table_and_sidecar(exported, data):
    import hashlib

    table, meta = exported
    meta = json.loads(json.dumps(meta))
    for _ in range(data.draw(st.integers(0, 2))):  # the sidecar
        key = data.draw(st.sampled_from(sorted(meta) + ["gait.Om", "gait.tp", "robot.sha256",
                                                        "ramp.spin_up_s"]))
        value = data.draw(st.sampled_from(JSON_VALUES))
        if "." in key and isinstance(meta.get(key.split(".")[0]), dict):
            meta[key.split(".")[0]][key.split(".")[1]] = value
        else:
            meta[key] = value
    new = damage_csv(data, table, garble_bytes=20)  # the table
    if data.draw(st.booleans()) and isinstance(meta, dict):  # a sidecar that vouches for it
        meta.update(csv_sha256=hashlib.sha256(new).hexdigest(), rows=new.count(b"\n") - 1)
    side = json.dumps(meta).encode() if data.draw(st.integers(0, 9)) else data.draw(
        st.sampled_from([b"[]", b"null", b"\xff", b"{", b""]))
    with folder_with({"t.csv": new, "t.json": side}) as d:
        cli(["controller", str(d / "t.csv"), "--ideal", "--json"], d)


SWEEP_ARGS = ["--Om", "-5,80,0,5", "--tp", "1,2", "--steps", "4"]


@pytest.fixture(scope="module")
def sweep_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz-sweep")
    sw.sweep_to_csv(d / "s.csv", {"Om": [-5, 80, 0, 5], "tp": [1, 2]}, steps=4)
    return (d / "s.csv").read_bytes(), (d / "s.json").read_bytes()


@given(data=st.data())
@settings(max_examples=60 * SCALE)
def test_fuzz_sweep_resume(sweep_files, data):
    full, record = sweep_files
    lines = full.split(b"\n")
    keep = data.draw(st.integers(1, len(lines) - 1))
    part = b"\n".join(lines[:keep]) + (b"\n" if data.draw(st.booleans()) else b"")
    for _ in range(data.draw(st.integers(0, 2))):
        kind = data.draw(st.sampled_from(["byte", "field", "truncate", "record"]))
        if kind == "byte" and part:
            k = data.draw(st.integers(0, len(part) - 1))
            part = part[:k] + data.draw(st.binary(min_size=1, max_size=3)) + part[k + 1:]
        elif kind == "field":
            rows = part.split(b"\n")
            i = data.draw(st.integers(0, len(rows) - 1))
            cells = rows[i].split(b",")
            cells[data.draw(st.integers(0, len(cells) - 1))] = data.draw(
                st.sampled_from([b"", b"nan", b"x", b"true", b"false", b"1e300", b"\xff"]))
            rows[i] = b",".join(cells)
            part = b"\n".join(rows)
        elif kind == "truncate":
            part = part[:data.draw(st.integers(0, len(part)))]
        else:
            rec = json.loads(record)
            rec[data.draw(st.sampled_from(sorted(rec)))] = data.draw(st.sampled_from(JSON_VALUES))
            record = json.dumps(rec).encode()
    with folder_with({"s.csv": part, "s.json": record}) as d:
        code, _, _ = cli(["sweep", *SWEEP_ARGS, "-o", str(d / "s.csv"), "--resume"], d)
        if code == 0:
            assert (d / "s.csv").read_bytes() == full, "a resumed sweep is the full one"


def test_the_fuzz_reaches_both_sides():
    """The strategies produce accepted inputs too (not only rejections): a sanity check on
    the fuzz itself, with inputs it can draw."""
    with folder_with() as d:
        assert cli(["simulate", "--tp", "1.5", "--steps", "2"], d)[0] == 0
        assert cli(["export", "-o", str(d / "t.csv"), "--strides", "1"], d)[0] == 0
        assert cli(["optimize", "--heading", "45"], d)[0] == 0  # reached the stand-in solver
        shutil.rmtree(d / "t.csv", ignore_errors=True)


@pytest.fixture(scope="module")
def recording():
    """A synthetic recorded climb (t, x, y) of a simulated gait, as ``gaitopt fit`` reads."""
    res = g.simulate(g.Gait.from_degrees(0, -5, 180, 2.0), steps=8)
    t, idx = np.unique(res.t, return_index=True)
    keep = idx[::4]
    rows = ["t,x,y"] + [f"{float(a)!r},{float(x)!r},{float(y)!r}" for a, (x, y) in
                        zip(res.t[keep], res.com[keep])]
    return ("\n".join(rows) + "\n").encode()


@given(data=st.data(), opts=options({"--params": st.sampled_from(["F,C", "F", "C,Rg", "x",
                                                                   "F,F", "m"]),
                                     "--method": st.sampled_from(["xy", "lateral", "z"]),
                                     "--starts": small_ints, "--max-iter": small_ints,
                                     "--time-offset": numbers, "--json": st.none()}))
@settings(max_examples=30 * SCALE)
def test_fuzz_fit(recording, data, opts):
    damaged = damage_csv(data, recording, garble_bytes=12)
    gait = data.draw(st.sampled_from([["--Am", "0", "--Om", "-5", "--phim", "180", "--tp", "2"],
                                      ["--Am", "0", "--Om", "-5", "--phim", "180"],
                                      ["--Am", "nan", "--Om", "-5", "--phim", "180", "--tp",
                                       "2"]]))
    existing = {"fitted.toml": b"old"} if data.draw(st.integers(0, 3)) == 0 else {}
    with folder_with({"climb.csv": damaged, **existing}) as d:
        cli(["fit", str(d / "climb.csv"), *gait, *opts, "-o", str(d / "fitted.toml")], d)


SCHEDULE_TEXT = """[[leg]]
Am = 0.0
Om = -5.0
phim = 180.0
tp = 1.0
strides = 2

[[leg]]
Am = 10.0
Om = 5.0
phim = 180.0
tp = 1.5
strides = 1
transition_strides = 2
"""


@given(data=mutated_text(SCHEDULE_TEXT), cmd=st.sampled_from(["simulate", "export"]))
@settings(max_examples=40 * SCALE)
def test_fuzz_schedule_file(data, cmd):
    with folder_with({"s.toml": data}) as d:
        argv = [cmd, "--schedule", str(d / "s.toml")]
        if cmd == "export":
            argv += ["-o", str(d / "t.csv"), "--no-hardware-check"]
        cli(argv, d)


@given(opts=options({"--to": st.tuples(numbers, numbers).map(" ".join),
                     "--tol": numbers, "--max-time": numbers, "--heading-step": numbers,
                     "--rate": numbers, "--claw-overlap": numbers}),
       via=st.lists(numbers, max_size=5))
@settings(max_examples=60 * SCALE)
def test_fuzz_plan(opts, via):
    with folder_with() as d:
        argv = ["plan"]
        for a in opts:  # "--to X Y" was drawn as one string
            argv += a.split(" ") if a.count(" ") == 1 and not a.startswith("-") else [a]
        if via:
            argv += ["--via", *via]
        if "--to" not in argv:
            argv += ["--to", "0", "1"]
        cli(argv, d)
