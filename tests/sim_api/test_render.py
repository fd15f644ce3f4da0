"""Renderer: image sizes, PNG and GIF output, frame counts, validation, and what gets drawn."""
from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.render import (ArenaFrame, ArenaRenderer, EpisodeRecorder, frame_from_description,
                              frame_from_world, gif_frame_indices,
                              render_episode_gif, render_frame, render_state, with_trails)
from epuck_sim.world import SwarmWorld

LIT_BOX_RGB = np.array([0xFF, 0x9F, 0x1C])


@pytest.fixture(scope="module")
def world() -> SwarmWorld:
    w = SwarmWorld(SimConfig(task="searching", num_robots=3, num_boxes=4), num_arenas=2, seed=0)
    for _ in range(5):
        w.step(np.full((2, 3), 0.2), np.zeros((2, 3)))
    return w


def test_render_state_size_and_png(world: SwarmWorld, tmp_path: Path) -> None:
    path = tmp_path / "sub" / "state.png"
    image = render_state(world, arena=1, path=path, width_px=800)
    assert image.dtype == np.uint8 and image.shape == (832, 800, 3)
    assert path.is_file()
    back = iio.imread(path)
    assert back.shape[:2] == image.shape[:2]
    np.testing.assert_array_equal(back[..., :3], image)


def test_renderer_size_property_matches_images(world: SwarmWorld) -> None:
    renderer = ArenaRenderer(width_px=500)
    image = renderer.draw(frame_from_world(world))
    assert image.shape[:2] == renderer.size
    renderer.close()


def test_arena_index_out_of_range(world: SwarmWorld) -> None:
    with pytest.raises(IndexError, match="arena index 2"):
        frame_from_world(world, arena=2)


def test_png_path_must_be_png(world: SwarmWorld, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"\.png"):
        render_state(world, path=tmp_path / "state.jpg")


def test_frame_from_world_copies_the_state(world: SwarmWorld) -> None:
    frame = frame_from_world(world, arena=0)
    assert frame.step == 5 and frame.time_s == pytest.approx(5 * 0.064)
    assert frame.names == ("epuck_0", "epuck_1", "epuck_2")
    assert frame.poses is not world.poses[0]
    np.testing.assert_array_equal(frame.poses, world.poses[0])


def _frame(collected: bool, **kw) -> ArenaFrame:
    return ArenaFrame(task="searching", poses=np.array([[-1.0, -1.0, 0.0]]), boxes=np.array([[0.5, 0.5]]),
                      box_collected=np.array([collected]), box_size=0.2, **kw)


def _count_color(image: np.ndarray, rgb: np.ndarray, tol: int = 6) -> int:
    return int(np.all(np.abs(image.astype(int) - rgb) <= tol, axis=-1).sum())


def test_lit_and_collected_boxes_look_different() -> None:
    lit = render_frame(_frame(False), width_px=400)
    done = render_frame(_frame(True), width_px=400)
    # The legend shows one lit-box swatch in both; only the lit frame adds the box itself.
    assert _count_color(lit, LIT_BOX_RGB) > _count_color(done, LIT_BOX_RGB) + 200


def test_sensor_rays_are_drawn_only_when_asked() -> None:
    frame = _frame(False, brightness=np.full((1, 8), 0.9))
    with_rays = render_frame(frame, width_px=400, show_sensors=True)
    without = render_frame(frame, width_px=400, show_sensors=False)
    assert with_rays.shape == without.shape
    assert not np.array_equal(with_rays, without)


@pytest.mark.parametrize("field,kwargs,message", [
    ("poses", {"poses": np.zeros((2, 2))}, "ArenaFrame.poses"),
    ("names", {"names": ("a",)}, "ArenaFrame.names"),
    ("box_collected", {"boxes": np.zeros((2, 2)), "box_collected": np.zeros(3, bool)}, "ArenaFrame.box_collected"),
    ("brightness", {"brightness": np.zeros((2, 7))}, "ArenaFrame.brightness"),
    ("poses-nan", {"poses": np.array([[0.0, np.nan, 0.0], [0, 0, 0]])}, "NaN"),
    ("trails", {"trails": np.zeros((3, 4, 2))}, "ArenaFrame.trails"),
])
def test_frame_validation_names_the_field(field: str, kwargs: dict, message: str) -> None:
    args = {"task": "navigation", "poses": np.zeros((2, 3)), **kwargs}
    with pytest.raises(ValueError, match=message):
        ArenaFrame(**args)


