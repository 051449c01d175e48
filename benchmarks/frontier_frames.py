"""A frontier failure looked at: the flight flown again, its last frame and what its log says.

The flight of a database row is flown again from its world file, planner and
seed (the same flight: every random choice is seeded; drawing a frame changes
nothing), and the page gets two frames, :data:`LOOK_BACK` seconds before its
end and at its end, beside what the log shows: the outcome, the replan
decisions and reasons of its last seconds, its evasions, how far from the goal
it ended.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from typing import Mapping, Sequence

Row = Mapping[str, str]
#: Seconds of the flight's end whose replans the note lists.
LAST_SECONDS = 5.0
#: Seconds before the end of the first of the two frames.
LOOK_BACK = 3.0


def look(row: Row, folder: Path, frame: bool) -> str:
    """One failure's note (markdown), and its frame written to ``folder`` when ``frame``."""
    import numpy as np

    import worlds
    from sim.flight import Flight, Mission

    spec = worlds.load(row["world_file"])
    opts = dict(planner=row["planner"], seed=int(row["seed"]), dropout=float(row["dropout"]), frames=frame,
                size=(640, 480), camera="overview")
    before = max(0.0, float(row["flight_time"]) - LOOK_BACK)
    images = []
    with Mission(spec, **opts) as m:
        flight = Flight(m)
        while not flight.step():
            if frame and not images and flight.t >= before:
                images.append(m.render_frame(flight.t, flight.log.replans, flight.writer.flown[::4]))
        res, log = flight.result()
        if frame:
            images.append(m.render_frame(float(log.t[-1]), log.replans, np.asarray(log.position)[::4]))
    t_end = float(log.t[-1])
    last = Counter(f"{r.reason}/{r.decision}" for r in log.replans if r.t >= t_end - LAST_SECONDS)
    evading = sum(((b if b is not None else t_end) - a) for a, b in log.evades)
    pos = np.asarray(log.position)[-1]
    to_goal = math.dist(pos[:2], spec.goal)
    same = "the same flight as the database's" if res.outcome == row["outcome"] else \
        f"flown again it ended {res.outcome} (the database has {row['outcome']}: not the same flight)"
    where = row["axis"] if row["axis"] == "base" else f"{row['axis']} = {float(row['level']):g}"
    lines = [f"### {row['planner']}: {where}, seed {row['seed']}, {row['outcome']}",
             f"- {res.reason}; {same}.",
             f"- Ended at ({pos[0]:.1f}, {pos[1]:.1f}) m, {to_goal:.1f} m from the goal, after {t_end:.1f} s; "
             f"least clearance {res.min_clearance:.3f} m ({res.min_clearance_to}).",
             f"- The shield flew {len(log.evades)} evasions, {evading:.1f} s in all; the last "
             f"{LAST_SECONDS:g} s of replans (reason/decision): "
             + (", ".join(f"{k} x{v}" for k, v in last.most_common()) or "none") + "."]
    if images:
        import imageio.v2 as imageio

        name = f"frontier_fail_{row['planner']}.png"
        imageio.imwrite(folder / name, np.concatenate(images, axis=0))  # before above, the end below
        lines.append(f"\n![{row['planner']}: {LOOK_BACK:g} s before the end (above) and the end (below)]({name})")
    return "\n".join(lines)


def failure_notes(rows: Sequence[Row], folder: Path, frames: int) -> str:
    """The notes of ``rows`` (each planner's first failure), the first ``frames`` with a frame."""
    if not rows:
        return "No planner failed a flight."
    return "\n\n".join(look(r, folder, i < frames) for i, r in enumerate(rows))
