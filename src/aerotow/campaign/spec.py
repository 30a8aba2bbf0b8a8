"""Campaign files: a base scenario, the values to vary (grid, zip, random), seeds, metrics.

A *path* names one scenario field in dots: ``rates.latency_s``, ``noise.position_m``,
``vehicle.kp_att`` (a field of the vehicle, ``aerotow/data/hummingbird.yaml``), a list element
``vehicle.kp_att.0`` or ``disturbances.0.force``. Two paths are special: ``scenario`` (the base
scenario itself, by name or file) and ``tag.NAME`` (a label column, e.g. the bandwidth a zipped
pair of gains stands for; it does not change the scenario). Every path is checked against the
scenario schema when the file is read, before anything runs.
"""

from __future__ import annotations

import difflib
from dataclasses import fields as dc_fields
from pathlib import Path
from typing import Any

from pydantic import BaseModel, Field, field_validator, model_validator

from aerotow.errors import AerotowError
from aerotow.io import (
    NamedYaml,
    Strict,
    builtin_yaml_names,
    load_named_yaml,
    validate_mapping,
)
from aerotow.limits import MAX_SEED
from aerotow.model.team_file import TeamSpec
from aerotow.sim.scenario import Scenario, load_scenario
from aerotow.vehicle.params import QuadrotorParams, load_quadrotor


class Uniform(Strict):
    uniform: tuple[float, float]


class LogUniform(Strict):
    loguniform: tuple[float, float]

    @field_validator("loguniform")
    @classmethod
    def _positive(cls, v):
        if not (v[0] > 0 and v[1] > 0):
            raise ValueError("loguniform bounds must be positive")
        return v


class Choice(Strict):
    choice: list[Any] = Field(min_length=1)


#: Most runs one campaign may ask for (grid x zip x random x seeds): at about a second a run,
#: a day of 100 workers. More is refused before anything is expanded, with the size asked.
MAX_RUNS = 100_000


class RandomSpec(Strict):
    """n points drawn with numpy's generator from ``seed``, each field independently."""

    n: int = Field(0, ge=0, le=MAX_RUNS)
    seed: int = Field(0, ge=0, le=MAX_SEED)
    fields: dict[str, Uniform | LogUniform | Choice] = {}


class Compare(Strict):
    """A crossover study: ``metric`` (median over seeds) of ``path = values[0]`` minus that of
    ``path = values[1]``, against ``x``, one curve per value of ``series``; where it changes sign
    is the crossover (linear interpolation), written to campaign.json and plots/crossover.png."""

    path: str
    values: tuple[Any, Any]
    metric: str
    x: str
    series: str | None = None
    labels: tuple[str, str] | None = None  # names of the two values in the figure