def test_trails_restart_at_an_episode_boundary() -> None:
    def at(step: int, x: float) -> ArenaFrame:
        return ArenaFrame(task="navigation", poses=np.array([[x, 0.0, 0.0]]), step=step)

    frames = with_trails([at(0, 0.0), at(1, 0.1), at(2, 0.2), at(0, -1.0), at(1, -0.9)])
    assert [f.trails.shape[1] for f in frames] == [1, 2, 3, 1, 2]
    np.testing.assert_allclose(frames[4].trails[0, :, 0], [-1.0, -0.9])


def test_gif_has_the_expected_frame_count(tmp_path: Path) -> None:
    cfg = SimConfig(task="navigation", num_robots=2, episode_steps=24)
    w = SwarmWorld(cfg, num_arenas=1, seed=3)
    recorder = EpisodeRecorder()
    recorder.capture(w)
    for _ in range(cfg.episode_steps):
        w.step(np.full((1, 2), 0.25), np.full((1, 2), 0.5))
        recorder.capture(w)
    assert len(recorder) == 25
    path = tmp_path / "episode.gif"
    written = recorder.save_gif(path, fps=10, every=4, width_px=300)
    expected = gif_frame_indices(25, 4)
    assert expected == [0, 4, 8, 12, 16, 20, 24]
    assert written == len(expected)
    frames = iio.imread(path, index=None)
    assert frames.shape[0] == len(expected)
    assert frames.shape[2] == 300


def test_gif_frame_indices_always_end_on_the_last_frame() -> None:
    assert gif_frame_indices(10, 4) == [0, 4, 8, 9]
    assert gif_frame_indices(1, 4) == [0]


def test_gif_from_ready_images_and_bad_arguments(tmp_path: Path) -> None:
    images = [np.full((20, 30, 3), v, np.uint8) for v in (0, 80, 160, 240)]
    assert render_episode_gif(images, tmp_path / "a.gif", fps=5) == 4
    assert iio.imread(tmp_path / "a.gif", index=None).shape[0] == 4
    with pytest.raises(ValueError, match="fps"):
        render_episode_gif(images, tmp_path / "b.gif", fps=0)
    with pytest.raises(ValueError, match=r"\.gif"):
        render_episode_gif(images, tmp_path / "b.mp4")
    with pytest.raises(ValueError, match="no frames"):
        render_episode_gif([], tmp_path / "c.gif")


def test_recorder_keeps_at_most_max_frames(world: SwarmWorld) -> None:
    recorder = EpisodeRecorder(arena=1, max_frames=3)
    for _ in range(5):
        recorder.capture(world)
    assert len(recorder) == 3


def test_frame_from_recorded_description_and_raw_light() -> None:
    desc = {"task": "searching", "num_robots": 2, "robots": ["epuck_0", "epuck_1"],
            "boxes": [[0.5, 0.5], [-0.5, 0.2]], "goal": {"center": [1.0, 1.0], "radius": 0.25},
            "seed": 0, "episode": 0, "control_period": 0.064, "episode_steps": 800}
    raw = np.full((2, 8), 4095)
    raw[0, 0] = 0  # fully bright
    frame = frame_from_description(desc, np.zeros((2, 3)), step=10, raw_light=raw,
                                   box_collected=np.array([True, False]))
    assert frame.time_s == pytest.approx(0.64) and frame.goal_center is None
    assert frame.brightness[0, 0] == 1.0 and frame.brightness[1].max() == 0.0
    image = render_frame(frame, width_px=300)
    assert image.shape == (312, 300, 3)
    with pytest.raises(KeyError, match="episode_steps"):
        frame_from_description({k: v for k, v in desc.items() if k != "episode_steps"}, np.zeros((2, 3)))
