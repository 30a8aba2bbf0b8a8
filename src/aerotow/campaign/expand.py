"""A campaign expanded into resolved runs: every scenario in full, validated, named by its hash.

Order (also the results table's): grid points (cartesian product, first path slowest), then
within each the zip rows, then the random draws, then the seeds. The run id is the first 16 hex
digits of the SHA-256 of the resolved scenario as canonical JSON (seed included; the team written
inline, so its content is hashed: ``team.payload.mass`` and the other ``team.*`` paths set its
fields), so the same run has the same folder in every campaign that contains it.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from aerotow.campaign.spec import CampaignSpec, _vehicle_fields, team_spec
from aerotow.errors import AerotowError
from aerotow.sim.scenario import Scenario, load_scenario, scenario_from_dict
from aerotow.vehicle.params import load_quadrotor


@dataclass(frozen=True)
class ResolvedRun:
    """One run of a campaign, resolved: the full scenario, validated, named by its hash.

    Attributes:
        run_id: content hash of the resolved scenario (``run_hash``, 16 hex digits), also its
            folder name ``OUT/runs/<run_id>``.
        seed: the scenario's seed.
        values: varied path -> value of this run (grid, zip, random; tags included).
        scenario: the full resolved scenario as JSON types (seed included).
    """

    run_id: str
    seed: int
    values: dict[str, Any]
    scenario: dict[str, Any]

    def to_scenario(self) -> Scenario:
        """The resolved scenario as a validated object, ready for ``aerotow.sim.run``.

        Returns:
            scenario: the ``aerotow.sim.Scenario`` of this run.
        """
        return Scenario.model_validate(self.scenario)


def run_hash(scenario: dict[str, Any]) -> str:
    """16 hex digits naming a resolved scenario (and the content of a team file it names).

    The first 16 hex digits of the SHA-256 of the scenario as canonical JSON (sorted keys, no
    spaces), then the bytes of its ``team`` file if it names one: the same run has the same id
    in every campaign that contains it, and editing the team file gives a new id. A campaign's
    runs hold their team inline, so the hash covers the team's content.

    Args:
        scenario: a resolved scenario as JSON types (``ResolvedRun.scenario``).

    Returns:
        run_id: 16 lowercase hex digits.
    """
    h = hashlib.sha256(json.dumps(scenario, sort_keys=True, separators=(",", ":")).encode())
    team = scenario.get("team")
    if isinstance(team, str):
        with contextlib.suppress(OSError):  # the run itself reports an unreadable file
            h.update(Path(team).read_bytes())
    return h.hexdigest()[:16]


def _set_path(data: dict, path: str, value: Any) -> None:
    parts = path.split(".")
    node: Any = data
    for j, part in enumerate(parts[:-1]):
        if j == 0 and part == "vehicle":
            veh = node.setdefault("vehicle", {})
            name = parts[1]
            if name not in veh:
                default = _vehicle_fields()[name]
                veh[name] = list(default) if isinstance(default, tuple) else default
            elif isinstance(veh[name], tuple):
                veh[name] = list(veh[name])
            node = veh
            continue
        node = node[int(part)] if isinstance(node, list) else node[part]
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value


def _points(spec: CampaignSpec) -> list[dict[str, Any]]:
    grid = [
        dict(zip(spec.grid, combo, strict=True)) for combo in itertools.product(*spec.grid.values())
    ]
    n_zip = len(next(iter(spec.zip.values()))) if spec.zip else 0
    zips = [{p: v[k] for p, v in spec.zip.items()} for k in range(n_zip)] or [{}]
    draws: list[dict[str, Any]] = [{}]
    r = spec.random
    if r.n > 0:
        rng = np.random.default_rng(r.seed)
        draws = []
        for _ in range(r.n):
            point = {}
            for path, dist in r.fields.items():
                if hasattr(dist, "uniform"):
                    point[path] = float(rng.uniform(*dist.uniform))
                elif hasattr(dist, "loguniform"):
                    lo, hi = np.log(dist.loguniform)
                    point[path] = float(np.exp(rng.uniform(lo, hi)))
                else:
                    point[path] = dist.choice[int(rng.integers(len(dist.choice)))]
            draws.append(point)
    return [{**g, **z, **d} for g in grid for z in zips for d in draws]


def _label(values: dict[str, Any], seed: int) -> str:
    shown = ", ".join(f"{p}={json.dumps(v)}" for p, v in values.items())
    return f"run ({shown + ', ' if shown else ''}seed={seed})"


def expand(spec: CampaignSpec) -> list[ResolvedRun]:
    """Every run of ``spec``, each resolved scenario validated.

    Order (also the results table's): grid points (cartesian product, first path slowest), then
    within each the zip rows, then the random draws (seeded by ``random.seed``), then the seeds.
    Two runs may share an id (the same resolved scenario); ``run`` computes it once.

    Args:
        spec: the campaign.

    Returns:
        runs: one per point and seed, in the order above.

    Raises:
        AerotowError: a resolved scenario or its vehicle is refused; one line naming the
            campaign, the run's values and seed, and the field.
    """
    bases: dict[str, Scenario] = {}
    out = []
    for point in _points(spec):
        name = point.get("scenario", spec.scenario)
        if name not in bases:
            bases[name] = load_scenario(name)
        base = bases[name].model_dump(mode="json")
        # the team resolved inline (a team file's content, or the paper's team): team.* paths
        # set its fields, and the run's hash covers what it flies
        base["team"] = team_spec(bases[name]).model_dump(mode="json", exclude_none=True)
        for path, value in [*spec.set.items(), *point.items()]:
            if path != "scenario" and not path.startswith("tag."):
                _set_path(base, path, copy.deepcopy(value))
        # a ``seed`` path (set, grid, zip or random) is each run's seed; else the seeds block
        seeds = [base["seed"]] if spec.seed_path is not None else spec.seed_list
        for seed in seeds:
            data = {**copy.deepcopy(base), "seed": seed}
            label = _label(point, seed)
            sc = scenario_from_dict(data, f"{spec.name}: {label}")
            try:
                load_quadrotor(**sc.vehicle)
            except AerotowError as err:
                raise AerotowError(f"{spec.name}: {label}: {err}") from None
            resolved = sc.model_dump(mode="json")
            out.append(ResolvedRun(run_hash(resolved), seed, dict(point), resolved))
    return out