class CampaignSpec(Strict):
    """A campaign file, validated: a base scenario, what to vary, the seeds and the metrics.

    Build one with ``load_campaign`` or ``spec_from_dict`` (they also check every path against
    the base scenario's schema); ``expand`` turns it into runs, ``run`` runs them. A path names
    one scenario field in dots (the module docstring: ``rates.latency_s``,
    ``vehicle.kp_att.0``, ``disturbances.0.force``; ``scenario`` and ``tag.NAME`` are special).

    Attributes:
        name: the campaign's name (prefix of its error messages, in campaign.json).
        description: free text.
        scenario: the base scenario, a built-in name or a file (default "hover").
        seeds: a count n (seeds 0..n-1, n >= 1) or an explicit list without repeats.
        set: path -> value applied to every run.
        grid: path -> list of values, the cartesian product (first path slowest).
        zip: path -> list of values, taken row by row (every list of one length).
        random: ``n`` points drawn from ``seed``, each path of ``fields`` independently
            (``{uniform: [lo, hi]}``, ``{loguniform: [lo, hi]}`` with positive bounds, or
            ``{choice: [...]}``).
        metrics: summary numbers the plots show (column names, or ``recoveries.0.x``,
            ``holds.0.x``, ``modal.x``).
        modal_fit: also fit the payload's modes to each run's log (``modal_*`` columns).
        compare: a crossover study of two values of one varied path, or None.

    Raises:
        pydantic.ValidationError: a field of the wrong type, seeds < 1 or repeated, an empty
            grid or zip list, zip lists of different lengths (``load_campaign`` and
            ``spec_from_dict`` report these as one ``AerotowError`` line).
    """

    name: str = "campaign"
    description: str = ""
    scenario: str = "hover"
    seeds: int | list[int] = 1
    set: dict[str, Any] = {}
    grid: dict[str, list[Any]] = {}
    zip: dict[str, list[Any]] = {}
    random: RandomSpec = RandomSpec()
    metrics: list[str] = ["payload_position_error_rms_m"]
    modal_fit: bool = False
    compare: Compare | None = None

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v):
        if isinstance(v, int) and not 1 <= v <= MAX_RUNS:
            raise ValueError(f"a count of seeds must be in [1, {MAX_RUNS}]")
        if isinstance(v, list) and (not v or len(set(v)) != len(v)):
            raise ValueError("a list of seeds must be non-empty, without repeats")
        if isinstance(v, list) and any(not 0 <= s <= MAX_SEED for s in v):
            raise ValueError("every seed must be in [0, 2**63 - 1]")
        return v

    @field_validator("grid", "zip")
    @classmethod
    def _non_empty(cls, v):
        for path, values in v.items():
            if not values:
                raise ValueError(f"{path}: needs at least one value")
        return v

    @model_validator(mode="after")
    def _zip_lengths(self):
        lengths = {len(v) for v in self.zip.values()}
        if len(lengths) > 1:
            shown = ", ".join(f"{p} has {len(v)}" for p, v in self.zip.items())
            raise ValueError(f"zip: every path needs the same number of values ({shown})")
        return self

    @model_validator(mode="after")
    def _size(self):
        # the number of runs, before anything is expanded (a grid of 10^6 points is refused
        # in a millisecond, not after minutes of building scenarios)
        size = 1
        for values in self.grid.values():
            size *= len(values)
        if self.zip:
            size *= len(next(iter(self.zip.values())))
        size *= max(self.random.n, 1)
        size *= self.seeds if isinstance(self.seeds, int) else len(self.seeds)
        if size > MAX_RUNS:
            raise ValueError(
                f"runs = {size:.4g}: the grid, zip, random and seeds blocks ask for {size:,} runs;"
                f" the limit is {MAX_RUNS:,} (split the campaign)"
            )
        return self

    @property
    def seeds_given(self) -> bool:
        """Whether the file sets ``seeds`` (a ``seed`` path then may not vary the seed too)."""
        return "seeds" in self.model_fields_set

    @property
    def seed_list(self) -> list[int]:
        """The seeds as a list: ``range(seeds)`` for a count, else the list given."""
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)

    @property
    def seed_path(self) -> str | None:
        """The block that sets the scenario's ``seed`` path (set, grid, zip, random.fields), if
        any: then each run's seed is that value and ``seeds`` is not used."""
        for block, paths in (
            ("set", self.set),
            ("grid", self.grid),
            ("zip", self.zip),
            ("random.fields", self.random.fields),
        ):
            if "seed" in paths:
                return block
        return None

    @property
    def varied(self) -> list[str]:
        """Varied paths in table order: grid, zip, random."""
        return [*self.grid, *self.zip, *self.random.fields]


def _vehicle_fields() -> dict[str, Any]:
    base = load_quadrotor()
    return {f.name: getattr(base, f.name) for f in dc_fields(QuadrotorParams)}


_TEAM_FIELDS = ("payload", "cables", "robots", "gravity")


def team_spec(sc: Scenario) -> TeamSpec:
    """The scenario's team as a team file's fields (``team_to_dict``): what ``team.*`` paths
    name, whether the scenario names a team file, holds one inline or flies the paper's."""
    from aerotow.sim.scenario import scenario_team, team_to_dict

    if isinstance(sc.team, TeamSpec):
        return sc.team
    return TeamSpec.model_validate(team_to_dict(scenario_team(sc), outline=True))


def _nearest(word: str, options: list[str]) -> str:
    close = difflib.get_close_matches(word, options, n=1, cutoff=0.5)
    return close[0] if close else ", ".join(options[:12])


def check_path(path: str, base: Scenario, where: str) -> None:
    """Raise a one-line error unless ``path`` names a field of ``base``'s schema (see module
    docstring), naming the nearest valid path."""
    if path == "scenario" or (path.startswith("tag.") and len(path) > 4):
        return
    parts = path.split(".")
    node: Any = base
    done: list[str] = []

    def bad(reason: str, options: list[str]) -> AerotowError:
        near = ".".join([*done, _nearest(parts[len(done)], options)])
        if not done and parts[0] in _TEAM_FIELDS:
            # payload.mass, cables.axial_stiffness: fields of the team
            near = f"team.{path}"
        return AerotowError(f"{where}: path {path!r}: {reason}; nearest valid: {near!r}")

    for part in parts:
        if isinstance(node, BaseModel):
            names = list(type(node).model_fields)
            if part not in names:
                raise bad(f"{part!r} is not a field of {'.'.join(done) or 'the scenario'}", names)
            if part == "vehicle" and isinstance(node, Scenario):
                node = {**_vehicle_fields(), **node.vehicle}
            elif part == "team" and isinstance(node, Scenario):
                node = team_spec(node)  # the team's real fields, from a file or the paper's
            else:
                node = getattr(node, part)
        elif isinstance(node, dict):
            names = sorted(node)
            if part not in node:
                raise bad(f"{part!r} is not a vehicle parameter", names)
            node = node[part]
        elif isinstance(node, (list, tuple)):
            if not (part.isdigit() and int(part) < len(node)):
                raise AerotowError(
                    f"{where}: path {path!r}: {'.'.join(done)} has {len(node)} elements "
                    f"(indices 0-{len(node) - 1}), not {part!r}"
                )
            node = node[int(part)]
        else:
            raise AerotowError(
                f"{where}: path {path!r}: {'.'.join(done)} is a single value; "
                f"nearest valid: {'.'.join(done)!r}"
            )
        done.append(part)


