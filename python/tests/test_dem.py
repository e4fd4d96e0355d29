"""DEM runs from Python: run and load round trip, scenes as dicts, errors, the GIL released while
the bed steps, Ctrl-C leaving a checkpoint that resumes."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import granvdf
from granvdf import dem

SMALL = dict(particles=60, cycles=0.15, threads=1)


def test_a_preset_run_and_its_folder_load_back_the_same_numbers(tmp_run):
    s = dem.run("paper/steady-1000-6.5", out=tmp_run, **SMALL)
    assert s["particles"] == 60
    with open(tmp_run / "summary.json") as f:
        assert json.load(f) == s
    r = dem.load(tmp_run)
    assert r["summary"] == s
    v = r["vdf_h"]
    assert {"c_lo", "c_hi", "density", "count"} <= set(v)
    assert v["count"].sum() > 0 and np.all(v["c_hi"] > v["c_lo"])
    assert "series" in r and r["series"]["time"].size > 0
    # the run's folder refuses a second run, naming the way out
    with pytest.raises(granvdf.GranvdfError, match="already holds a run") as e:
        dem.run("paper/steady-1000-6.5", out=tmp_run, **SMALL)
    # in Python's words: the keywords that do it, not the CLI's flags
    assert "resume=" in str(e.value) and "force=True" in str(e.value), e.value
    assert "--" not in str(e.value), e.value
    # frames=True: DataFrames with pandas, a message naming the extra without it
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(granvdf.GranvdfError, match=r"python\[pandas\]"):
            dem.load(tmp_run, frames=True)
    else:
        assert dem.load(tmp_run, frames=True)["vdf_h"]["count"].sum() > 0


def test_a_scene_as_a_dict_runs_like_its_toml_file(tmp_path):
    scene = {"name": "dict-bed", "seed": 4, "run": {"cycles": 0.1},
             "particles": {"count": 40, "area_fraction": 0.3},
             "drive": {"amplitude": 1.2, "frequency": 0.5}}
    a = dem.run(scene, out=tmp_path / "a", threads=1)
    text = dem.scene_toml(scene)
    (tmp_path / "b.toml").write_text(text)
    b = dem.run(tmp_path / "b.toml", out=tmp_path / "b", threads=1)
    for k in ("temperature", "flatness", "sphere_samples", "final", "seed", "particles"):
        assert a[k] == b[k], k


def test_a_run_streams_its_structure_and_load_reads_it(tmp_path):
    """output.structure_interval: the run measures its spatial structure without a dump; the
    summary's headline numbers agree with structure.json, and load() gives g(r) as arrays. A bed
    that falls to rest has no velocity correlations: its run still ends, without that figure."""
    scene = {"name": "structure-bed", "seed": 2, "run": {"cycles": 4, "measure_from_cycles": 1},
             "particles": {"count": 100, "area_fraction": 0.4}, "box": {"height": 1.8},
             "drive": {"amplitude": 1.2, "frequency": 0.5}, "scatterers": {"fraction": 0.21},
             "output": {"structure_interval": 0.2}}
    s = dem.run(scene, out=tmp_path / "st", threads=1)
    assert s["moving_fraction"] > 0.5, "the bed must be alive"
    r = dem.load(tmp_path / "st")
    st = r["structure"]
    assert s["structure"]["frames"] == st["frames"] > 0
    assert s["structure"]["density_variance_ratio"] == st["density_variance_ratio"]
    g = r["gr"]
    assert {"r", "g", "vv", "pairs"} <= set(g) and g["r"].size > 10
    # far from contact, pairs of a gas come at the ideal-gas rate within a factor 2
    far = (g["r"] > 3) & (g["pairs"] >= 100)
    assert far.any() and np.all(np.abs(g["g"][far] - 1) < 0.5)
    assert (tmp_path / "st" / "velocity_correlation.png").exists()
    assert "structure_series" in r and r["structure_series"]["block"].size >= 3
    dead = {"name": "dead-bed", "seed": 5, "run": {"cycles": 3, "measure_from_cycles": 1},
            "particles": {"count": 120, "area_fraction": 0.3},
            "drive": {"amplitude": 1.2, "frequency": 0.5}, "output": {"structure_interval": 0.2}}
    s = dem.run(dead, out=tmp_path / "dead", threads=1)
    assert s["moving_fraction"] == 0.0 and s["structure"]["velocity_correlation_length"] is None
    assert (tmp_path / "dead" / "structure.json").exists()
    assert not (tmp_path / "dead" / "velocity_correlation.png").exists()


def test_scene_errors_name_the_key_and_the_allowed_ones(tmp_path):
    with pytest.raises(granvdf.GranvdfError, match=r"unknown field `cont`.*`count`"):
        dem.run({"name": "x", "particles": {"cont": 10}}, out=tmp_path / "x")
    with pytest.raises(granvdf.GranvdfError, match="unknown preset"):
        dem.run("paper/nothing", out=tmp_path / "y")
    with pytest.raises(granvdf.GranvdfError, match="threads"):
        dem.run("paper/steady-1000-6.5", out=tmp_path / "z", particles=60, cycles=0.1, threads=0)
    assert not (tmp_path / "x").exists() and not (tmp_path / "z" / "summary.json").exists()
    assert "paper/steady-1000-6.5" in dem.presets()


def test_the_gil_is_released_while_the_bed_steps(tmp_run):
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    t0 = time.perf_counter()
    try:
        dem.run("paper/steady-1000-6.5", out=tmp_run, particles=400, cycles=4.0, threads=1)
    finally:
        done.set()
        t.join()
    wall = time.perf_counter() - t0
    during = [x for x in ticks if t0 < x < t0 + wall]
    # a thread that sleeps 1 ms per tick makes ~1000 ticks per second when the run lets it, and
    # none while a run holds the GIL
    assert wall > 0.2, "the run is too short to tell"
    assert len(during) > 200 * wall, (len(during), wall)


CHILD = r"""
import signal, sys, granvdf
# a shell without job control starts background children with SIGINT ignored; Python then keeps
# no KeyboardInterrupt handler, so the test sets it whatever started it
signal.signal(signal.SIGINT, signal.default_int_handler)
try:
    granvdf.dem.run("paper/steady-1000-6.5", out=sys.argv[1], particles=400, cycles=40.0,
                    threads=1)
    print("finished")
