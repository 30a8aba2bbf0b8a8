"""The paper reproduced and checked (what ``aerotow demo`` runs): the Fig. 9 configurations, the
workspace figures, the direct problem's rests and the experiments in the simulator, end to end."""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from aerotow.io import atomic_write
from aerotow.model import Pose, paper_team
from aerotow.report import plot_equilibria, plot_workspace, table_markdown
from aerotow.statics import (
    Limits,
    min_separation,
    solve_normalized,
    tensions_from_positions,
    violations,
    workspace_map,
)

#: Normalized coordinates (x_hat1, y_hat1, y_hat2) of the paper's Fig. 9(b)-(d).
FIG9_CONFIGS = {
    "Fig. 9(b)": (-0.2724, -0.3054, -0.3054),
    "Fig. 9(c)": (0.0, 0.0, -0.9),
    "Fig. 9(d)": (0.6, 0.45, -0.9),
}
#: Normalized coordinates of our representative configuration for Fig. 4(b)/Table I (the paper
#: does not publish its own): six all-taut rests, exactly one stable.
FIG4_CONFIG = (-0.04, -0.31, -0.48)
#: Payload poses of the Fig. 3-style panels: (label, roll, pitch), rad.
FIG3_POSES = (("level", 0.0, 0.0), ("roll 0.3 rad", 0.3, 0.0), ("pitch -0.3 rad", 0.0, -0.3))


#: The compiled kernels the demo uses: (package folder, module).
KERNELS = (
    ("statics", "_workspace_kernel"),
    ("statics", "_direct_kernel"),
    ("control", "_kernels"),
    ("sim", "_estimate_kernel"),
)


def kernels_compiled() -> bool:
    """Whether numba's cache holds every kernel already (else the first use compiles them)."""
    root = Path(__file__).resolve().parent.parent
    return all(any((root / pkg / "__pycache__").glob(f"{mod}.*.nbi")) for pkg, mod in KERNELS)


@dataclass(frozen=True)
class DemoResult:
    """What the reproduction found (summary.json) and the files it wrote.

    Attributes:
        configs: the Fig. 9(b)-(d) configurations: normalized coordinates, robots, tensions,
            separation, residual, validity.
        direct: the direct problem per configuration (rests, stable ones, whether the design is
            the only stable rest, its natural frequencies).
        experiments: per experiment and control mode, the recovery and hold metrics.
        workspace: the Fig. 9(a) and Fig. 3 maps' valid fractions and volumes.
        files: every file written, summary.json and report.html included.
    """

    configs: dict
    direct: dict
    experiments: dict
    workspace: dict
    files: list[Path] = field(default_factory=list)

    def to_dict(self) -> dict:
        """The object of summary.json (what ``aerotow demo --json`` prints)."""
        return {
            "configs": self.configs,
            "direct": self.direct,
            "experiments": self.experiments,
            "workspace": self.workspace,
        }


