"""Bad world files and bad sim.run flags: one clear line and exit 2, never a traceback.

Each case of :data:`BAD_WORLDS` is one distinct bad input at the world-file
boundary (a key set to a value outside its type, finiteness or range, or a
world that makes no physical sense); :data:`BAD_FLAGS` likewise for the
command line. Hypothesis then throws arbitrary values at the numbers of a
world file and at the flags: the program either runs or refuses in one line.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim import run
from worlds.spec import WorldError, loads

BASE = {
    "world": {"name": '"t"', "extent": "[20.0, 10.0]", "cell_size": "1.0", "altitude": "[2.0, 6.0]",
              "start": "[1.5, 1.5]", "goal": "[18.5, 8.5]"},
    "vehicle": {"radius": "0.25", "mass": "1.0", "cruise_speed": "3.0", "max_speed": "5.0", "max_accel": "4.0"},
    "mission": {"time_limit": "30.0", "seed": "1", "goal_tolerance": "1.0"},
    "sensor": {"range": "20.0", "period": "0.5", "samples": "3", "margin": "0.25", "dropout": "0.0"},
    "planner": {"name": '"pdaco"', "iterations_per_period": "10", "switch_margin": "0.05"},
    "scenario": {"start_jitter": "0.5", "speed_scale": "[0.8, 1.2]", "phase": "[0.0, 1.0]"},
}
MISSILE = '\n[[missile]]\nname = "m"\nradius = 1.0\nspeed = 1.0\npath = [[5.0, 8.0], [15.0, 8.0]]\n'
FIELD = '\n[[radar_field]]\ncount = 2\nradius = [1.0, 1.5]\nappear = [1.0, 5.0]\n'


def world_text(**override: str) -> str:
    """The base world with ``table.key = value`` overrides (value as TOML text; None drops the key)."""
    tables = {t: dict(k) for t, k in BASE.items()}
    for dotted, value in override.items():
        table, key = dotted.split("__")
        if value is None:
            tables[table].pop(key, None)
        else:
            tables[table][key] = value
    out = []
    for t, kv in tables.items():
        out.append(f"[{t}]")
        out += [f"{k} = {v}" for k, v in kv.items()]
        out.append("")
    return "\n".join(out) + MISSILE


BAD_VALUES = {
    "world__cell_size": ["0", "-1", "nan", "inf", '"1"', "true", "0.01", "[1]"],
    "world__extent": ["[0, 10]", "[20]", "[nan, 10]", "[20, -1]", "[2000.0, 2000.0]", '"big"', "[20.5, 10.0]"],
    "world__altitude": ["[6.0, 2.0]", "[0.0, 6.0]", "[-1.0, 6.0]", "[2.0, inf]", "[2.0]"],
    "world__start": ["[-5, 1]", "[1.5]", "[nan, 1]", "[5.0, 8.0]", "[1.5, 1.5, 1.5]"],
    "world__goal": ["[100, 1]", "[inf, 1]", '"there"'],
    "world__name": ['"../../escaped"', '""', '"a\\nb"', '"x/y"', '".hidden"', '"' + "n" * 80 + '"', "3"],
    "vehicle__radius": ["10", "0", "-0.25", "nan", "inf", "2.5", "true"],
    "vehicle__mass": ["1e-9", "0", "-1", "nan", "1e6"],
    "vehicle__cruise_speed": ["0", "-3", "nan", "100", "6.0"],
    "vehicle__max_speed": ["inf", "0", "1e3"],
    "vehicle__max_accel": ["0", "nan", "1e-5", "500"],
    "vehicle__altitude": ["0.1", "2.1", "5.9", "100", "nan"],
    "mission__time_limit": ["0", "-1", "inf", "nan", "1e6", "1e12", '"long"'],
    "mission__seed": ["-1", "1.5", "true", '"7"', "nan"],
    "mission__goal_tolerance": ["1000", "0", "-1", "nan", "100"],
    "sensor__range": ["0", "-5", "inf", "1e6"],
    "sensor__period": ["0", "nan", "0.001", "100"],
    "sensor__samples": ["0", "1000", "2.5", "true", "-1"],
    "sensor__margin": ["-0.1", "nan", "inf"],
    "sensor__dropout": ["1.0", "-0.1", "nan", "1.5", "inf"],
    "planner__iterations_per_period": ["0", "100000", "2.5", "-1", "true"],
    "planner__switch_margin": ["1.0", "-0.1", "nan", "5"],
    "planner__name": ["3", "true"],
    "scenario__start_jitter": ["-1", "nan", "1000"],
    "scenario__speed_scale": ["[1.2, 0.8]", "[0.0, 1.0]", "[1.0, 100.0]", "[nan, 1.0]", "[1.0]"],
    "scenario__phase": ["[0.0, 2.0]", "[-0.5, 0.5]", "[0.5, 0.2]"],
}
BAD_EXTRA = [  # whole tables or combinations
    world_text() + "\n[planner.params]\nalpha = nan\n",
    world_text() + "\n[planner.params]\nbeta = inf\n",
    world_text() + "\n[planner.params]\nq = inf\n",
    world_text() + "\n[planner.params]\nc = nan\n",
    world_text() + "\n[planner.params]\nn_ants = 2.7\n",
    world_text() + "\n[planner.params]\nnosuch = 1\n",
    world_text() + FIELD.replace("count = 2", "count = 1000"),
    world_text() + FIELD.replace("count = 2", "count = 0"),
    world_text() + FIELD.replace("radius = [1.0, 1.5]", "radius = [1.5, 1.0]"),
    world_text() + FIELD.replace("appear = [1.0, 5.0]", "appear = [nan, 5.0]"),
    world_text(scenario__radar_fields='"yes"'),
    world_text(scenario__box_jitter="1.5"),
    world_text(scenario__appear_shift="[-1000.0, 0.0]"),
    world_text(world__cell_size=None),
    world_text() + "\n[[box]]\nname = \"b\"\ncenter = [1.5, 1.5]\nsize = [2.0, 2.0]\nheight = 10.0\n",  # on the start
    world_text() + "\n[[radar]]\nname = \"r\"\nposition = [5.0, 5.0]\nradius = 1.0\nappear = 5.0\ndisappear = 2.0\n",
    world_text() + "\n[oops]\nx = 1\n",
    # The issue's case: a band down to the ground, flown at 0.1 m by a 0.5 m sphere.
    world_text(world__altitude="[0.05, 5.0]", vehicle__altitude="0.1", vehicle__radius="0.5"),
    "this is not toml = = =",
]
WORLD_CASES = [world_text(**{k: v}) for k, vals in BAD_VALUES.items() for v in vals] + BAD_EXTRA

BAD_FLAGS = [
    ["--seed", "-1"], ["--seed", "1.5"], ["--seed", "x"], ["--seed", "1e3"],
    ["--max-time", "inf"], ["--max-time", "nan"], ["--max-time", "0"], ["--max-time", "-3"], ["--max-time", "1e6"],
    ["--max-time", "ten"], ["--fps", "0"], ["--fps", "100000"], ["--fps", "2.5"], ["--fps", "49"],
    ["--dropout", "1"], ["--dropout", "-0.1"], ["--dropout", "nan"], ["--dropout", "x"],
    ["--size", "big"], ["--size", "0x0"], ["--size", "100000x480"], ["--size", "640x"],
    ["--world", "atlantis"], ["--planner", "teleport"], ["--camera", "drone"],
    ["--record", "/tmp/x.mp4", "--no-video"], ["--log", "/dev/full", "--no-video"],
    ["--log", "/proc/x.json", "--no-video"], ["--no-video", "--log", "."],
    ["--replay", "/nonexistent.json"], ["--bogus"],
]


def one_line_error(text: str) -> bool:
    lines = [ln for ln in text.strip().splitlines() if not ln.startswith(("pybullet build time", "argv["))]
    return len(lines) == 1 and lines[0].startswith("error: ")


def test_the_suite_counts_its_bad_inputs():
    # Distinct inputs, counted by boundary (the closing note reports these).
    assert len(set(WORLD_CASES)) == len(WORLD_CASES) >= 140
    assert len({tuple(a) for a in BAD_FLAGS}) == len(BAD_FLAGS) >= 30


@pytest.mark.parametrize("i", range(len(WORLD_CASES)))
def test_a_bad_world_file_is_one_world_error(i):
    text = WORLD_CASES[i]
    try:
        spec = loads(text, source="fuzz.toml")
    except WorldError as e:
        msg = str(e)
        assert msg.startswith("fuzz.toml") and "\n" not in msg
        return
    # Loaded: then its planner parameters must be what is wrong, refused by the flight.
    from sim.flight import Mission

    with pytest.raises(WorldError, match=r"fuzz.toml: \[planner.params\]"):
        Mission(spec).close()


@pytest.mark.parametrize("argv", BAD_FLAGS, ids=lambda a: " ".join(a)[:40])
def test_a_bad_flag_exits_2_with_one_line(argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # never write into the checkout
    args = list(argv) + (["--no-video"] if "--no-video" not in argv and "--record" not in argv else [])
    with pytest.raises(SystemExit) as info:
        raise SystemExit(run.main(["--world", "static", "--quiet"] + args if "--world" not in argv
                                  else ["--quiet"] + args))
    assert info.value.code == 2
    assert one_line_error(capsys.readouterr().err)
    assert not (tmp_path / "videos").exists()


def test_the_issue_cases_flown_through_the_cli(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for body in ("\n[planner.params]\nalpha = nan\n",):
        f = tmp_path / "nan.toml"
        f.write_text((Path(run.__file__).parents[1] / "worlds" / "static.toml").read_text() + body)
        assert run.main(["--world", str(f), "--no-video", "--quiet"]) == 2
        err = capsys.readouterr().err
        assert one_line_error(err) and "alpha" in err and "nan" in err
    # --log under a regular file: refused before the flight, nothing lost.
    (tmp_path / "afile").write_text("keep")
    assert run.main(["--world", "static", "--no-video", "--quiet", "--log", str(tmp_path / "afile" / "x.json")]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    assert (tmp_path / "afile").read_text() == "keep"


NUMBER = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(min_value=-10**12, max_value=10**12),
    st.booleans(),
    st.text(max_size=4),
)


def toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return '"' + re.sub(r'[\\"\x00-\x1f\x7f]', "", v) + '"'
    return str(v)


KEYS = [f"{t}__{k}" for t, kv in BASE.items() for k in kv if k not in ("name",)]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(key=st.sampled_from(KEYS), value=NUMBER)
def test_any_number_anywhere_loads_or_is_one_world_error(key, value):
    try:
        spec = loads(world_text(**{key: toml_value(value)}), source="h.toml")
    except WorldError as e:
        assert str(e).startswith("h.toml") and "\n" not in str(e)
        return
    # What loads is physically sane.
    v = spec.vehicle
    assert spec.altitude[0] + v.radius <= v.altitude <= spec.altitude[1] - v.radius
    assert 0 < spec.mission.time_limit <= 3600 and spec.mission.goal_tolerance < math.dist(spec.start, spec.goal)
    assert all(math.isfinite(x) for x in (spec.cell_size, v.mass, v.cruise_speed, spec.sensor.period))


# An argv cannot carry a NUL byte (exec refuses it): no user can type one.
FLAG_VALUE = st.one_of(st.text(st.characters(exclude_characters="\x00"), max_size=6),
                       st.floats(allow_nan=True, allow_infinity=True).map(repr),
                       st.integers(-10**6, 10**20).map(str))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(flag=st.sampled_from(["--seed", "--max-time", "--fps", "--dropout", "--size"]), value=FLAG_VALUE)
def test_any_flag_value_runs_or_exits_2_with_one_line(flag, value, tmp_path_factory):
    d = tmp_path_factory.mktemp("flags")
    argv = [sys.executable, "-m", "sim.run", "--world", "static", "--no-video", "--quiet",
            "--log", str(d / "log.json"), flag, value]
    if flag != "--max-time":
        argv += ["--max-time", "0.2"]  # a valid value flies only a moment
    p = subprocess.run(argv, capture_output=True, text=True, timeout=120,
                       cwd=Path(run.__file__).parents[1])
    assert p.returncode in (0, 1, 2), p.stderr[-500:]
    assert "Traceback" not in p.stderr
    if p.returncode == 2:
        assert one_line_error(p.stderr), p.stderr
    else:
        assert (d / "log.json").exists()
