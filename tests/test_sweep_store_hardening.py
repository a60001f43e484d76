"""The sweep store never answers another study, survives any names, starts safely when two
studies start together, never writes a file that is not its own, and fails with exit 2 and
what to do when the file is damaged or the disk is full (issue 27)."""

import hashlib
import math
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from sweep_util import T_END, quadratic, rc_model

import lgraph
from lgraph.cli import main
from lgraph.sweeps import SweepError
from lgraph.sweeps import store as store_mod

HERE = Path(__file__).resolve().parent
TANK = HERE.parent / "examples" / "line_tank.toml"
CLI = ["sweep", str(TANK), "--input", "P_s=7e6", "--metric", "final:P_Ctank",
       "--grid", "G_drain=1e-7:3e-7:3", "--backend", "python", "--workers", "1",
       "--points", "51"]
GRID = {"R": [1e3, 2e3], "C": [1e-6]}


def study(db, model=None, **kw):
    args = {"metrics": ["final:V_C"], "t_span": T_END, "inputs": {"V_s": 1.0},
            "executor": "serial", "progress": False, **kw}
    return lgraph.sweep(model or rc_model(), grid=GRID, store=db, **args)


# ------------------------------------------------------------------ the fingerprint
@pytest.mark.parametrize(("change", "field"), [
    ({"t_span": 2 * T_END}, "t_span"),
    ({"inputs": {"V_s": 2.0}}, "inputs"),
    ({"simulate": {"rtol": 1e-9}}, "options"),
    ({"metrics": ["final:V_C", "peak:I_R"]}, "metrics"),
])
def test_a_store_refuses_a_study_with_other_settings_naming_the_field(tmp_path, change, field):
    db = tmp_path / "s.sqlite"
    first = study(db)
    with pytest.raises(SweepError) as err:
        study(db, **change)
    msg = str(err.value)
    assert "holds another study" in msg and f"  - {field}" in msg
    assert "stored" in msg and "this study" in msg and "delete this one" in msg
    again = study(db)  # the refused run changed nothing: the first study still resumes
    assert again.computed == 0 and np.array_equal(again["final(V_C)"], first["final(V_C)"])


def test_every_difference_is_named_at_once_and_other_values_or_models_are_refused(tmp_path):
    db = tmp_path / "s.sqlite"
    study(db)
    with pytest.raises(SweepError) as err:
        study(db, t_span=1.0, inputs={"V_s": 3.0})
    assert "  - t_span" in str(err.value) and "  - inputs" in str(err.value)
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    other_c = lgraph.compile(g.formulate(), {"R": 1e3, "C": 2e-6}, backend="python")
    # C is swept here, so its nominal value does not count; a fixed value would
    assert study(db, other_c).computed == 0
    t = lgraph.sweep(other_c, grid={"R": [1e3]}, store=tmp_path / "r.sqlite",
                     metrics=["final:V_C"], t_span=T_END, executor="serial", progress=False)
    assert t.computed == 1
    with pytest.raises(SweepError, match=r"  - values .*\"C\":\"2e-06\""):
        lgraph.sweep(rc_model(), grid={"R": [1e3]}, store=tmp_path / "r.sqlite",
                     metrics=["final:V_C"], t_span=T_END, executor="serial")
    g.add_D("R2", "electrical", ("b", "ground"), "R")
    other = lgraph.compile(g.formulate(), {"R": 1e3, "C": 1e-6}, backend="python")
    with pytest.raises(SweepError, match="  - model"):
        study(db, other)


def test_another_lgraph_version_is_refused(tmp_path, monkeypatch):
    db = tmp_path / "s.sqlite"
    study(db)
    import lgraph.version

    monkeypatch.setattr(lgraph.version, "__version__", "99.0")  # the one source of it
    with pytest.raises(SweepError, match=r"  - lgraph .*stored 0\..*this study 99\.0"):
        study(db)


def test_a_metric_that_was_not_computed_is_never_ok(tmp_path):
    db = tmp_path / "s.sqlite"
    study(db)
    # a store that claims the new metric set without holding it (as a store of an older
    # lgraph did, which never compared the metrics): its rows must not come back as "ok"
    new = lgraph.sweeps.fingerprint.fingerprint(
        lgraph.sweeps.targets.make_target(rc_model(), metrics=["final:V_C", "peak:I_R"],
                                          t_span=T_END, inputs={"V_s": 1.0}, options=None),
        ("R", "C"))
    with sqlite3.connect(db) as con:
        con.execute("UPDATE fingerprint SET value = ? WHERE field = 'metrics'",
                    (new["metrics"],))
    t = study(db, metrics=["final:V_C", "peak:I_R"])
    assert t["status"].tolist() == ["failed", "failed"]
    assert "peak(I_R) were not computed" in t["error"][0]


