"""Figures of a simulated run in the style of the paper's Figs. 6 and 8."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from scipy.spatial.transform import Rotation

from aerotow.io import atomic_write
from aerotow.model.pose import euler_from_quaternion
from aerotow.sim import columns as col
from aerotow.sim.log import column, read_parquet


def plot_run(log_path: str | Path, path: str | Path, title: str = "") -> Path:
    """Payload pose against its command, payload errors, robot control errors and tensions."""
    table = read_parquet(log_path)

    def cols(names: list[str]) -> np.ndarray:
        return np.stack([column(table, c) for c in names], axis=1)

    n = col.robot_count(table.column_names)
    time = column(table, "t")
    pos = cols(col.PAYLOAD_POSITION)
    ref = cols(col.PAYLOAD_REF_POSITION)
    quat, quat_ref = cols(col.PAYLOAD_QUATERNION), cols(col.PAYLOAD_REF_QUATERNION)
    ang, ang_ref = euler_from_quaternion(quat), euler_from_quaternion(quat_ref)
    fig = Figure(figsize=(11, 9), dpi=100)
    axes = fig.subplots(3, 2, sharex=True)
    for k, name in enumerate("xyz"):
        (line,) = axes[0, 0].plot(time, pos[:, k], lw=1.2, label=name)
        axes[0, 0].plot(time, ref[:, k], "--", lw=1.0, color=line.get_color())
    axes[0, 0].set_ylabel("payload position (m)")
    axes[0, 0].legend(fontsize=8, ncol=3)
    for k, name in enumerate(("roll", "pitch", "yaw")):
        (line,) = axes[0, 1].plot(time, ang[:, k], lw=1.2, label=name)
        axes[0, 1].plot(time, ang_ref[:, k], "--", lw=1.0, color=line.get_color())
    axes[0, 1].set_ylabel("payload angles (rad)")
    axes[0, 1].legend(fontsize=8, ncol=3)
    axes[1, 0].plot(time, np.linalg.norm(pos - ref, axis=1), color="black", lw=1.0)
    axes[1, 0].set_ylabel("payload position error (m)")
    rot_err = (
        Rotation.from_quat(quat[:, [1, 2, 3, 0]])
        * Rotation.from_quat(quat_ref[:, [1, 2, 3, 0]]).inv()
    ).magnitude()
    axes[1, 1].plot(time, rot_err, color="black", lw=1.0)
    axes[1, 1].set_ylabel("payload orientation error (rad)")
    for i in range(n):
        q, qr = cols(col.robot_position(i)), cols(col.robot_reference(i))
        axes[2, 0].plot(time, np.linalg.norm(q - qr, axis=1), lw=1.0, label=f"robot {i}")
        axes[2, 1].plot(time, column(table, col.tension(i)), lw=1.0, label=f"cable {i}")
    axes[2, 0].set_ylabel("robot control error (m)")
    axes[2, 0].legend(fontsize=8)
    axes[2, 1].set_ylabel("tension (N)")
    axes[2, 1].legend(fontsize=8)
    for ax in axes[2]:
        ax.set_xlabel("t (s)")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    fig.suptitle(title or "simulated run (dashed: commanded)", fontsize=11)
    # fixed margins: tight_layout measures every label and costs as much as drawing the figure
    fig.subplots_adjust(left=0.07, right=0.985, bottom=0.06, top=0.94, wspace=0.2, hspace=0.12)
    return atomic_write(Path(path), lambda f: fig.savefig(f, format="png"))
