"""What a run leaves behind, typed: ``RunSummary`` (``summary.json``); ``load_run`` (in
``aerotow.sim.folders``, the one reader of run folders) reads a run folder back.

A run folder holds ``scenario.yaml`` (the fully resolved scenario: every field, the team and the
vehicle written out, seed and duration as run), ``log.parquet`` (columns: ``aerotow.sim.columns``)
and ``summary.json``. A run killed outright leaves ``log.partial.arrows`` instead of the last two;
``load_run`` recovers every complete block of it (``summary`` is then None).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import BaseModel, ConfigDict

from aerotow.sim.scenario_sections import ControlMode

if TYPE_CHECKING:
    pass

SUMMARY = "summary.json"
SCENARIO = "scenario.yaml"


class _Record(BaseModel):
    # summaries written by other versions may carry more keys: read what is known
    model_config = ConfigDict(extra="ignore", frozen=True)


class Snap(_Record):
    """A cable becoming taut at ``t`` (s): the cables that did."""

    t: float
    cables: list[int]


class Hold(_Record):
    """Mean errors over the second half of a hold of the commanded ``pose`` (x y z m, roll pitch
    yaw rad), and the largest tension over that second half (N)."""

    hold: int
    pose: list[float]
    payload_position_error_m: float
    payload_orientation_error_rad: float
    robot_error_m: float
    max_tension_n: float


class Recovery(_Record):
    """How the payload came back after ``event`` (ending at ``t``, s); see
    ``aerotow.sim.metrics.recovery``."""

    event: str
    t: float
    baseline_error_m: float | None = None
    peak_error_m: float | None = None
    peak_time_s: float | None = None
    time_constant_s: float | None = None
    within_5cm_after_s: float | None = None
    within_1cm_after_s: float | None = None
    returned_within_5cm: bool | None = None
    returned_within_1cm: bool | None = None


class Frequencies(_Record):
    """Natural frequencies (Hz) measured from the swing of a run with the robots held, against
    those the stability analysis predicts."""

    predicted: list[float]
    measured: list[float]
    relative_difference: list[float]
    spectral_resolution_hz: float


class ContactCount(_Record):
    """Contacts of one kind over a run: samples (at the log rate) in contact, onsets, and the time
    of the first onset (s; None: never)."""

    onsets: int
    samples: int
    first_s: float | None = None


class TrajectoryFlight(_Record):
    """How the payload tracked a planned trajectory (``Scenario.trajectory``) over its segment
    (``t_start_s`` to ``t_end_s``): errors against the planned pose, the robots' least separation."""

    t_start_s: float
    t_end_s: float
    samples: int
    payload_position_error_max_m: float
    payload_position_error_rms_m: float
    payload_orientation_error_max_rad: float
    payload_orientation_error_rms_rad: float
    min_separation_m: float


class Clearance(_Record):
    """Least distance (m) of the robots' spheres, the cables and the plate from the obstacles and
    walls over the airborne part of a run."""

    robots_m: float
    cables_m: float
    plate_m: float
    min_clearance_m: float


class RunSummary(_Record):
    """A run's summary, as ``summary.json`` holds it (``RunResult.summary``, ``LoadedRun.summary``).

    Errors are of the payload against its commanded pose, rms over the log's rows. Summaries
    written by other versions may carry more keys: those are ignored.

    Attributes:
        scenario: the scenario's name.
        seed: the seed the run used.
        control_mode: the control mode it flew (None: a summary of an older version).
        interrupted: the run was stopped by Ctrl-C or SIGTERM.
        diverged: why the run was stopped (a non-finite or unstable state, or a payload the team
            could not hold), else None.
        sim_time_s: simulated time, s.
        wall_time_s: wall-clock time of the stepping, s.
        real_time_factor: simulated over wall-clock time.
        payload_position_error_rms_m: rms payload position error, m.
        payload_orientation_error_rms_rad: rms payload orientation error, rad.
        max_tension_n: the largest cable tension over the whole run, N.
        max_tension_t_s: when it was reached, s.
        max_tension_phase: the schedule's phase it was reached in.
        max_tension_holds_n: the largest tension over the second halves of the holds only, N
            (None: no hold reached).
        min_separation_m: the robots' least centre distance over the whole run, m.
        min_separation_t_s: when it was reached, s.
        slack_events: how many times a cable went from taut to slack (summed over cables).
        snap_events: how many times a cable went from slack to taut (summed over cables).
        snaps: the log rows where cables went taut, with which (the first 1000).
        log_rows: rows in the log.
        holds: per hold, the errors over its second half.
        recoveries: per disturbance or fault, how the payload came back.
        statics_tensions_n: (n,) the statics tensions at the configuration, N.
        natural_frequencies_hz: with the robots held, the swing's measured frequencies against
            the stability analysis's (None otherwise).
        contacts: per kind (robot_floor, payload_floor, robot_payload, robot_robot): samples in
            contact, onsets and the first onset.
        obstacle_contact_samples: log samples with a contact against an obstacle box (None:
            no obstacles).
        trajectory: how the payload tracked a planned trajectory (None: none flown).
        clearance: the least distance from the obstacles and walls (None: none).
    """

    scenario: str
    seed: int | None = None
    control_mode: ControlMode | None = None
    interrupted: bool
    diverged: str | None = None
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float
    payload_position_error_rms_m: float
    payload_orientation_error_rms_rad: float
    max_tension_n: float
    max_tension_t_s: float | None = None
    max_tension_phase: str | None = None
    max_tension_holds_n: float | None = None
    min_separation_m: float
    min_separation_t_s: float | None = None
    slack_events: int
    snap_events: int
    snaps: list[Snap]
    log_rows: int
    holds: list[Hold]
    recoveries: list[Recovery]
    statics_tensions_n: list[float]
    natural_frequencies_hz: Frequencies | None = None
    #: per kind: robot_floor, payload_floor, robot_payload, robot_robot
    contacts: dict[str, ContactCount] = {}
    # runs with obstacles or a planned trajectory (None otherwise): log samples with a contact
    # against a box, the tracking of the plan, the clearance from the boxes
    obstacle_contact_samples: int | None = None
    trajectory: TrajectoryFlight | None = None
    clearance: Clearance | None = None

    def to_dict(self) -> dict:
        """Plain JSON-ready values (the layout of summary.json)."""
        return self.model_dump(mode="python")

    @classmethod
    def read(cls, path: Path) -> RunSummary:
        """Read a summary.json, checked.

        Args:
            path: the summary.json file.

        Returns:
            The summary.

        Raises:
            AerotowError: a missing, oversized, non-UTF-8 or non-JSON file, or a field of the
                wrong type (a ``snaps`` list of numbers): one line naming the file and the field.
        """
        from pydantic import ValidationError

        from aerotow.errors import AerotowError
        from aerotow.io import pydantic_message, read_json_object, shown_path

        data = read_json_object(path, "run summary")
        try:
            return cls.model_validate(data)
        except ValidationError as err:
            raise AerotowError(pydantic_message(err, shown_path(path))) from None

    def write(self, folder: Path) -> Path:
        """Write ``folder/summary.json`` atomically (temporary file and rename).

        Args:
            folder: the run folder.

        Returns:
            The path written.
        """
        from aerotow.io import atomic_write

        text = json.dumps(self.to_dict(), indent=2)
        return atomic_write(Path(folder) / SUMMARY, lambda f: f.write(text), "w")
