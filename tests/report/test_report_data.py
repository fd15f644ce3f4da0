"""Data extraction: bag round trip, flag alignment, heat-map binning, box times, traces."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from irl_trainer.report import document as doc
from irl_trainer.report import series
from irl_trainer.report.episodes import Episode, RobotTrack, read_episodes
from irl_trainer.report.runs import ReportError

from .tinyloop import expert_bag, simulate_demos


@pytest.fixture(scope="module")
def searching_bag(tmp_path_factory):
    """The demonstrator's searching bag, as the loop's expert input, and its episodes."""
    eps, cfg = simulate_demos("searching")
    path = expert_bag(tmp_path_factory.mktemp("bag") / "s", "searching")
    return path, eps, cfg


def test_bag_round_trip_keeps_poses_light_flags_and_times(searching_bag) -> None:
    path, eps, cfg = searching_bag
    episodes = read_episodes(path, "searching")
    assert [e.index for e in episodes] == [0, 1]
    for e, ep in zip(episodes, eps):
        np.testing.assert_allclose(e.description["boxes"], ep.boxes)
        assert e.duration_s == pytest.approx(cfg.episode_steps * cfg.control_period)
        for r, track in enumerate(e.tracks):
            assert track.name == f"epuck_{r}"
            np.testing.assert_allclose(track.poses[:, :2], ep.poses[:, r, :2], atol=1e-9)
            np.testing.assert_allclose(np.cos(track.poses[:, 2] - ep.poses[:, r, 2]), 1.0, atol=1e-9)
            np.testing.assert_allclose(track.raw_light, ep.raw_light[:, r], atol=1e-3)
            np.testing.assert_array_equal(track.flags, ep.flags[:, r])
            np.testing.assert_allclose(track.times_s, np.arange(len(ep.poses)) * cfg.control_period,
                                       atol=1e-9)
    found = sum(int(ep.flags.sum()) for ep in eps)
    assert sum(len(t) for t in series.box_times(episodes)) == found


def test_wrong_task_is_refused(searching_bag) -> None:
    with pytest.raises(ReportError, match=r"is a searching bag, expected navigation"):
        read_episodes(searching_bag[0], "navigation")


def _track(name: str, flags: list[bool], period: float = 0.5) -> RobotTrack:
    n = len(flags)
    poses = np.zeros((n, 3))
    poses[:, 0] = np.linspace(-1, 0.5, n)
    return RobotTrack(name, np.arange(n) * period, poses, None, np.array(flags))


def _episode(index: int, tracks: list[RobotTrack], task: str = "navigation", steps: int = 4) -> Episode:
    desc = {"task": task, "robots": ["epuck_0", "epuck_1"], "boxes": [], "episode": index,
            "goal": {"center": [1.0, 1.0], "radius": 0.25}, "control_period": 0.5,
            "episode_steps": steps}
    return Episode(Path("x"), index, desc, tracks)


def test_box_times_and_kth_box_means() -> None:
    e0 = _episode(0, [_track("epuck_0", [True, True, False, False, True]),
                      _track("epuck_1", [False, False, True, False, False])])
    e1 = _episode(1, [_track("epuck_0", [False, False, False, True, False])])
    times = series.box_times([e0, e1])
    # the reset state's flag (index 0) never counts as a find
    np.testing.assert_allclose(times[0], [0.5, 1.0, 2.0])
    np.testing.assert_allclose(times[1], [1.5])
    mean, reached = series.kth_box_times(times, 4)
    np.testing.assert_allclose(mean[:3], [1.0, 1.0, 2.0])
    assert np.isnan(mean[3]) and reached.tolist() == [2, 1, 1, 0]
    np.testing.assert_allclose(series.mean_cumulative(times, np.array([0.0, 1.0, 2.0])),
                               [0.0, 1.0, 2.0])


def test_reward_trace_concatenates_episodes_with_boundaries() -> None:
    eps = [_episode(i, [_track("epuck_0", [False] * 5), _track("epuck_1", [False] * 5)])
           for i in range(4)]
    tr = series.reward_trace("navigation", eps, lambda r: r[:, 1], lambda r: -r[:, 1], robot=1,
                             count=3)
    assert tr.robot == "epuck_1" and tr.episodes == [0, 1, 2]
    assert tr.boundaries_s == pytest.approx([2.0, 4.0])
    assert len(tr.times_s) == 3 * 4 and tr.times_s[4] == pytest.approx(2.5)
    np.testing.assert_allclose(tr.learned, -tr.true)
    with pytest.raises(ReportError, match="robot index 5"):
        series.reward_trace("navigation", eps, lambda r: r[:, 1], lambda r: r[:, 1], robot=5)


def test_heat_grid_means_per_cell_of_the_t_values() -> None:
    # searching rows [b0_prev, b0, b7_prev, b7, flag]; cells by (b0_t, b7_t)
    rows = np.array([[0.0, 0.1, 0.0, 0.1, 0], [0.5, 0.2, 0.0, 0.3, 0],
                     [0.0, 0.9, 0.0, 0.95, 1], [0.2, 1.0, 0.1, 1.0, 0]], dtype=np.float32)
    g = series.heat_grid("searching", rows, lambda r: r[:, 0], lambda r: 2 * r[:, 0] + 1, bins=2)
    # cell (x bin 0, y bin 0) holds rows 0 and 1; cell (1, 1) rows 2 and 3
    assert g.counts.tolist() == [[2, 0], [0, 2]]
    assert g.true[0, 0] == pytest.approx(0.25) and g.true[1, 1] == pytest.approx(0.1)
    assert g.learned[0, 0] == pytest.approx(1.5)
    assert np.isnan(g.true[0, 1]) and np.isnan(g.learned[1, 0])
    assert g.cell_pearson == pytest.approx(1.0)
    nav = series.heat_grid("navigation", np.array([[0, 0.5, 0.5, 0.5, 0]], np.float32),
                           lambda r: r[:, 1], lambda r: r[:, 1], bins=4)
    assert nav.x_edges[-1] == pytest.approx(3.0) and nav.y_edges[0] == pytest.approx(-np.pi)
    assert nav.counts[2, 2] == 1           # D = 1.5 m, theta = 0 rad


def test_minmax() -> None:
    np.testing.assert_allclose(series.minmax(np.array([2.0, 4.0, 3.0])), [0.0, 1.0, 0.5])
    np.testing.assert_allclose(series.minmax(np.array([7.0, 7.0])), [0.0, 0.0])


def test_document_escapes_markdown_and_html() -> None:
    blocks = [doc.Heading(2, "a <b>"), doc.Table(["x|y", "z"], [["1", "<2>"]]),
              doc.Image("f.png", "alt", "see `code`")]
    md = doc.to_markdown(blocks)
    assert "| x\\|y | z |" in md and "![alt](f.png)" in md
    html = doc.to_html(blocks, "t")
    assert "&lt;b&gt;" in html and "<td>&lt;2&gt;</td>" in html and "<code>code</code>" in html
    assert doc.fmt(float("nan")) == "-" and doc.fmt(0.12345) == "0.123" and doc.fmt(None) == "-"


def test_inside_fraction_holds_each_flag_until_the_next_step() -> None:
    e = _episode(0, [_track("epuck_0", [False, True, True, False, False]),
                     _track("epuck_1", [False, False, True, True, True])])
    grid = np.array([0.0, 0.5, 0.75, 1.0, 1.5, 2.0])
    np.testing.assert_allclose(series.inside_fraction([e], grid)[0], [0, 0.5, 0.5, 1.0, 0.5, 0.5])