def test_the_cli_refuses_another_t_end_set_input_or_an_edited_netlist(tmp_path, capsys):
    db = tmp_path / "s.sqlite"
    net = tmp_path / "tank.toml"
    net.write_text(TANK.read_text())
    base = [*CLI[:1], str(net), *CLI[2:], "--store", str(db)]
    assert main([*base, "--t-end", "2"]) == 0
    assert main([*base, "--t-end", "2"]) == 0
    assert "3 points (0 computed" in capsys.readouterr().err
    for extra, field in ((["--t-end", "3"], "t_span"),
                         (["--t-end", "2", "--set", "R_line=5e8"], "values"),
                         (["--t-end", "2", "--input", "P_s=6e6"], "inputs"),
                         (["--t-end", "2", "--metric", "peak:P_Ctank"], "metrics"),
                         (["--t-end", "2", "--rtol", "1e-8"], "options")):
        args = [*base, *extra]
        if "--input" in extra:
            args = [a for a in args if a != "P_s=7e6"]
            args.remove("--input")
        assert main(args) == 2, extra
        err = capsys.readouterr().err
        assert f"  - {field}" in err and "delete this one" in err, (extra, err)
    text = net.read_text()
    assert "453e6" in text or "4.53e8" in text
    net.write_text(text.replace("4.53e8", "4.6e8").replace("453e6", "460e6"))
    assert main([*base, "--t-end", "2"]) == 2
    assert "  - values" in capsys.readouterr().err


# ---------------------------------------------------------------------- SQLite layout
def names_target(R, r, Status):
    return {"STATUS_2": R + r, "Wall_Time": Status, "ERROR": 1.0}


def test_names_that_clash_in_sqlite_work_and_the_file_stays_usable(tmp_path):
    db = tmp_path / "s.sqlite"
    grid = {"R": [1.0, 2.0], "r": [10.0], "Status": [5.0]}
    for _ in range(2):
        t = lgraph.sweep(names_target, grid=grid, store=db, executor="serial")
        assert t["STATUS_2"].tolist() == [11.0, 12.0] and t["Wall_Time"].tolist() == [5.0, 5.0]
        assert set(t["status"]) == {"ok"}
    assert t.computed == 0
    with sqlite3.connect(db) as con:
        cols = con.execute("SELECT role, name, col FROM columns ORDER BY position").fetchall()
    assert [c[1] for c in cols] == ["R", "r", "Status", "STATUS_2", "Wall_Time", "ERROR"]
    assert len({c[2].lower() for c in cols}) == 6


def test_an_sqlite_file_of_someone_else_is_refused_and_left_untouched(tmp_path):
    other = tmp_path / "app.sqlite"
    with sqlite3.connect(other) as con:
        con.execute("CREATE TABLE mine (x)")
        con.execute("INSERT INTO mine VALUES (1)")
    con.close()
    before = hashlib.sha256(other.read_bytes()).hexdigest()
    with pytest.raises(SweepError, match=r"not an lgraph sweep store.*other tables \(mine\)"):
        lgraph.sweep(quadratic, grid={"a": [1.0], "b": [1.0]}, store=other)
    assert hashlib.sha256(other.read_bytes()).hexdigest() == before
    assert not Path(str(other) + "-wal").exists()
    with sqlite3.connect(other) as con:
        assert con.execute("PRAGMA journal_mode").fetchone()[0] == "delete"
    app = tmp_path / "app2.sqlite"
    with sqlite3.connect(app) as con:
        con.execute("PRAGMA application_id = 7")
        con.execute("CREATE TABLE t (x)")
    with pytest.raises(SweepError, match="application_id 7"):
        lgraph.sweep(quadratic, grid={"a": [1.0], "b": [1.0]}, store=app)


def test_an_empty_file_becomes_a_store_marked_as_lgraph(tmp_path):
    db = tmp_path / "empty.sqlite"
    db.write_bytes(b"")
    assert lgraph.sweep(quadratic, grid={"a": [1.0], "b": [1.0]}, store=db,
                        executor="serial")["f"].tolist() == [2.0]
    with sqlite3.connect(db) as con:
        assert con.execute("PRAGMA application_id").fetchone()[0] == \
            store_mod.APPLICATION_ID


def test_a_store_of_the_old_format_is_refused_with_the_reason(tmp_path):
    db = tmp_path / "old.sqlite"
    with sqlite3.connect(db) as con:
        con.execute("CREATE TABLE study (key TEXT PRIMARY KEY, value TEXT)")
        con.execute("CREATE TABLE points (point INTEGER PRIMARY KEY, status TEXT)")
    with pytest.raises(SweepError, match=r"older lgraph.*Give a new file name"):
        lgraph.sweep(quadratic, grid={"a": [1.0], "b": [1.0]}, store=db)


