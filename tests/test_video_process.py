"""The video process draws the frames the in-process recorder draws, and fails loudly."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
import textwrap
import time

import imageio.v3 as iio
import numpy as np
import pytest

from sim.flight import Mission
from sim.video.process import VideoProcess, VideoProcessError, _dump_spec
from sim.video.replay import RawFrameSink, VehicleLook
from worlds import load
from worlds.scenario import draw

SIZE = (160, 128)  # (W, H); frames are H x (W + H)


def _read(path) -> np.ndarray:
    return iio.imread(path, plugin="pyav") if importlib.util.find_spec("av") else iio.imread(path)


def _raw(path) -> np.ndarray:
    w, h = SIZE
    return np.fromfile(path, np.uint8).reshape(-1, h, w + h, 3)


def _video_process(m: Mission, path, sink=None) -> VideoProcess:
    look = VehicleLook.of(m.vehicle, (m.spec.start[0], m.spec.start[1], m.altitude))
    return VideoProcess(m.spec, path, m.grid_frame, look, fps=m.fps, size=SIZE, sink=sink)


def test_spec_crosses_the_process_boundary():
    import pickle

    spec = draw(load("battlefield"), 5)
    assert pickle.loads(_dump_spec(spec)) == spec


# The in-process reference runs in a fresh interpreter: PyBullet's EGL plugin
# draws differently once a process has loaded and unloaded it before (the
# sky turns white), and pytest's process has built many clients by now.
_COMPARE = """
import sys, numpy as np
from sim.flight import Mission
from sim.video.process import VideoProcess
from sim.video.replay import RawFrameSink, VehicleLook
from worlds import load
world, seconds, size, egl, tmp = sys.argv[1], float(sys.argv[2]), (160, 128), eval(sys.argv[3]), sys.argv[4]
m = Mission(load(world), seed=7, frames=True, size=size, egl=egl)   # frames=True: the in-process FrameMaker
look = VehicleLook.of(m.vehicle, (m.spec.start[0], m.spec.start[1], m.altitude))
m.video.recorder = VideoProcess(m.spec, tmp + "/v.mp4", m.grid_frame, look, fps=m.fps, size=size, egl=egl,
                          sink=RawFrameSink(tmp + "/process.rgb"))
send, ref = m.video.record, RawFrameSink(tmp + "/in_process.rgb")
def both(t, pos, vel, replans, flown):
    ref(m.render_frame(t, replans, flown))
    send(t, pos, vel, replans, flown)
m.video.record = both
try:
    result, _ = m.run(seconds)
finally:
    m.close()
