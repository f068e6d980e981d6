"""A way to look at a run: a frame strip rendered offscreen from recorded simulator states.
Rendering needs an OpenGL context without a display: set ``MUJOCO_GL=egl`` (or ``osmesa``)
*before* MuJoCo is first imported (the ``hexcache experiment`` command does this when no display
is set). :func:`frame_strip` rebuilds the run's model (same config, same terrain), replays
recorded states (``Trial.record_frames``) and writes a grid of frames as one PNG. If no OpenGL
context can be made it raises :class:`~hexrun.errors.SimulationError` saying why."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from hexrun.atomic import atomic_path
from hexrun.errors import SimulationError
from hexsim.experiment.run.runner import Setup
from hexsim.world.sim import FLOOR_GEOM
from hexsim.world.terrain import Terrain, plate_geom_name


def frame_strip(setup: Setup, terrain: Terrain, frames: np.ndarray, path: Path, *,
                t_from: float, t_to: float, count: int = 8, title: str = "",
                size: tuple[int, int] = (360, 270)) -> Path:
    """Render ``count`` frames between ``t_from`` and ``t_to`` [s] into one PNG.

    Args:
        setup: the experiment's setup (config, robot, scenario).
        terrain: the run's ground (its plates are drawn orange).
        frames: (n, 1 + nqpos) recorded rows (t [s], qpos).
        path: PNG to write.
        t_from, t_to: time span to show [s, the run's clock].
        count: frames in the strip.
        title: figure title.
        size: (width, height) of one frame [px].

    Returns:
        ``path``.

    Raises:
        SimulationError: offscreen rendering is unavailable (no EGL/OSMesa context).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sim = setup.build_sim(terrain)
    m, d = sim.model, sim.data
    m.geom_rgba[m.geom(FLOOR_GEOM).id] = (0.35, 0.38, 0.42, 1.0)
    for i in range(len(terrain.plates)):
        m.geom_rgba[m.geom(plate_geom_name(i)).id] = (0.95, 0.6, 0.1, 1.0)
    m.vis.headlight.ambient[:] = 0.45
    m.vis.headlight.diffuse[:] = 0.6
    try:
        renderer = mujoco.Renderer(m, size[1], size[0])
    except Exception as exc:  # no OpenGL context (no EGL/OSMesa, or MUJOCO_GL unset)
        raise SimulationError(f"offscreen rendering is unavailable ({type(exc).__name__}: "
                              f"{exc}); try MUJOCO_GL=egl or MUJOCO_GL=osmesa") from exc
    t = frames[:, 0]
    picks = np.unique(np.searchsorted(t, np.linspace(t_from, t_to, count)).clip(0, len(t) - 1))
    # the camera frames the robot's own stance: twice its footprint's diameter away, aimed
    # half-way between the body and the ground
    tips = setup.robot.tips_nominal_in_body  # (L, 3) in B [m]
    reach = float(np.max(np.linalg.norm(tips[:, :2], axis=1)))
    below = np.array([0.0, 0.0, 0.5 * float(-np.min(tips[:, 2]))])
    cam = mujoco.MjvCamera()
    cam.distance, cam.elevation, cam.azimuth = 4.0 * reach, -20.0, 135.0
    images = []
    for i in picks:
        d.qpos[:] = frames[i, 1:]
        mujoco.mj_forward(m, d)
        cam.lookat[:] = sim.base_pos() - below
        renderer.update_scene(d, cam)
        images.append((float(t[i]), renderer.render().copy()))
    renderer.close()
    cols = min(4, len(images))
    rows = -(-len(images) // cols)
    fig, axs = plt.subplots(rows, cols, figsize=(cols * 3.0, rows * 2.4), squeeze=False)
    for ax in axs.flat:
        ax.axis("off")
    for ax, (ti, img) in zip(axs.flat, images, strict=False):
        ax.imshow(img)
        ax.set_title(f"t = {ti - t_from:+.2f} s", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    return path