TOGETHER = """
import os, sys, time
sys.path.insert(0, {here!r})
import lgraph
from sweep_util import quadratic
open({ready!r} + str(os.getpid()), "w").close()  # a barrier: both imported, then go
while len([f for f in os.listdir({folder!r}) if f.startswith("ready")]) < 2:
    time.sleep(0.001)
t = lgraph.sweep(quadratic, grid={{"a": [0.0, 1.0, 2.0], "b": [1.0, 4.0]}}, store={db!r},
                 executor="serial", progress=False)
assert set(t["status"]) == {{"ok"}}, t.rows
"""


@pytest.mark.slow
def test_two_studies_starting_together_on_a_new_store_both_work(tmp_path):
    for trial in range(4):
        folder = tmp_path / f"t{trial}"
        folder.mkdir()
        db = folder / "s.sqlite"
        script = TOGETHER.format(here=str(HERE), ready=str(folder / "ready"),
                                 folder=str(folder), db=str(db))
        procs = [subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE,
                                  text=True) for _ in range(2)]
        errs = [p.communicate(timeout=120)[1] for p in procs]
        assert [p.returncode for p in procs] == [0, 0], errs
        t = lgraph.sweep(quadratic, grid={"a": [0.0, 1.0, 2.0], "b": [1.0, 4.0]}, store=db,
                         executor="serial")
        assert t.computed == 0 and t["f"].tolist() == [1.0, 4.0, 2.0, 5.0, 5.0, 8.0]


# ------------------------------------------------------------- the table's own columns
def returns(name):
    def fn(a):
        return {name: a, "ok_metric": 1.0}
    return fn


@pytest.mark.parametrize("name", ["status", "wall_time", "error"])
def test_a_metric_named_as_a_column_of_the_table_is_refused(name):
    with pytest.raises(SweepError, match=rf"metric '{name}'.*rename the metric"):
        lgraph.sweep(returns(name), grid={"a": [1.0, 2.0]}, executor="serial")
    with pytest.raises(SweepError, match=rf"metric '{name}'.*rename the metric"):
        lgraph.sweep(rc_model(), grid={"R": [1e3]}, metrics={name: "final:V_C"},
                     t_span=T_END, executor="serial")


def test_a_parameter_named_as_a_column_of_the_table_is_refused():
    with pytest.raises(SweepError, match=r"parameter 'status'.*rename the parameter"):
        lgraph.sweep(lambda status: {"y": status}, grid={"status": [1.0]}, executor="serial")


# ------------------------------------------------------- a damaged store, a full disk
def test_a_damaged_store_exits_2_with_what_to_do(tmp_path, capsys):
    db = tmp_path / "s.sqlite"
    args = [*CLI, "--t-end", "2", "--store", str(db)]
    assert main(args) == 0
    data = bytearray(db.read_bytes())
    page = 4096 if len(data) > 4096 else 1024
    data[page:] = b"\xa5" * (len(data) - page)  # every page after the first
    db.write_bytes(bytes(data))
    capsys.readouterr()
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "internal error" not in err and "damaged" in err and "delete it" in err


def small_disk(monkeypatch, pages):
    real = sqlite3.connect

    def connect(*a, **kw):
        con = real(*a, **kw)
        con.execute(f"PRAGMA max_page_count = {pages}")  # SQLite's own "disk is full"
        return con

    monkeypatch.setattr(store_mod.sqlite3, "connect", connect)


def test_a_full_disk_under_the_store_exits_2_with_what_to_do(tmp_path, capsys, monkeypatch):
    small_disk(monkeypatch, 3)
    with pytest.raises(SweepError, match="disk is full; free space in"):
        lgraph.sweep(quadratic, grid={"a": [1.0], "b": [1.0]}, store=tmp_path / "a.sqlite")
    assert main([*CLI, "--t-end", "2", "--store", str(tmp_path / "b.sqlite")]) == 2
    err = capsys.readouterr().err
    assert "internal error" not in err and "disk is full" in err


def wide(k):
    return {f"m{j}": math.sin(k + j) for j in range(400)}


def test_a_disk_that_fills_during_the_study_keeps_the_finished_points(tmp_path, monkeypatch):
    db = tmp_path / "s.sqlite"
    small_disk(monkeypatch, 40)
    with pytest.raises(SweepError, match=r"disk is full.*finished before are kept"):
        lgraph.sweep(wide, grid={"k": list(range(200))}, store=db, executor="serial")
    monkeypatch.undo()
    with sqlite3.connect(db) as con:
        done = con.execute("SELECT count(*) FROM points WHERE status = 'ok'").fetchone()[0]
    assert 0 < done < 200
    t = lgraph.sweep(wide, grid={"k": list(range(200))}, store=db, executor="serial")
    assert t.computed == 200 - done and set(t["status"]) == {"ok"}