print("FRAMES", result.frames, m.video.frame_maker.backend, m.recorder.backend)
"""


@pytest.mark.parametrize("world, seconds, egl", [("battlefield", 3.0, None), ("popup", 2.0, False)])
def test_process_frames_equal_in_process_frames(tmp_path, world, seconds, egl):
    """A short flight: every raw frame of the video process equals the in-process one, pixel for pixel."""
    r = subprocess.run([sys.executable, "-c", _COMPARE, world, str(seconds), repr(egl), str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    n, backend_here, backend_there = re.search(r"FRAMES (\d+) (\w+) (\w+)", r.stdout).groups()
    assert backend_here == backend_there == ("tiny" if egl is False else backend_here)
    reference, got = _raw(tmp_path / "in_process.rgb"), _raw(tmp_path / "process.rgb")
    assert int(n) == reference.shape[0] == got.shape[0] >= int(seconds * 24) - 1
    assert reference.std() > 5
    for i, (a, b) in enumerate(zip(reference, got)):
        assert np.array_equal(a, b), f"frame {i} differs in {int((a != b).any(axis=2).sum())} pixels"
    assert _read(tmp_path / "v.mp4").shape[0] == int(n)
    assert not list(tmp_path.glob("*partial*")), "the partial file was not moved into place"


@pytest.mark.xfail(strict=True, reason=(
    "known: at 640x480 frames 2 and 3 of the battlefield (seed 7) differ in 1 and 3 pixels of the vehicle, "
    "by up to 6 grey levels; every later frame is identical (the full flight's MP4 differs in one 4x4 block "
    "of frame 3). The vehicle's pose as the flight's renderer draws it is not yet matched exactly there."))
def test_process_frames_equal_in_process_frames_full_size(tmp_path):
    r = subprocess.run([sys.executable, "-c", _COMPARE.replace("(160, 128)", "(640, 480)"), "battlefield", "0.2",
                        "None", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    h, w = 480, 640 + 480
    reference = np.fromfile(tmp_path / "in_process.rgb", np.uint8).reshape(-1, h, w, 3)
    got = np.fromfile(tmp_path / "process.rgb", np.uint8).reshape(-1, h, w, 3)
    assert reference.shape == got.shape and np.array_equal(reference, got)


def test_mission_records_through_the_process(tmp_path):
    out = tmp_path / "sub" / "flight.mp4"
    with Mission(load("static"), seed=3, record=out, size=SIZE) as m:
        assert m.recorder is not None and m.video.frame_maker is None
        result, _ = m.run(1.0)
    assert result.frames == m.recorder.frames == m.recorder.written >= 24
    assert np.isfinite(m.recorder.startup_seconds)
    assert _read(out).shape == (result.frames, SIZE[1], SIZE[0] + SIZE[1], 3)


def test_a_failing_render_process_raises_an_actionable_error(tmp_path):
    m = Mission(load("static"), seed=3, size=SIZE)
    (tmp_path / "v.mp4").write_bytes(b"an earlier video")
    try:
        vp = _video_process(m, tmp_path / "v.mp4")
        layers = (np.zeros(m.grid_frame.shape, bool), None)
        bad = np.zeros(m.grid_frame.shape + (2,), float)  # not an (r, c) map: the panel refuses it
        with pytest.raises(VideoProcessError, match="record=None") as failure:
            for i in range(200):
                vp.frame(i / 24, i / 24, (0, 0, 1), (0, 0, 0, 1), (1, 0, 0), (bad, None) if i else layers, None,
                         np.zeros((0, 3)), 0, "")
            vp.close()
        vp.close()  # idempotent after the failure
    finally:
        m.close()
    assert (tmp_path / "v.mp4").read_bytes() == b"an earlier video"  # never replaced by a cut-short video
    message, partial = str(failure.value), tmp_path / "v.partial.mp4"
    assert f"{tmp_path / 'v.mp4'} was left as it was" in message
    # The frames encoded before the failure (if any: the encoder may not have reached one) stay
    # in the partial file, and the message names the file they are in.
    assert vp.kept in (None, partial) and partial.exists() == (vp.kept is not None) == (str(partial) in message)


def test_killed_flight_leaves_a_finished_video(tmp_path):
    """The flight's process dies (os._exit): the frames it sent are drawn and encoded, the MP4 finished
    in its partial file, beside the earlier video it did not replace."""
    out = tmp_path / "killed.mp4"
    out.write_bytes(b"an earlier video")
    code = textwrap.dedent(f"""
        import os, time
        from sim.flight import Mission
        from worlds import load
        m = Mission(load("static"), seed=3, record={str(out)!r}, size={SIZE!r})
        m.run(1.0)
        print("SENT", m.recorder.frames, "PIDS", *(p.pid for p in m.recorder._processes), flush=True)
        os._exit(3)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=120, text=True)
    assert r.returncode == 3, r.stderr[-2000:]
    found = re.search(r"SENT (\d+) PIDS ([\d ]+)", r.stdout)
    sent, pids = int(found.group(1)), [int(v) for v in found.group(2).split()]
    for _ in range(300):  # the render processes read the end of their pipes, the encoder finishes
        alive = []
        for pid in pids:
            try:
                os.kill(pid, 0)
                alive.append(pid)
            except ProcessLookupError:
                pass
        if not alive:
            break
        time.sleep(0.1)
    else:
        pytest.fail(f"video processes {alive} of a killed flight did not end")
    assert _read(tmp_path / "killed.partial.mp4").shape[0] == sent  # every frame sent was drawn and encoded
    assert out.read_bytes() == b"an earlier video"  # a flight that did not finish replaces nothing


def test_bad_settings_raise_before_a_process_starts(tmp_path):
    m = Mission(load("static"), seed=3)
    try:
        look = VehicleLook.of(m.vehicle, (0.0, 0.0, 1.0))
        with pytest.raises(ValueError, match="mp4"):
            VideoProcess(m.spec, tmp_path / "v.avi", m.grid_frame, look)
        with pytest.raises(ValueError, match="queue_frames"):
            VideoProcess(m.spec, tmp_path / "v.mp4", m.grid_frame, look, queue_frames=0)
    finally:
        m.close()
