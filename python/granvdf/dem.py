"""DEM runs of the vibrated quasi-2D bed and their run folders."""

import json
import os

from . import _granvdf


def presets():
    """{name: one-line description} of the built-in scenes."""
    return dict(_granvdf.dem_presets())


def scene_toml(scene):
    """The scene file text of a preset name, a TOML file or a dict (keys as in a scene file),
    checked: it must build."""
    if isinstance(scene, dict):
        return _granvdf.scene_toml(None, json.dumps(scene))
    return _granvdf.scene_toml(str(scene), None)


# the CLI's words in the library's messages, as the Python keywords that do the same
_PY_WORDS = (("--resume ", "resume="), ("--resume", "resume="), ("--force", "force=True"),
             ("--out", "out="), ("--particles", "particles="), ("--cycles", "cycles="),
             ("--seed", "seed="), ("--threads", "threads="))


def _python_words(e):
    """The error `e` with its CLI flags named as this module's keywords."""
    msg = str(e)
    for flag, kw in _PY_WORDS:
        msg = msg.replace(flag, kw)
    return _granvdf.GranvdfError(msg)


def run(scene=None, out=None, cycles=None, particles=None, seed=None, threads=None, resume=None,
        force=False):
    """Runs `scene` (a preset name such as "paper/steady-1000-6.5", a TOML file path, or a dict
    of scene keys) into the folder `out`, or continues the run in `resume`. The GIL is released
    while the bed steps; Ctrl-C writes a checkpoint of the current step and raises
    KeyboardInterrupt (continue with run(resume=out)). force=True replaces an earlier run in `out`
    (once the scene is checked). Returns the summary dict (summary.json)."""
    try:
        return _run(scene, out, cycles, particles, seed, threads, resume, force)
    except _granvdf.GranvdfError as e:
        raise _python_words(e) from None


def _run(scene, out, cycles, particles, seed, threads, resume, force):
    if resume is not None:
        text = _granvdf.dem_run(None, None, None, os.fspath(resume), cycles, particles, seed,
                                threads, False)
    elif isinstance(scene, dict):
        if out is None:
            raise _granvdf.GranvdfError("out: a scene given as a dict needs an output folder")
        toml = _granvdf.scene_toml(None, json.dumps(scene))
        text = _granvdf.dem_run(None, toml, os.fspath(out), None, cycles, particles, seed,
                                threads, bool(force))
    elif scene is not None:
        text = _granvdf.dem_run(os.fspath(scene), None, None if out is None else os.fspath(out),
                                None, cycles, particles, seed, threads, bool(force))
    else:
        raise _granvdf.GranvdfError("give a scene (preset, TOML file or dict) or resume=RUN_DIR")
    return json.loads(text)


TABLES = ("vdf_h", "vdf_z", "cycles", "msd", "series", "energy", "phase",
          "gr", "walls", "sk", "structure_series")


def load(run_dir, frames=False):
    """Reads a run folder (of `dem run`, or of `analyze`): {"summary": dict, "vdf_h": {column:
    array}, "vdf_z", "cycles", "msd", "series", "energy", "phase": ...} for the files present,
    and the spatial structure where it was measured (`output.structure_interval`, or `analyze
    --structure`): the tables "gr", "walls", "sk", "structure_series" and "structure", the dict
    of structure.json. frames=True gives pandas DataFrames instead of column dicts (pandas
    needed then only)."""
    run_dir = os.fspath(run_dir)
    path = os.path.join(run_dir, "summary.json")
    if not os.path.exists(path):
        raise _granvdf.GranvdfError(f"{run_dir}: no summary.json (is it a finished granvdf run folder?)")
    with open(path) as f:
        out = {"summary": json.load(f)}
    # every table through the library's row structs (a malformed file names its line)
    out.update(_granvdf.run_tables(run_dir))
    p = os.path.join(run_dir, "structure.json")
    if os.path.exists(p):
        with open(p) as f:
            out["structure"] = json.load(f)
    if frames:
        try:
            import pandas as pd
        except ImportError:
            raise _granvdf.GranvdfError(
                'load(frames=True) needs pandas: pip install "./python[pandas]" (or pip install '
                'pandas); frames=False gives the same tables as dicts of numpy arrays') from None
        for name in TABLES:
            if name in out:
                out[name] = pd.DataFrame(out[name])
    return out
