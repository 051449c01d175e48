"""The Gymnasium agent that steers straight at the goal, with the shield under it: contact is what is measured.

Each episode flies ``pdaco/<World>-v0`` with ``safety=True``; every step the
agent commands full speed toward the goal (``obs["goal"]``), through whatever
stands between. Arrival is not asked of it (a wall between it and the goal
holds it until the time limit); a collision is the shield's failure. One JSON
line per episode goes to ``--out`` (world, seed, outcome, flight time, the
share of steps the shield overrode the agent, and the reason), written as it
ends, so a stopped run keeps what it flew and skips it when run again.

    python -m benchmarks.straight_agent --worlds static battlefield convoy popup --seeds 41200-41274 \\
        --out results/straight_agent.jsonl

Exit status: 0 done, 2 bad input, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from benchmarks.runner.cli import parse_seeds
from benchmarks.runner.errors import RunnerError

#: The environment id of each shipped world.
IDS = {"static": "pdaco/Static-v0", "battlefield": "pdaco/Battlefield-v0", "convoy": "pdaco/Convoy-v0",
       "popup": "pdaco/Popup-v0"}


def _seeds(text: str) -> tuple[int, ...]:
    """The arena's seed syntax (benchmarks/runner/cli.py): ``N`` (0..N-1), ``A-B`` (inclusive), ``a,b,c``."""
    try:
        return parse_seeds(text)
    except RunnerError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def episode(world: str, seed: int, dropout: float = 0.1) -> dict:
    """One episode of the straight-at-the-goal agent on ``world`` with scenario ``seed``: its record."""
    import gymnasium as gym

    import sim.env  # noqa: F401  (registers the ids)

    env = gym.make(IDS[world], safety=True, dropout=dropout)
    try:
        obs, info = env.reset(seed=seed)
        done, steps, overridden = False, 0, 0
        while not done:
            g = obs["goal"]
            obs, _, term, trunc, info = env.step((g / max(float(np.linalg.norm(g)), 1e-9)).astype(np.float32))
            overridden += bool(info.get("evading"))
            steps += 1
            done = term or trunc
    finally:
        env.close()
    return dict(world=world, seed=seed, dropout=dropout, outcome=info.get("outcome"), t=round(float(info["t"]), 3),
                share=round(overridden / max(steps, 1), 4), reason=info.get("reason", ""))


def _done(out: Path) -> set[tuple[str, int, float]]:
    """The (world, seed, dropout) episodes ``out`` already holds."""
    if not out.exists():
        return set()
    have = set()
    with out.open() as f:
        for line in f:
            try:
                d = json.loads(line)
                have.add((d["world"], int(d["seed"]), float(d["dropout"])))
            except (ValueError, KeyError, TypeError):
                continue  # a line cut short by a stop: flown again
    return have


def main(argv: Sequence[str] | None = None) -> int:
    """CLI (see the module docstring)."""
    p = argparse.ArgumentParser(prog="python -m benchmarks.straight_agent", description=__doc__.split("\n")[0])
    p.add_argument("--worlds", nargs="+", default=list(IDS), choices=list(IDS))
    p.add_argument("--seeds", type=_seeds, default=_seeds("10"), help="N (0..N-1), A-B (inclusive) or a,b,c")
    p.add_argument("--dropout", type=float, default=0.1, help="fraction of sensor rays lost, in [0, 1)")
    p.add_argument("--out", type=Path, required=True, help="JSON-lines file, appended to")
    args = p.parse_args(argv)
    if not 0.0 <= args.dropout < 1.0:
        p.error(f"--dropout must be in [0, 1), got {args.dropout}")
    if args.out.exists() and not args.out.is_file():
        p.error(f"--out {args.out} exists and is not a regular file")
    if not args.out.parent.is_dir():
        p.error(f"--out's folder {args.out.parent} does not exist")
    have = _done(args.out)
    try:
        with args.out.open("a") as f:
            for world in args.worlds:
                for seed in args.seeds:
                    if (world, seed, args.dropout) in have:
                        continue
                    f.write(json.dumps(episode(world, seed, args.dropout)) + "\n")
                    f.flush()
    except KeyboardInterrupt:
        print(f"interrupted: the finished episodes are in {args.out}; run the same command to go on", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