class Status:
    """One line on stderr per stage of the demo, with the seconds since the start, so a first run
    that compiles, or a run whose output is piped (no progress bars then), says what it does."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()

    def __call__(self, what: str) -> None:
        sys.stderr.write(f"aerotow demo [{time.perf_counter() - self.t0:5.1f} s]: {what}\n")
        sys.stderr.flush()


def run_demo(out: Path, grid: int, console: Console, status: Status | None = None) -> DemoResult:
    """Solve, check and draw the paper's results.

    Args:
        out: folder for fig9a.png, fig3.png, fig4b.png, table1.md, workspace_fig9a.npz, the
            pose-sequence run, summary.json and report.html (created).
        grid: points per axis of the workspace maps.
        console: where the tables and progress go (``Console(quiet=True)``: nowhere).
        status: called with a line per stage (default: on stderr).

    Returns:
        The summary and the files written."""
    status = Status() if status is None else status
    if not kernels_compiled():
        status("first run: compiling the numerical kernels (about a minute; later runs reuse them)")
    status("inverse problem for the Fig. 9(b)-(d) configurations")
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
    status(f"workspace maps, {grid}^3 points each (Figs. 9(a) and 3)")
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
    highlights = FIG9_CONFIGS  # labelled dots: Fig. 9(b)-(d)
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
    status("direct problem: every rest for the Fig. 9 and Fig. 4(b) robot positions")
    direct = _direct_part(team, pose, out, console, configs)
    files += direct.pop("files")
    experiments, sim_files = _simulation_part(out, console, status)
    files += sim_files
    result = DemoResult(
        configs=configs,
        direct=direct,
        experiments=experiments,
        workspace={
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
        files=files,
    )
    summary = result.to_dict()
    files.append(
        atomic_write(out / "summary.json", lambda f: f.write(json.dumps(summary, indent=2)), "w")
    )
    # one page with everything above, the pose sequence's 3D replay included
    from aerotow.report.html import write_report

    files.append(write_report(out, title="aerotow demo: the paper reproduced and checked"))
    console.print(
        f"Fig. 9(a) map: {100 * fig9.valid_fraction:.2f}% of {fig9.points:,} points valid "
        f"({fig9.seconds * 1e3:.1f} ms)"
    )
    for f in files:
        console.print(f"wrote {f}")
    status(f"done; wrote {len(files)} files in {out}")
    return result


def _direct_part(team, pose, out: Path, console: Console, configs: dict) -> dict:
    """Problem 2 for the Fig. 9 configurations (is the design the only stable rest?) and the
    Fig. 4(b)/Table I picture for the representative configuration."""
    from aerotow.statics.stability import analyze, rests

    table = Table(
        title="Direct problem: every all-taut rest for the robots held at each configuration "
        "(frequencies: the payload as a uniform plate, and as the paper's rigid frame)"
    )
    frame_team = paper_team("frame")
    for col in (
        "config",
        "all-taut rests",
        "stable",
        "design unique?",
        "design f, plate (Hz)",
        "design f, plate (rad/s)",
        "design f, frame (Hz)",
    ):
        table.add_column(col)
    result: dict = {"configs": {}}
    for name, free in [*FIG9_CONFIGS.items(), ("Fig. 4 (ours)", FIG4_CONFIG)]:
        q = solve_normalized(team, pose.position, pose.rotation, *free).robots
        found = rests(team, q, include_slack=False)
        stable = [r for r in found if r.stability.stable]
        mine = [
            r
            for r in found
            if np.abs(r.equilibrium.position - pose.position).max() < 1e-8
            and np.abs(r.equilibrium.rotation - pose.rotation).max() < 1e-8
        ]
        f = mine[0].stability.frequencies_hz if mine else np.array([])
        # the rest does not depend on the inertia, its frequencies do
        f_frame = analyze(frame_team, q, mine[0].equilibrium).frequencies_hz if mine else f
        unique = bool(mine and mine[0].stability.stable and len(stable) == 1)
        others = [r for r in stable if not (mine and r is mine[0])]
        note = (
            "yes"
            if unique
            else "no: "
            + ", ".join(
                f"{'flipped ' if r.flipped else ''}rest at z = {r.equilibrium.position[2]:.3f} m"
                for r in others
            )
        )
        table.add_row(
            name,
            str(len(found)),
            str(len(stable)),
            note,
            " ".join(f"{v:.3f}" for v in f),
            " ".join(f"{2 * np.pi * v:.2f}" for v in f),
            " ".join(f"{v:.3f}" for v in f_frame),
        )
        result["configs"][name] = {
            "all_taut_rests": len(found),
            "stable": len(stable),
            "design_unique": unique,
            "design_frequencies_hz": f.tolist(),
            "design_frequencies_frame_hz": f_frame.tolist(),
        }
        if name.startswith("Fig. 4"):
            fig4 = plot_equilibria(
                q,
                found,
                out / "fig4b.png",
                f"All-taut rests for normalized coordinates {FIG4_CONFIG} (stable: orange)",
            )
            md = atomic_write(
                out / "table1.md", lambda fh, found=found: fh.write(table_markdown(found)), "w"
            )
            console.print(table)
            console.print(
                "Table I (eigenvalues of the Hessian (9) in the paper's (phi1, theta1, phi2), J/rad^2):"
            )
            console.print(table_markdown(found))
            result["files"] = [fig4, md]
    return result


#: The paper's experiments, each run with configuration-only control and in the payload-aware mode.
EXPERIMENTS = ("lift-failure", "disturbance-fig9b", "disturbance-max-frequency", "pose-sequence")


def _simulation_part(out: Path, console: Console, status: Status) -> tuple[dict, list[Path]]:
    """Run the pose sequence end to end (log, summary, figure) and compare both control modes on
    the paper's experiments."""
    from aerotow.report import plot_run
    from aerotow.sim.experiments import compare_modes, with_mode
    from aerotow.sim.runner import run as run_scenario
    from aerotow.sim.scenario import load_scenario

    folder = out / "pose-sequence"
    status("simulating pose-sequence (take off, lift, four poses, set down, land)")
    res = run_scenario(
        with_mode(load_scenario("pose-sequence"), "configuration_only"),
        folder,
        progress=not console.quiet,
    )
    fig = plot_run(folder / "log.parquet", folder / "run.png", "pose-sequence (dashed: commanded)")
    table = Table(
        title="The paper's experiments in simulation (payload: the paper's rigid frame): "
        "configuration-only (paper) | payload-aware"
    )
    for col in (
        "scenario",
        "peak error (m)",
        "within 1 cm after (s)",
        "time constant (s)",
        "worst hold (cm)",
        "max tension (N)",
    ):
        table.add_column(col)
    results = {}
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task("experiments", total=len(EXPERIMENTS))
        for k, name in enumerate(EXPERIMENTS):
            status(f"experiment {k + 1}/{len(EXPERIMENTS)}: {name}, both control modes")
            results[name] = compare_modes(load_scenario(name))
            progress.advance(task)

    def pair(name, key, scale=1.0, fmt="{:.2f}"):
        vals = [getattr(results[name][m], key) for m in ("configuration_only", "payload_aware")]
        return " | ".join("-" if v is None else fmt.format(v * scale) for v in vals)

    for name in EXPERIMENTS:
        table.add_row(
            name,
            pair(name, "peak_error_m"),
            pair(name, "within_1cm_after_s", fmt="{:.1f}"),
            pair(name, "time_constant_s"),
            pair(name, "worst_hold_position_error_m", 100, "{:.1f}"),
            pair(name, "max_tension_n"),
        )
    console.print(table)
    sm = res.summary
    worst_p = max(h.payload_position_error_m for h in sm.holds)
    worst_a = max(h.payload_orientation_error_rad for h in sm.holds)
    console.print(
        f"pose-sequence: {len(sm.holds)} holds, worst {100 * worst_p:.1f} cm / "
        f"{np.degrees(worst_a):.2f} deg; robots at least {sm.min_separation_m:.2f} m apart; "
        f"{sm.real_time_factor:.0f}x real time"
    )
    by_mode = {name: {m: r.to_dict() for m, r in modes.items()} for name, modes in results.items()}
    # every file the run wrote (the resolved scenario.yaml too), so the count said is true
    return by_mode, [folder / "log.parquet", folder / "summary.json", folder / "scenario.yaml", fig]
