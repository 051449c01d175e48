"""benchmarks.paper: --quick writes every file; tables and figures hold what they should."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks import paper
from benchmarks.progress import Progress


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert paper.main(["--quick", "--out", str(out), "--jobs", "1"]) == 0
    return out


def test_quick_writes_all_four_files(quick_run):
    for name in ("table1.md", "fig7.png", "fig9.png", "summary.md"):
        f = quick_run / name
        assert f.exists() and f.stat().st_size > 0, name


@pytest.mark.parametrize("name", ["fig7.png", "fig9.png"])
def test_figures_are_real_images(quick_run, name):
    import matplotlib.image as mpimg

    img = mpimg.imread(quick_run / name)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200
    assert np.ptp(img[..., :3]) > 0.5  # not all one colour


def test_table_has_every_method_and_size(quick_run):
    text = (quick_run / "table1.md").read_text()
    for label in ("PDACO", "ACO", "PSO", "Q-learning", "RRT", "A*"):
        assert f"| {label} |" in text
    for n in (10, 20, 50, 100):
        assert f"{n}x{n} ours" in text and f"{n}x{n} paper" in text
    assert "9192.7" in text and "174228.5" in text  # the paper's figures beside ours


def test_summary_has_periods_and_paired_test(quick_run):
    text = (quick_run / "summary.md").read_text()
    assert "Wilcoxon" in text and "PDACO" in text
    for n in paper.quick_config(2, 1).dynamic_sizes:
        assert f"{n}x{n}" in text


@pytest.mark.parametrize("argv", [["--seeds", "0"], ["--seeds", "x"], ["--bogus"], ["--jobs", "0"]])
def test_bad_input_is_one_line_and_exit_2(argv, capsys):
    assert paper.main(argv) == 2
    err = capsys.readouterr().err
    assert err.strip() and len(err.strip().splitlines()) == 1


def test_paired_handles_all_ties_and_drops_missing():
    s = paper.paired(np.array([1.0, 2.0, np.inf]), np.array([1.0, 2.0, 3.0]))
    assert (s["wins"], s["losses"], s["ties"], s["dropped"], s["p"]) == (0, 0, 2, 1, 1.0)
    s = paper.paired(np.arange(8.0), np.arange(8.0) + 1.0)
    assert s["wins"] == 8 and 0.0 < s["p"] < 0.05


def test_mean_ci():
    m, lo, hi, n = paper.mean_ci(np.array([1.0, 2.0, 3.0, np.inf]))
    assert n == 3 and m == 2.0 and lo < 2.0 < hi
    assert paper.mean_ci(np.array([np.inf]))[3] == 0


def test_progress_bar_writes_to_its_stream():
    import io

    buf = io.StringIO()
    with Progress(3, "x", stream=buf, min_interval=0.0) as bar:
        for _ in range(3):
            bar.update()
    assert "3/3" in buf.getvalue() and buf.getvalue().endswith("\n")
    with pytest.raises(ValueError):
        Progress(-1)