except KeyboardInterrupt:
    print("interrupted")
"""


def test_ctrl_c_leaves_a_checkpoint_and_the_run_resumes(tmp_run):
    p = subprocess.Popen([sys.executable, "-c", CHILD, str(tmp_run)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    ck = tmp_run / "checkpoint.bin"
    deadline = time.time() + 60
    while not ck.exists() and time.time() < deadline:
        time.sleep(0.02)
    assert ck.exists(), "no step-0 checkpoint within a minute"
    time.sleep(0.1)
    first = ck.stat().st_mtime_ns
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert "interrupted" in out, (out, err)
    assert not (tmp_run / "summary.json").exists()
    assert ck.stat().st_mtime_ns >= first
    # the checkpoint is of the step where Ctrl-C arrived: the resume finishes the run
    s = dem.run(resume=tmp_run)
    assert s["particles"] == 400 and (tmp_run / "summary.json").exists()


def test_a_resume_of_a_run_in_progress_is_refused_naming_its_process(tmp_run):
    """One writer per folder: while another process runs into tmp_run, a resume from here is
    refused with that process's pid; the other run is not disturbed and its own resume ends it."""
    p = subprocess.Popen([sys.executable, "-c", CHILD, str(tmp_run)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        ck = tmp_run / "checkpoint.bin"
        deadline = time.time() + 60
        while not ck.exists() and time.time() < deadline:
            time.sleep(0.02)
        assert ck.exists(), "no step-0 checkpoint within a minute"
        with pytest.raises(granvdf.GranvdfError, match=f"is in use.*pid {p.pid}"):
            dem.run(resume=tmp_run)
        with pytest.raises(granvdf.GranvdfError, match="is in use"):
            dem.run("paper/steady-1000-6.5", out=tmp_run, force=True, **SMALL)
        assert ck.exists(), "the refused calls removed nothing"
    finally:
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    assert "interrupted" in out, (out, err)
    s = dem.run(resume=tmp_run)
    assert s["particles"] == 400
