"""Renderer: frames (deterministic, sensitive to deflection and hub angle), animation files, env render."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from PIL import Image

import rotbeam_env  # noqa: F401  (registers the environments)
from rotbeam_env.envs import render
from rotbeam_env.envs.render import BEAM_COLOR, MAGNIFY, Renderer
from rotbeam_env.fem import assembly

ENV_ID = "rotbeam_env/SlewFlexible-v0"


@pytest.fixture(scope="module")
def plant():
    env = gym.make(ENV_ID)
    u = env.unwrapped
    yield u.config, u.core.plant.model
    env.close()


@pytest.fixture(scope="module")
def renderer(plant):
    r = Renderer(*plant)
    yield r
    r.close()


def state(model, t=0.0, psi=0.0, target=0.3, tip=0.0):
    """A trace entry whose lateral deflection is v(x) = tip (x/L)^2 (u = 0, theta = v')."""
    q = np.zeros(model.n)
    X = np.linspace(0.0, model.length, model.n_elem + 1)
    for i, x in enumerate(X):
        for dof, val in ((assembly.V, tip * (x / model.length) ** 2), (assembly.THETA, 2 * tip * x / model.length**2)):
            try:
                q[model.index(i, dof)] = val
            except ValueError:  # constrained (rigid hub)
                pass
    return {"t": t, "psi": psi, "target": target, "q": q, "T0": 1.5}


def beam_pixels(frame, tol=40):
    rgb = np.array([int(BEAM_COLOR[k : k + 2], 16) for k in (1, 3, 5)])
    mask = np.abs(frame.astype(int) - rgb).max(-1) < tol
    rows, cols = np.nonzero(mask)
    assert rows.size > 50, "no beam drawn"
    return rows.mean(), cols.mean()


def test_frame_is_rgb_uint8_and_deterministic(plant, renderer):
    _, model = plant
    trace = [state(model, t=0.1 * k, psi=0.05 * k, tip=0.002 * k) for k in range(5)]
    a = renderer.frame(trace)
    renderer.frame([state(model, psi=1.0, tip=0.03)])  # something else in between
    b = renderer.frame([dict(s) for s in trace])
    assert a.dtype == np.uint8 and a.ndim == 3 and a.shape[2] == 3 and a.shape[0] > 100 and a.shape[1] > 100
    assert np.array_equal(a, b)
    c = Renderer(*plant).frame(trace)  # a fresh renderer draws the same picture
    assert np.array_equal(a, c)


def test_frame_changes_with_deflection_and_hub_angle(plant, renderer):
    _, model = plant
    rest = renderer.frame([state(model)])
    bent = renderer.frame([state(model, tip=0.01 * model.length)])
    turned = renderer.frame([state(model, psi=0.2)])
    assert not np.array_equal(rest, bent)
    assert not np.array_equal(rest, turned)
    # a 1 % tip deflection moves the drawn tip by MAGNIFY %: the beam's pixel centroid moves visibly
    r0, r1 = beam_pixels(rest)[0], beam_pixels(bent)[0]
    assert MAGNIFY == 10
    assert r0 - r1 > 3  # v > 0 at psi = 0 points up (smaller row index)


def test_beam_pixels_follow_the_hub(plant, renderer):
    _, model = plant
    H, W, _ = renderer.frame([state(model)]).shape
    r0, c0 = beam_pixels(renderer.frame([state(model, psi=0.0)]))
    r1, c1 = beam_pixels(renderer.frame([state(model, psi=math.pi / 2)]))
    assert c0 > 0.6 * W and abs(r0 - H / 2) < 0.2 * H  # right half, near the horizontal
    assert r1 < 0.4 * H and abs(c1 - W / 2) < 0.2 * W  # top half, near the vertical
    r2, c2 = beam_pixels(renderer.frame([state(model, psi=math.pi)]))
    assert c2 < 0.4 * W


def test_clamping_angle_turns_the_beam_counter_clockwise(plant, renderer):
    """Root on the hub rim at (R0, 0), axis turned by alpha (docs/model.md): the tip rises with alpha > 0."""
    _, model = plant
    s = state(model)
    p0 = renderer.positions(0.0, s["q"], alpha=0.0)
    p1 = renderer.positions(0.0, s["q"], alpha=0.3)
    R0, L = model.hub_radius, model.length
    np.testing.assert_allclose(p0[0], [R0, 0.0], atol=1e-12)
    np.testing.assert_allclose(p1[0], [R0, 0.0], atol=1e-12)
    np.testing.assert_allclose(p1[-1], [R0 + L * math.cos(0.3), L * math.sin(0.3)], atol=1e-12)
    a = renderer.frame([dict(s, alpha=0.0)])
    b = renderer.frame([dict(s, alpha=0.3)])
    assert beam_pixels(b)[0] < beam_pixels(a)[0] - 5


def test_save_gif_has_one_frame_per_state(plant, renderer, tmp_path):
    _, model = plant
    trace = [state(model, t=0.02 * k, psi=0.01 * k, tip=0.001 * math.sin(k)) for k in range(12)]
    out = renderer.save(trace, tmp_path / "sub" / "anim.gif", fps=25)
    assert out == tmp_path / "sub" / "anim.gif"
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == len(trace)
        im.seek(len(trace) - 1)
        assert im.size[0] > 100
    assert [p.name for p in out.parent.iterdir()] == ["anim.gif"]  # no temporary left


def test_save_rejects_unknown_suffix_and_mp4_without_ffmpeg(plant, renderer, tmp_path, monkeypatch):
    _, model = plant
    trace = [state(model)]
    with pytest.raises(ValueError, match="suffix"):
        renderer.save(trace, tmp_path / "a.avi", fps=10)
    monkeypatch.setattr(render, "_ffmpeg", lambda: None)
    with pytest.raises(RuntimeError, match="ffmpeg"):
        renderer.save(trace, tmp_path / "a.mp4", fps=10)
    assert not any(tmp_path.iterdir())


def test_save_mp4_has_a_frame_per_state(plant, renderer, tmp_path):
    """An .mp4 through ffmpeg (on PATH, or imageio-ffmpeg's, a test dependency): one frame per
    state of the trace, read back by ffmpeg itself, and no temporary left."""
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    if render._ffmpeg() is None:
        pytest.skip("no ffmpeg")
    _, model = plant
    trace = [state(model, t=0.04 * i) for i in range(12)]
    out = renderer.save(trace, tmp_path / "anim.mp4", fps=25)
    frames, secs = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert frames == len(trace)
    assert secs == pytest.approx(len(trace) / 25, abs=0.05)
    assert [p.name for p in tmp_path.iterdir()] == ["anim.mp4"]


def test_show_on_agg_warns_once(plant):
    import matplotlib

    if matplotlib.get_backend().lower() != "agg":
        pytest.skip("an interactive backend is active")
    r = Renderer(*plant)
    f = r.frame([])
    with pytest.warns(RuntimeWarning, match="backend"):
        r.show(f)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r.show(f)
    r.close()


def test_env_render_and_save_animation(tmp_path):
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=1)
    for _ in range(4):
        env.step(np.array([1.0], np.float32))
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8 and frame.shape[2] == 3
    out = env.unwrapped.save_animation(tmp_path / "ep.gif")
    with Image.open(out) as im:
        assert im.n_frames == 5  # reset + 4 steps
    env.close()


