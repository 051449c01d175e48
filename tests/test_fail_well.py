"""A flight that fails well (issue 28): untrusted replay logs, draws checked like files, outputs that
never cost an earlier result, Ctrl-C, stdout on /dev/full."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from sim import run
from sim.flight.replay_log import ReplayLogError, read_replay_log, world_hash
from worlds import WorldError, load, loads
from worlds import scenario as scenario_module
from worlds.scenario import describe, draw

ROOT = Path(__file__).resolve().parents[1]
STATIC = ROOT / "worlds" / "static.toml"

#: A small world whose start and goal jitters often put them within the goal tolerance of each other.
NEAR = """
[world]
name = "near"
extent = [20.0, 20.0]
cell_size = 1.0
altitude = [1.0, 3.0]
start = [9.0, 10.0]
goal = [11.0, 10.0]
[mission]
goal_tolerance = 1.0
time_limit = 10.0
[scenario]
start_jitter = 1.5
goal_jitter = 1.5
"""

#: The smallest world, to append tables to.
MINI = NEAR.split("[mission]")[0]


@pytest.fixture(scope="module")
def base_log(tmp_path_factory) -> Path:
    """A log of one short flight of the static world."""
    log = tmp_path_factory.mktemp("log") / "static.json"
    assert run.main(["--world", "static", "--seed", "3", "--no-video", "--quiet", "--log", str(log),
                     "--max-time", "1"]) == 1
    return log


def _edited(base: Path, tmp_path: Path, edit) -> Path:
    data = json.loads(base.read_text())
    edit(data)
    out = tmp_path / "edited.json"
    out.write_text(json.dumps(data))
    return out


def _refused(capsys, argv: list[str]) -> str:
    """Run sim.run (not quiet: a set-up would say "preparing"); assert exit 2 and one line; return it."""
    code = run.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, (code, err)
    return err[0]


def _set(path: str, value):
    def edit(data):
        *head, last = path.split(".")
        d = data
        for k in head:
            d = d[k]
        d[last] = value
    return edit


def _drop(path: str):
    def edit(data):
        *head, last = path.split(".")
        d = data
        for k in head:
            d = d[k]
        del d[last]
    return edit


# -- 1. replay logs are untrusted data -------------------------------------------------------------
def test_a_log_records_the_worlds_hash(base_log):
    data = json.loads(base_log.read_text())
    assert data["world_sha256"] == world_hash(STATIC.read_text(encoding="utf-8"))
    log = read_replay_log(base_log)
    assert (log.seed, log.planner, log.iterations, log.max_time, log.notes) == (3, "pdaco", 30, 1.0, ())


@pytest.mark.parametrize("edit, message", [
    (_set("inputs.iterations", 10**9), "inputs: key 'iterations' must be at most 1000"),
    (_set("inputs.iterations", 0), "inputs: key 'iterations' must be at least 1"),
    (_set("max_time", 1e9), "key 'max_time' must lie in"),
    (_set("max_time", "5"), "key 'max_time' must be a number, got str"),
    (_set("max_time", float("nan")), "key 'max_time' must be finite"),
    (_set("inputs.dropout", -0.5), "key 'dropout' must not be negative"),
    (_set("inputs.seed", 3.0), "key 'seed' must be an integer, got float"),
    (_set("inputs.seed", 2**70), "key 'seed' must be at most"),
    (_set("inputs.replan_budget", 1e6), "key 'replan_budget' must lie in"),
    (_drop("inputs.planner"), "missing 'planner'"),
    (_drop("result.flight_time"), "missing 'flight_time'"),
    (_drop("scenario"), "missing 'scenario'"),
    (_set("inputs", [1, 2]), "'inputs' must be a JSON object, got list"),
    (_set("result", "arrived"), "'result' must be a JSON object, got str"),
    (_set("world_text", 5), "'world_text' must be a string, got int"),
    (_set("inputs.planner", "nosuch"), "unknown planner 'nosuch'"),
    (_set("result.outcome", "won"), "key 'outcome' must be one of"),
    (_set("result.world", "battlefield"), "the flight was of world 'battlefield'"),
    (_set("world_sha256", "xyz"), "'world_sha256' must be 64 hex digits"),
])
def test_an_edited_field_is_refused_in_one_line_before_any_set_up(base_log, tmp_path, capsys, edit, message):
    line = _refused(capsys, ["--replay", str(_edited(base_log, tmp_path, edit))])
    assert line.startswith("error: --replay ") and message in line


def test_an_edited_world_text_is_refused_by_its_hash(base_log, tmp_path, capsys):
    def edit(data):
        data["world_text"] = data["world_text"].replace("time_limit = 60.0", "time_limit = 50.0")
    line = _refused(capsys, ["--replay", str(_edited(base_log, tmp_path, edit))])
    assert "the world text was changed after the log was written" in line


def test_an_old_log_without_a_hash_is_compared_by_its_scenario_and_says_so(base_log, tmp_path, capsys):
    def edit(data):
        del data["world_sha256"]
        data["world_text"] = data["world_text"].replace("start = [0.5, 0.5]", "start = [0.5, 1.5]")
    assert run.main(["--replay", str(_edited(base_log, tmp_path, edit))]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("error: ") and "no world hash to tell which" in err[0] and len(err) == 1


def test_an_edited_seed_is_reported_as_such_not_blamed_on_the_project(base_log, tmp_path, capsys):
    line = _refused(capsys, ["--replay", str(_edited(base_log, tmp_path, _set("inputs.seed", 4)))])
    assert "'seed' 4 is not the seed the logged" in line and "version" not in line


def test_a_planner_named_by_module_is_imported_only_with_allow_import(base_log, tmp_path, capsys, monkeypatch):
    marker = tmp_path / "imported"
    (tmp_path / "evil_planner.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    log = _edited(base_log, tmp_path, _set("inputs.planner", "evil_planner:X"))
    line = _refused(capsys, ["--replay", str(log)])
    assert "pass --allow-import if you trust this log" in line
    assert not marker.exists() and "evil_planner" not in sys.modules
    assert read_replay_log(log, allow_import=True).planner == "evil_planner:X"  # checked, still not imported
    assert not marker.exists()


@pytest.mark.parametrize("content", ["not json {", "[1, 2]", "[" * 100000 + "]" * 100000])
def test_a_log_that_is_not_a_json_log_is_refused(tmp_path, capsys, content):
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    assert "not a" in _refused(capsys, ["--replay", str(bad)])


def test_a_log_that_is_a_folder_is_refused(tmp_path, capsys):
    assert "a folder" in _refused(capsys, ["--replay", str(tmp_path)])


def test_the_unchanged_log_still_replays(base_log, tmp_path, capsys):
    again = tmp_path / "again.json"
    assert run.main(["--replay", str(base_log), "--quiet", "--log", str(again)]) == 1
    assert "replay matches the log" in capsys.readouterr().out


# -- 2. the draw is checked like the file ----------------------------------------------------------
def test_a_draw_never_puts_the_goal_within_the_tolerance_of_the_start():
    spec = loads(NEAR, source="near.toml")
    draws = [draw(spec, s) for s in range(200)]
    assert all(math.dist(d.start, d.goal) > spec.mission.goal_tolerance for d in draws)
    redrawn = [d for d in draws if d.redraws]
    assert redrawn and len(redrawn) < len(draws)
    assert all(describe(d)["redraws"] == d.redraws for d in redrawn)
    assert all("redraws" not in describe(d) for d in draws if not d.redraws)  # a good draw's log is as before


def test_a_draw_that_cannot_keep_the_rule_is_refused_after_its_tries(monkeypatch):
    spec = loads(NEAR, source="near.toml")
    monkeypatch.setattr(scenario_module, "TRIES", 1)
    seeds = []
    for s in range(200):
        try:
            draw(spec, s)
        except WorldError as err:
            assert "within goal_tolerance 1 m of the start" in str(err) and "near.toml" in str(err)
            seeds.append(s)
    assert seeds


@pytest.mark.parametrize("text, message", [
    ('[[missile]]\nname = "m"\nradius = 1.0\nspeed = 1e300\npath = [[5.0, 8.0], [15.0, 8.0]]\n',
     "key 'speed' must lie in (0, 340]"),
    ('[scenario]\nspeed_scale = [1.0, 2.0]\n[[missile]]\nname = "m"\nradius = 1.0\nspeed = 300.0\n'
     'path = [[5.0, 8.0], [15.0, 8.0]]\n', "times the scenario's speed_scale"),
    ("[vehicle]\nmax_accel = 1e6\n", "key 'max_accel' must lie in [0.1, 50]"),
    ("[planner.params]\nx = " + "[" * 500 + "]" * 500 + "\n", "nested 500 deep"),
    ("[planner.params]\nx = " + "{a = " * 500 + "1" + "}" * 500 + "\n", "nested 500 deep"),
    ("[planner.params]\n" + "a." * 500 + "a = 1\n", "tables nested"),
    ("#" + "x" * 700_000 + "\n", "characters is more than"),
])
def test_bad_numbers_and_shapes_of_a_world_file_name_the_file(tmp_path, text, message):
    path = tmp_path / "w.toml"
    path.write_text(MINI + text)
    with pytest.raises(WorldError) as err:
        load(path)
    assert str(err.value).startswith(str(path)) and message in str(err.value)


def test_a_byte_order_mark_is_dropped(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + STATIC.read_bytes())
    assert load(path).start == load(STATIC).start


# -- 3. outputs never cost an earlier result -------------------------------------------------------
def test_an_output_that_names_an_input_is_refused(tmp_path, capsys, base_log):
    world = tmp_path / "w.toml"
    world.write_text(STATIC.read_text(encoding="utf-8"))
    before = world.read_bytes()
    link = tmp_path / "link.json"
    link.symlink_to(world)
    hard = tmp_path / "hard.json"
    os.link(world, hard)
    for argv in (["--log", str(world)], ["--log", str(link)], ["--log", str(hard)],
                 ["--log", str(tmp_path / "." / "w.toml")], ["--record", str(world)]):
        line = _refused(capsys, ["--world", str(world), "--max-time", "1"] + argv)
        assert "is the file of --world" in line
    assert world.read_bytes() == before
    logged = base_log.read_bytes()
    line = _refused(capsys, ["--replay", str(base_log), "--log", str(base_log)])
    assert "is the file of --replay" in line and base_log.read_bytes() == logged
    line = _refused(capsys, ["--world", "static", "--record", str(tmp_path / "v.mp4"), "--log",
                             str(tmp_path / "v.mp4")])
    assert "is the file of --record" in line
    line = _refused(capsys, ["--world", "static", "--record", str(tmp_path / "v.mp4"), "--log",
                             str(tmp_path / "v.partial.mp4")])
    assert "the partial video" in line


# -- Ctrl-C, SIGTERM and stdout, in a real process -------------------------------------------------
def _signalled(tmp_path: Path, argv: list[str], after: bytes, sig: int = signal.SIGINT, times: int = 1):
    """Start ``python -m sim.run`` in its own session (a terminal's process group), send ``sig`` to the
    group once ``after`` appeared on stderr; (exit status, stderr)."""
    p = subprocess.Popen([sys.executable, "-m", "sim.run"] + argv, cwd=ROOT, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, start_new_session=True)
    seen = b""
    try:
        while after not in seen:
            chunk = os.read(p.stderr.fileno(), 4096)
            assert chunk, seen.decode()[-2000:]
            seen += chunk
        for _ in range(times):
            os.killpg(p.pid, sig)
        rest = p.communicate(timeout=240)[1]
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    return p.returncode, (seen + rest).decode()


@pytest.mark.timeout(300)
@pytest.mark.parametrize("sig, times, status", [(signal.SIGINT, 1, 130), (signal.SIGINT, 2, 130),
                                                (signal.SIGTERM, 1, 143)])
def test_a_signal_during_the_flight_keeps_the_log_and_the_old_video(tmp_path, sig, times, status):
    video, log = tmp_path / "v.mp4", tmp_path / "v.json"
    video.write_bytes(b"the old video")
    log.write_text("the old log")
    code, err = _signalled(tmp_path, ["--world", "static", "--seed", "3", "--record", str(video), "--size",
                                      "160x128", "--max-time", "30"], b"s sim", sig, times)
    last = err.strip().splitlines()[-1]
    assert code == status, err[-2000:]
    assert last.startswith(f"interrupted ({signal.Signals(sig).name}) at t = ") and "Traceback" not in err
    data = json.loads((tmp_path / "v.partial.json").read_text())
    assert data["result"]["outcome"] == "interrupted" and 0 < data["result"]["flight_time"] < 30
    assert video.read_bytes() == b"the old video" and log.read_text() == "the old log"
    assert (tmp_path / "v.partial.mp4").stat().st_size > 1000 and "v.partial.mp4" in last


@pytest.mark.timeout(120)
def test_a_signal_during_the_set_up_writes_nothing(tmp_path):
    code, err = _signalled(tmp_path, ["--world", "static", "--no-video", "--log", str(tmp_path / "v.json")],
                           b"preparing")
    assert code == 130 and "Traceback" not in err
    assert err.strip().splitlines()[-1].endswith("during the set-up: nothing was flown and nothing written")
    assert not (tmp_path / "v.json").exists()


@pytest.mark.timeout(120)
@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("argv", [["--world", "static", "--no-video", "--quiet", "--max-time", "1"],
                                  ["--help-planner"]])
def test_stdout_on_dev_full_is_one_line_and_status_74(tmp_path, argv):
    log = tmp_path / "v.json"
    with open("/dev/full", "w") as full:
        r = subprocess.run([sys.executable, "-m", "sim.run"] + argv + (["--log", str(log)] if "--world" in argv
                                                                      else []),
                           cwd=ROOT, stdout=full, stderr=subprocess.PIPE, text=True, timeout=110)
    lines = [x for x in r.stderr.strip().splitlines() if not x.startswith("pybullet build time")]
    assert r.returncode == run.STDOUT_LOST == 74 and len(lines) == 1, r.stderr
    assert lines[0].startswith("error: standard output cannot be written")
    assert log.exists() == ("--world" in argv)
