"""Draw docs/img/frames_top_view.png: the robot from above at its nominal stance, from the
URDF and config alone (legs, hips, joints, B and L axes, the tip cuboids).

Run: ``python docs/figures/top_view.py [CONFIG] [OUT.png]`` (needs matplotlib).
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hexrun.config import load_config
from hexrun.model.robot import build_robot

ROOT = Path(__file__).resolve().parents[2]


def main(config_path: Path, out: Path) -> Path:
    robot = build_robot(load_config(config_path))
    model, c = robot.model, robot.cmap.constraints
    frames = model.leg_frames(robot.q_nominal)
    joints = frames.p[0] * 1000  # (L, J, 3) [mm] joint positions in B
    tips = frames.tips[0] * 1000  # (L, 3)
    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    hips = joints[:, 0, :2]
    order = np.argsort(np.arctan2(hips[:, 1], hips[:, 0]))
    body = np.vstack([hips[order], hips[order][:1]])
    ax.fill(body[:, 0], body[:, 1], color="0.85", zorder=0)
    ax.plot(body[:, 0], body[:, 1], "k-", lw=1)
    for leg, name in enumerate(model.leg_names):
        chain = np.vstack([joints[leg, :, :2], tips[leg, :2]])
        ax.plot(chain[:, 0], chain[:, 1], "-o", color="tab:blue", ms=3, lw=2)
        for half, style, label in ((c.inner_half, "g-", "d (M_stable)"),
                                   (c.outer_half, "r--", "D (M_constr)")):
            cx, cy = c.centres_in_local[leg, :2] * 1000
            hx, hy = half[:2] * 1000
            ax.plot([cx - hx, cx + hx, cx + hx, cx - hx, cx - hx],
                    [cy - hy, cy - hy, cy + hy, cy + hy, cy - hy], style, lw=1,
                    label=label if leg == 0 else None)
        away = tips[leg, :2] / np.linalg.norm(tips[leg, :2])  # from the body outwards
        ax.annotate(name, tips[leg, :2], xytext=tuple(30 * away), textcoords="offset points",
                    ha="center", va="center", fontsize=11, fontweight="bold")
        ax.annotate("hip", hips[leg], xytext=(0, -10), textcoords="offset points",
                    ha="center", fontsize=7, color="0.3")
    reach = 0.8 * np.abs(hips).max()
    for vec, label in (((1, 0), "x_B = x_L (forward)"), ((0, 1), "y_B = y_L (left)")):
        ax.annotate("", xy=(reach * vec[0], reach * vec[1]), xytext=(0, 0),
                    arrowprops={"arrowstyle": "->", "lw": 2, "color": "k"})
        ax.text(reach * vec[0] + 4, reach * vec[1] + 4, label, fontsize=8)
    ax.plot(0, 0, "ko", ms=5)
    ax.text(4, -14, "B: z up (out of the page)", fontsize=8)
    ax.set(aspect="equal", xlabel="x [mm]", ylabel="y [mm]",
           title=f"{Path(config_path).name}: top view at the nominal stance")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


if __name__ == "__main__":
    config = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "configs" / "phantomx_tripod.toml"
    default_out = ROOT / "docs" / "img" / "frames_top_view.png"
    target = Path(sys.argv[2]) if len(sys.argv) > 2 else default_out
    print(main(config, target))
