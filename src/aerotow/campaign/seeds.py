"""One scenario over many seeds (``aerotow simulate SCENARIO --seeds N``): a campaign over seeds,
and the median, min and max of every number of the runs' summaries.

The runs are a campaign's (``campaign.run``: Dask workers, one folder per run, resumable); this
module adds ``seeds.json``: the statistics, each seed's summary and its folder.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from aerotow.errors import AerotowError
from aerotow.io import atomic_write


@dataclass(frozen=True)
class SeedsResult:
    """The runs of one scenario over seeds.

    Attributes:
        scenario: the scenario's name.
        requested: the seeds asked for, in order.
        seeds: the seeds whose run finished ok, in the table's order.
        statistics: number -> {"median", "min", "max"} over the ok runs (the timing columns but
            the wall time left out).
        folders: seed -> its run folder, relative to the output folder (``runs/<run_id>``).
        runs: seed -> its summary.json object (ok runs).
        failed: (seed, one-line error) of each run that failed.
        interrupted_by: None, or "SIGINT" / "SIGTERM" when the campaign was interrupted (what was
            done is kept and counted; the same call again finishes it).
    """

    scenario: str
    requested: list[int]
    seeds: list[int]
    statistics: dict[str, dict[str, float]]
    folders: dict[int, str]
    runs: dict[int, dict] = field(repr=False)
    failed: list[tuple[int, str]] = field(default_factory=list)
    interrupted_by: str | None = None

    def to_dict(self, runs: bool = True) -> dict:
        """seeds.json's object (``runs=False``: without the per-seed summaries, as ``--json``)."""
        out = {
            "scenario": self.scenario,
            "seeds": list(self.seeds),
            "statistics": self.statistics,
            "folders": {str(k): v for k, v in self.folders.items()},
        }
        if runs:
            out["runs"] = {str(k): v for k, v in self.runs.items()}
        return out


def run_seeds(
    scenario: str,
    out: Path,
    *,
    first: int,
    count: int,
    duration: float | None = None,
    workers: int | None = None,
    progress: bool = True,
) -> SeedsResult:
    """Run ``scenario`` for seeds first..first+count-1 as a campaign into ``out`` and write
    ``out/seeds.json``.

    Args:
        scenario: a built-in scenario name or a scenario file.
        out: the campaign folder (runs/, results.parquet, campaign.json, seeds.json).
        first: the first seed.
        count: how many seeds.
        duration: simulated seconds of each run (None: the scenario's).
        workers: local worker processes (None: the CPU count).
        progress: show the campaign's progress bar.

    Returns:
        The statistics and summaries; an interrupt (Ctrl-C, SIGTERM) returns what was done with
        ``interrupted_by`` set, after seeds.json is written.

    Raises:
        AerotowError: ``count`` below 1, or the campaign's own refusals.
    """
    from aerotow.campaign import CampaignSpec, expand
    from aerotow.campaign import run as run_campaign
    from aerotow.campaign.table import TIMING_COLUMNS, number_columns, statistics
    from aerotow.campaign.task import RunStatus
    from aerotow.sim.interrupts import Terminated

    if count < 1:
        raise AerotowError(f"--seeds = {count}: must be at least 1")
    seeds = list(range(first, first + count))
    spec = CampaignSpec(
        name="seeds",
        scenario=scenario,
        seeds=seeds,
        set={} if duration is None else {"duration": duration},
    )
    interrupted = None
    try:
        df = run_campaign(spec, out, workers=workers, progress=progress)
    except KeyboardInterrupt as err:
        import pandas as pd

        if not (out / "results.parquet").is_file():
            raise  # interrupted before any table was written: nothing to sum up
        interrupted = "SIGTERM" if isinstance(err, Terminated) else "SIGINT"
        df = pd.read_parquet(out / "results.parquet")
    folders = {r.seed: f"runs/{r.run_id}" for r in expand(spec)}
    ok = df[df["status"] == RunStatus.OK.value]
    # a seeds campaign varies nothing: every column after the leading ones is a number
    numbers = [c for c in number_columns(df, []) if c not in TIMING_COLUMNS or c == "wall_time_s"]
    runs = {}
    for rid, seed in zip(ok["run_id"], ok["seed"], strict=True):
        runs[int(seed)] = json.loads((out / "runs" / rid / "summary.json").read_text())
    result = SeedsResult(
        scenario=runs[next(iter(runs))]["scenario"] if runs else scenario,
        requested=seeds,
        seeds=[int(s) for s in ok["seed"]],
        statistics=statistics(df, numbers),
        folders=folders,
        runs=runs,
        failed=[
            (int(r.seed), str(r.error))
            for r in df[df["status"] == RunStatus.FAILED.value].itertuples()
        ],
        interrupted_by=interrupted,
    )
    text = json.dumps(result.to_dict(), indent=2)
    atomic_write(out / "seeds.json", lambda f: f.write(text), "w")
    return result