def _check_compare(spec: CampaignSpec) -> None:
    c = spec.compare
    if c is None:
        return
    for label, p in (("path", c.path), ("x", c.x), ("series", c.series)):
        if p is not None and p not in spec.varied:
            raise AerotowError(
                f"compare.{label} = {p!r}: not a varied path (varied: {', '.join(spec.varied)})"
            )


def check_spec(spec: CampaignSpec, source: str = "campaign") -> Scenario:
    """Check every path of ``spec`` against its base scenario; returns the base scenario."""
    base = load_scenario(spec.scenario)
    for block, paths in (
        ("set", spec.set),
        ("grid", spec.grid),
        ("zip", spec.zip),
        ("random.fields", spec.random.fields),
    ):
        for p in paths:
            check_path(p, base, f"{source}: {block}")
    seen: dict[str, str] = {}
    for block, paths in (("set", spec.set), ("grid", spec.grid), ("zip", spec.zip)):
        for p in paths:
            if p in seen:
                raise AerotowError(f"{source}: path {p!r} is in both {seen[p]} and {block}")
            seen[p] = block
    for p in spec.random.fields:
        if p in seen:
            raise AerotowError(f"{source}: path {p!r} is in both {seen[p]} and random.fields")
    if spec.random.fields and spec.random.n == 0:
        raise AerotowError(f"{source}: random.n = 0 with random.fields given: draw at least one")
    block = spec.seed_path
    if block is not None and spec.seeds_given:
        raise AerotowError(
            f"{source}: {block}.seed and seeds: the path 'seed' sets each run's seed; leave "
            "seeds out (or vary seeds, not the path)"
        )
    _check_compare(spec)
    return base


def builtin_names() -> list[str]:
    """Names of the built-in campaigns (the YAML files in ``aerotow/data/campaigns``).

    Returns:
        names: sorted, without the ``.yaml`` suffix; each loads with ``load_campaign(name)``.
    """
    return builtin_yaml_names("campaigns")


def spec_from_dict(data: object, source: str = "campaign") -> CampaignSpec:
    """A validated campaign from parsed YAML/JSON data.

    Every path of ``set``, ``grid``, ``zip`` and ``random.fields`` is checked against the base
    scenario's schema before anything runs, so a typo fails at once, naming the nearest valid
    path.

    Args:
        data: the parsed document, a mapping of campaign fields (``CampaignSpec``).
        source: where it came from (a file name), the prefix of every error message.

    Returns:
        spec: the campaign.

    Raises:
        AerotowError: one line for the first problem: an unknown or ill-typed field, a path that
            is not a scenario field, a path varied in two blocks, ``random.fields`` with
            ``random.n = 0``, a ``compare`` path that is not varied, or a base scenario that
            cannot be loaded.
    """
    spec = validate_mapping(CampaignSpec, data, source, "of campaign fields")
    check_spec(spec, source)
    return spec


def load_campaign(name_or_path: str | Path) -> CampaignSpec:
    """A built-in campaign by name (``aerotow/data/campaigns``) or a YAML file.

    A scenario file named (relatively) in a campaign file is found beside the campaign file, not
    in the current directory.

    Args:
        name_or_path: a name of ``builtin_names()`` or a path to a campaign YAML file.

    Returns:
        spec: the validated campaign.

    Raises:
        AerotowError: neither a built-in name nor a readable file, not YAML, or refused by
            ``spec_from_dict``.
    """
    doc = load_named_yaml(name_or_path, "campaigns", "campaign")
    data = doc.data
    if isinstance(data, dict):
        data = {**data, **_beside(data, doc)}
    return spec_from_dict(data, doc.source)


def _beside(data: dict, doc: NamedYaml) -> dict:
    """Scenario files named in the campaign file, relative to it (built-in names unchanged)."""
    out: dict = {}

    def fix(v):
        if isinstance(v, str) and v.endswith((".yaml", ".yml")):
            return doc.beside(v)
        return v

    if "scenario" in data:
        out["scenario"] = fix(data["scenario"])
    for block in ("grid", "zip"):
        if isinstance(data.get(block), dict) and isinstance(data[block].get("scenario"), list):
            out[block] = {**data[block], "scenario": [fix(v) for v in data[block]["scenario"]]}
    # a team file set or varied by the campaign is found beside it too
    for block in ("set", "grid", "zip"):
        values = out.get(block, data.get(block))
        if not isinstance(values, dict):
            continue
        fixed = dict(values)
        if "team" in fixed:
            team = fixed["team"]
            fixed["team"] = (
                [fix(v) for v in team] if block != "set" and isinstance(team, list) else fix(team)
            )
        if fixed != values:
            out[block] = fixed
    return out
