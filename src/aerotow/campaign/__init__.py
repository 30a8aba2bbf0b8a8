"""Campaigns: sweeps x seeds of any scenario on Dask (a local cluster by default, a running
scheduler by address), resumable, one results table with plots."""

from aerotow.campaign.engine import run
from aerotow.campaign.expand import ResolvedRun, expand, run_hash
from aerotow.campaign.spec import CampaignSpec, builtin_names, load_campaign, spec_from_dict
from aerotow.campaign.table import summary_numbers
from aerotow.campaign.task import RunResult, RunStatus, execute_run

__all__ = [
    "CampaignSpec",
    "ResolvedRun",
    "RunResult",
    "RunStatus",
    "builtin_names",
    "execute_run",
    "expand",
    "load_campaign",
    "run",
    "run_hash",
    "spec_from_dict",
    "summary_numbers",
]
