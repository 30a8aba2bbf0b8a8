"""``aerotow demo``: the paper's Fig. 9 configurations and workspace figures, end to end."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from aerotow.model import Pose, paper_team
from aerotow.report import plot_workspace
from aerotow.statics import (
    Limits,
    min_separation,
    solve_normalized,
    tensions_from_positions,
    violations,
    workspace_map,
)
from aerotow.statics.workspace import atomic_write

#: Normalized coordinates (x_hat1, y_hat1, y_hat2) of the paper's Fig. 9(b)-(d).
FIG9_CONFIGS = {
    "Fig. 9(b)": (-0.2724, -0.3054, -0.3054),
    "Fig. 9(c)": (0.0, 0.0, -0.9),
    "Fig. 9(d)": (0.6, 0.45, -0.9),
}
#: Payload poses of the Fig. 3-style panels: (label, roll, pitch), rad.
FIG3_POSES = (("level", 0.0, 0.0), ("roll 0.3 rad", 0.3, 0.0), ("pitch -0.3 rad", 0.0, -0.3))


def run_demo(out: Path, grid: int, console: Console) -> dict:
    """Solve, check and draw; writes fig9a.png, fig3.png, workspace_fig9a.npz, summary.json in ``out``."""
    team = paper_team()
    pose = Pose.from_euler([0.0, 0.0, 1.5], 0.0, 0.0, 0.0)
    limits = Limits.fig9(team)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = Table(title="Paper's Fig. 9 configurations (level payload, lambda < m g/2, d > 1 m)")
    for col in (
        "config",
        "x_hat1 y_hat1 y_hat2",
        "x_hat2 x_hat3 y_hat3",
        "tensions (N)",
        "min sep (m)",
        "lstsq check (N)",
        "valid",
    ):
        table.add_column(col)
    configs = {}
    for name, free in FIG9_CONFIGS.items():
        sol = solve_normalized(team, pose.position, pose.rotation, *free)
        lam_ls, res = tensions_from_positions(
            sol.robots, sol.attachments, pose.position, team.payload.mass, team.gravity
        )
        viol = violations(
            sol.robots, sol.tensions, lambda_max=limits.lambda_max, d_min=limits.d_min
        )
        sep = float(min_separation(sol.robots))
        dep = (sol.normalized[1, 0], sol.normalized[2, 0], sol.normalized[2, 1])
        table.add_row(
            name,
            " ".join(f"{v:+.4f}" for v in free),
            " ".join(f"{v:+.4f}" for v in dep),
            " ".join(f"{v:.4f}" for v in sol.tensions),
            f"{sep:.4f}",
            f"{np.abs(lam_ls - sol.tensions).max():.1e}",
            "yes" if not viol else "NO",
        )
        configs[name] = {
            "normalized": sol.normalized.tolist(),
            "robots": sol.robots.tolist(),
            "tensions": sol.tensions.tolist(),
            "min_separation_m": sep,
            "residual": float(res),
            "valid": not viol,
            "violations": viol,
        }
    console.print(table)
    console.print(f"m g = {team.weight:.4f} N, bound m g/2 = {limits.lambda_max:.4f} N")

    maps = {}
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task("workspace maps", total=1 + len(FIG3_POSES))
        fig9 = workspace_map(team, pose, limits, grid=grid)
        maps["fig9a"] = fig9
        progress.advance(task)
        fig3 = []
        for label, roll, pitch in FIG3_POSES:
            p = Pose.from_euler(pose.position, roll, pitch, 0.0)
            fig3.append(
                (label, workspace_map(team, p, Limits(limits.lambda_max, d_min=0.0), grid=grid))
            )
            progress.advance(task)
    highlights = np.array(list(FIG9_CONFIGS.values()))
    files = [
        fig9.save(out / "workspace_fig9a.npz"),
        plot_workspace(
            [fig9],
            out / "fig9a.png",
            ["lambda_i < m g/2, |q_i - q_j| > 1 m"],
            highlights,
            "Fig. 9(a): valid configurations Q_M, level payload",
        ),
        plot_workspace(
            [m for _, m in fig3],
            out / "fig3.png",
            [f"{label}, lambda_i <= m g/2" for label, _ in fig3],
            suptitle="Fig. 3: positive, bounded tensions (no collision limit)",
        ),
    ]
    summary = {
        "configs": configs,
        "workspace": {
            "fig9a": {
                "grid": grid,
                "valid_fraction": fig9.valid_fraction,
                "valid_volume": fig9.valid_volume,
                "seconds": fig9.seconds,
            },
            "fig3": {
                label: {"valid_fraction": m.valid_fraction, "valid_volume": m.valid_volume}
                for label, m in fig3
            },
        },
    }
    files.append(
        atomic_write(out / "summary.json", lambda f: f.write(json.dumps(summary, indent=2)), "w")
    )
    console.print(
        f"Fig. 9(a) map: {100 * fig9.valid_fraction:.2f}% of {fig9.points:,} points valid "
        f"({fig9.seconds * 1e3:.1f} ms)"
    )
    for f in files:
        console.print(f"wrote {f}")
    return summary
