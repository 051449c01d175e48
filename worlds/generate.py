"""``python -m worlds.generate``: write generated town world files (worlds/town.py).

    python -m worlds.generate --seed 7 --out town.toml
    python -m worlds.generate --seeds 0-99 --set density=0.9 --set movers=4 --out towns/
    python -m worlds.generate --seeds 0-9 --settings hard.toml --metrics

``--seed N`` writes one file (``--out`` is a file); ``--seeds A-B`` writes
``town_<seed>.toml`` for every seed A..B into the folder ``--out``.
``--settings FILE.toml`` holds settings keys at its top level; ``--set
key=value`` (a TOML value; a bare word is a string) overrides them. Every
value is checked before any work, and so is every output path: a target that
exists must be a regular file (it is replaced, atomically: outputs/files.py's
checks and writes). ``--metrics`` prints the difficulty metrics of each world,
one row a seed.

Exit status: 0 done; 2 bad input (an unknown or out-of-range setting, a bad
seed range, an output path that cannot be written, settings no solvable town
can be drawn from), with one line on stderr; 1 when writing fails midway.
"""

from __future__ import annotations

import argparse
import re
import sys
import tomllib
from pathlib import Path
from typing import Any

from outputs.files import atomic_write_text, check_output_path
from worlds.difficulty import METRICS, measure
from worlds.spec import loads
from worlds.town import TownSettings, generate

#: Most seeds one call writes.
MAX_SEEDS = 100_000


class UsageError(ValueError):
    """A command line that cannot be run (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, status 2
        print(f"error: {message} (python -m worlds.generate --help)", file=sys.stderr)
        raise SystemExit(2)


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="python -m worlds.generate", description=__doc__.splitlines()[0],
                 formatter_class=argparse.RawDescriptionHelpFormatter)
    which = ap.add_mutually_exclusive_group(required=True)
    which.add_argument("--seed", type=int, help="one seed: --out is a file")
    which.add_argument("--seeds", help="seeds A-B (inclusive): --out is a folder of town_<seed>.toml")
    ap.add_argument("--settings", help="a TOML file of settings keys")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="one setting (repeatable)")
    ap.add_argument("--out", help="the file (--seed) or folder (--seeds) to write; optional with --metrics")
    ap.add_argument("--metrics", action="store_true", help="print the difficulty metrics of each world")
    return ap


def parse_seeds(seed: int | None, seeds: str | None) -> list[int]:
    """The seeds of ``--seed N`` or ``--seeds A-B`` (non-negative, A <= B, at most :data:`MAX_SEEDS`)."""
    if seeds is None:
        lo = hi = seed
    else:
        m = re.fullmatch(r"\s*(\d+)\s*-\s*(\d+)\s*", seeds)
        if not m:
            raise UsageError(f"--seeds {seeds!r} must be A-B, two non-negative integers")
        lo, hi = int(m.group(1)), int(m.group(2))
    if lo is None or lo < 0 or hi > 2**63 - 1 or lo > hi or hi - lo + 1 > MAX_SEEDS:
        raise UsageError(f"seeds {lo}-{hi} must satisfy 0 <= A <= B < 2**63 and B - A < {MAX_SEEDS}")
    return list(range(lo, hi + 1))


def _value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()  # a bare word: a string ('model')


def read_settings(path: str | None, pairs: list[str]) -> TownSettings:
    """Settings from a TOML file and ``key=value`` pairs (the pairs win), every value checked.

    Raises
    ------
    UsageError, WorldError
    """
    table: dict[str, Any] = {}
    if path is not None:
        try:
            table = tomllib.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
            raise UsageError(f"--settings {path}: cannot read it ({e})") from None
    for pair in pairs:
        k, eq, v = pair.partition("=")
        if not eq or not k.strip():
            raise UsageError(f"--set {pair!r} must be KEY=VALUE")
        table[k.strip()] = _value(v)
    return TownSettings.from_mapping(table, source="--settings/--set" if pairs else f"--settings {path}")


def targets(out: str | None, seeds: list[int], many: bool) -> list[Path | None]:
    """The path of each seed's file, checked before any work (None everywhere without ``--out``)."""
    if out is None:
        return [None] * len(seeds)
    if not out.strip():
        raise UsageError("--out is empty; give a file (--seed) or a folder (--seeds)")
    if not many:
        paths = [Path(out)]
    else:
        folder = Path(out)
        if folder.exists() and not folder.is_dir():
            raise UsageError(f"--out {folder} is not a folder; --seeds writes town_<seed>.toml into a folder")
        paths = [folder / f"town_{s}.toml" for s in seeds]
    try:
        return [check_output_path(p, "--out") for p in paths]
    except ValueError as e:
        raise UsageError(str(e)) from None


def _row(seed: int, m: dict[str, float]) -> str:
    return f"{seed:>8}  " + "  ".join(f"{m[k]:>13.4g}" for k in METRICS)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; the exit status (module docstring)."""
    args = _parser().parse_args(argv)
    try:
        seeds = parse_seeds(args.seed, args.seeds)
        if args.out is None and not args.metrics:
            raise UsageError("give --out (a file for --seed, a folder for --seeds) or --metrics")
        settings = read_settings(args.settings, args.set)
        paths = targets(args.out, seeds, args.seeds is not None)
        if args.metrics:
            print(f"{'seed':>8}  " + "  ".join(f"{k:>13}" for k in METRICS))
        for seed, path in zip(seeds, paths):
            text = generate(settings, seed)
            if args.metrics:
                print(_row(seed, measure(loads(text, source=f"town_{seed}.toml"))), flush=True)
            if path is not None:
                atomic_write_text(path, text, what="--out")
    except ValueError as e:  # a usage error, a world or town refused, an output path refused
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"error: writing failed: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
