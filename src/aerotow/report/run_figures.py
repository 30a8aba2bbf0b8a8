"""Figures of a simulated run in the style of the paper's Figs. 6 and 8."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from matplotlib.figure import Figure
from scipy.spatial.transform import Rotation

from aerotow.io import atomic_write


def _euler(q: np.ndarray) -> np.ndarray:
    """(k, 4) w x y z -> (k, 3) roll, pitch, yaw (ZYX)."""
    return Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_euler("ZYX")[:, ::-1]


def plot_run(log_path: str | Path, path: str | Path, title: str = "") -> Path:
    """Payload pose against its command, payload errors, robot control errors and tensions."""
    t = pq.read_table(log_path).to_pandas()
    n = sum(1 for c in t.columns if c.startswith("tension"))
    time = t.t.to_numpy()
    pos = t[["payload_x", "payload_y", "payload_z"]].to_numpy()
    ref = t[["payload_ref_x", "payload_ref_y", "payload_ref_z"]].to_numpy()
    ang = _euler(t[["payload_qw", "payload_qx", "payload_qy", "payload_qz"]].to_numpy())
    ang_ref = _euler(
        t[["payload_ref_qw", "payload_ref_qx", "payload_ref_qy", "payload_ref_qz"]].to_numpy()
    )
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
        Rotation.from_quat(t[["payload_qx", "payload_qy", "payload_qz", "payload_qw"]].to_numpy())
        * Rotation.from_quat(
            t[["payload_ref_qx", "payload_ref_qy", "payload_ref_qz", "payload_ref_qw"]].to_numpy()
        ).inv()
    ).magnitude()
    axes[1, 1].plot(time, rot_err, color="black", lw=1.0)
    axes[1, 1].set_ylabel("payload orientation error (rad)")
    for i in range(n):
        q = t[[f"robot{i}_x", f"robot{i}_y", f"robot{i}_z"]].to_numpy()
        qr = t[[f"robot{i}_ref_x", f"robot{i}_ref_y", f"robot{i}_ref_z"]].to_numpy()
        axes[2, 0].plot(time, np.linalg.norm(q - qr, axis=1), lw=1.0, label=f"robot {i}")
        axes[2, 1].plot(time, t[f"tension{i}"], lw=1.0, label=f"cable {i}")
    axes[2, 0].set_ylabel("robot control error (m)")
    axes[2, 0].legend(fontsize=8)
    axes[2, 1].set_ylabel("tension (N)")
    axes[2, 1].legend(fontsize=8)
    for ax in axes[2]:
        ax.set_xlabel("t (s)")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    fig.suptitle(title or "simulated run (dashed: commanded)", fontsize=11)
    fig.tight_layout()
    return atomic_write(Path(path), lambda f: fig.savefig(f, format="png"))
