"""benchmarks.fig8 (the paper's Fig. 8): written by benchmarks.paper, the paper's changes, valid drawn paths."""

from __future__ import annotations

import json

import numpy as np
import pytest

from benchmarks import fig8, paper
from planning.changes import SHIFTS
from planning.grid import Grid, is_valid_path


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper_fig8")
    assert paper.main(["--quick", "--out", str(out), "--jobs", "1"]) == 0
    return out


def _grid(stage: dict) -> Grid:
    occ = np.array([[ch == "#" for ch in row] for row in stage["occupied"]], dtype=bool)
    return Grid(occ, corner_cutting=stage["corner_cutting"])


def test_the_paper_command_writes_fig8_beside_figs_7_and_9(quick_run):
    import matplotlib.image as mpimg

    for name in ("fig7.png", "fig8.png", "fig9.png", "fig8.json"):
        assert (quick_run / name).stat().st_size > 0, name
    img = mpimg.imread(quick_run / "fig8.png")
    assert img.ndim == 3 and img.shape[0] > 1000 and img.shape[1] > 500
    assert np.ptp(img[..., :3]) > 0.5
    assert "## Fig. 8" in (quick_run / "summary.md").read_text()


def test_every_drawn_path_is_valid_on_its_stage_grid(quick_run):
    data = json.loads((quick_run / "fig8.json").read_text())
    assert [s["label"] for s in data["stages"]] == ["a", "b", "c", "d"]
    for s in data["stages"]:
        g = _grid(s)
        goal = (g.shape[0] - 1, g.shape[1] - 1)
        assert set(s["paths"]) == {"pdaco", "aco", "pso", "rrt"}
        for method, path in s["paths"].items():
            assert path is not None, f"stage ({s['label']}): {method} drew no path"
            assert is_valid_path(g, path, (0, 0), goal), f"stage ({s['label']}): {method}'s path crosses its grid"
    for s in data["stages"][1:]:
        g = _grid(s)
        assert all(not g.is_free(tuple(c)) for c in s["added"]) and all(g.is_free(tuple(c)) for c in s["removed"])


def _shifted(prev: np.ndarray, direction: str) -> tuple[np.ndarray, np.ndarray]:
    """``prev`` moved one cell ``direction``, and the mask of the cells that came from ``prev``."""
    dr, dc = SHIFTS[direction]
    rows, cols = prev.shape
    out = np.zeros_like(prev)
    known = np.zeros_like(prev)
    out[max(dr, 0): rows + min(dr, 0), max(dc, 0): cols + min(dc, 0)] = \
        prev[max(-dr, 0): rows + min(-dr, 0), max(-dc, 0): cols + min(-dc, 0)]
    known[max(dr, 0): rows + min(dr, 0), max(dc, 0): cols + min(dc, 0)] = True
    return out, known


def test_the_stages_follow_the_papers_sequence():
    seq = fig8.stages(seed=0, n=20)
    assert [s.label for s in seq] == ["a", "b", "c", "d"]
    for prev, s, (_, direction, event) in zip(seq, seq[1:], fig8.CHANGES):
        moved, known = _shifted(prev.grid.occupied, direction)
        occ = s.grid.occupied.copy()
        if event == "appears":
            assert s.added and not s.removed and all(occ[c] for c in s.added)
            for c in s.added:
                occ[c] = moved[c]  # undo the new obstacle
        else:
            assert s.removed and not s.added and not any(occ[c] for c in s.removed)
            for c in s.removed:
                occ[c] = moved[c]
        keep = known.copy()
        keep[0, 0] = keep[-1, -1] = False  # start and goal are kept free
        assert np.array_equal(occ[keep], moved[keep]), f"({s.label}) is not ({prev.label}) moved {direction}"
        assert np.isfinite(s.optimum)


def test_the_figure_is_deterministic_in_its_seed():
    a = fig8.plan(fig8.stages(seed=3, n=12), iterations=4, seed=3)
    b = fig8.plan(fig8.stages(seed=3, n=12), iterations=4, seed=3)
    assert fig8.to_json(a, 3, 4) == fig8.to_json(b, 3, 4)
    assert fig8.check(a) == []


def test_check_finds_a_path_through_the_new_obstacle():
    from planning.search import astar

    seq = fig8.plan(fig8.stages(seed=0, n=20), iterations=3, seed=0)
    assert fig8.check(seq) == []
    s = next(s for s in seq if s.added)
    occ = s.grid.occupied.copy()
    for c in s.added:
        occ[c] = False
    before = s.grid.with_occupied(occ)  # the shifted field before the obstacle came
    path, _ = astar(before, (0, 0), (19, 19))  # the obstacle was laid across this path
    assert is_valid_path(before, path, (0, 0), (19, 19))
    s.paths["pdaco"] = path
    assert [line for line in fig8.check(seq) if "pdaco" in line] == [f"stage ({s.label}): pdaco's path is not valid on its grid"]


@pytest.mark.parametrize("argv", [["--size", "3"], ["--iterations", "0"], ["--bogus"], ["--seed", "x"]])
def test_bad_input_is_one_line_and_exit_2(argv, capsys):
    assert fig8.main(argv) == 2
    err = capsys.readouterr().err
    assert err.strip() and len(err.strip().splitlines()) == 1