def test_vector_env_render():
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", render_mode="rgb_array")
    envs.reset(seed=2)
    envs.step(np.ones((2, 1), np.float32))
    frames = envs.render()
    assert len(frames) == 2 and all(f.dtype == np.uint8 and f.ndim == 3 for f in frames)
    envs.close()


def test_env_human_mode_is_harmless_headless():
    import matplotlib

    if matplotlib.get_backend().lower() != "agg":
        pytest.skip("an interactive backend is active")
    env = gym.make(ENV_ID, render_mode="human")
    with pytest.warns(RuntimeWarning, match="backend"):
        env.reset(seed=0)
    env.step(np.array([0.5], np.float32))
    assert env.render() is None
    env.close()


def test_env_human_mode_shows_each_step_in_one_window(monkeypatch):
    """With a window backend, render_mode='human' opens one window, shows in it after reset and
    after each step exactly the frame rgb_array gives, makes a new one if the user closed it, and
    closes it with the env (a recording backend stands in for a screen: tests/window_backend.py)."""
    from pathlib import Path

    import matplotlib.pyplot as plt

    monkeypatch.syspath_prepend(str(Path(__file__).parent))
    import window_backend

    old = plt.get_backend()
    plt.switch_backend("module://window_backend")
    try:
        window_backend.events.clear()
        human = gym.make(ENV_ID, render_mode="human")
        rgb = gym.make(ENV_ID, render_mode="rgb_array")
        human.reset(seed=4)
        rgb.reset(seed=4)

        def window():
            fig = human.unwrapped._renderer._window[0]
            assert plt.fignum_exists(fig.number)
            return fig, fig.axes[0].images[0].get_array()

        fig0, shown = window()
        np.testing.assert_array_equal(shown, rgb.render())
        for a in (0.8, -0.3, 1.0):
            human.step(np.array([a], np.float32))
            rgb.step(np.array([a], np.float32))
            fig, shown = window()
            assert fig is fig0  # updated in place, not a window per step
            np.testing.assert_array_equal(shown, rgb.render())
        assert window_backend.events.count("show") == 1 and window_backend.events.count("flush") == 4
        plt.close(fig0)  # the user closes the window: the next step opens another
        human.step(np.array([0.0], np.float32))
        fig1, _ = window()
        assert fig1 is not fig0 and window_backend.events.count("show") == 2
        human.close()
        assert not plt.fignum_exists(fig1.number)
        rgb.close()
    finally:
        plt.switch_backend(old)
