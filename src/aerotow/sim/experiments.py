"""The paper's experiments run as pairs: configuration-only control (the paper's) against the
payload-aware mode, same scenario and seed, with the numbers that compare them."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from aerotow.errors import AerotowError
from aerotow.sim.runner import run
from aerotow.sim.scenario import ControlMode, Scenario

#: The control modes an experiment compares, the paper's first.
MODES = tuple(ControlMode)


def with_mode(sc: Scenario, mode: ControlMode | str) -> Scenario:
    """The scenario in a control mode: the payload-aware outer loop switched on or off.

    Args:
        sc: the scenario.
        mode: a ``ControlMode`` (or its value, "configuration_only" or "payload_aware").

    Returns:
        The scenario with ``control.payload_aware.enabled`` set (its ``control_mode`` is
        ``mode``; the runs record it in their summaries), named "NAME (payload aware)" or
        "NAME (configuration only)" for the people who read the summaries and tables (the code
        reads the mode from the field, never from the name).

    Raises:
        AerotowError: an unknown mode.
    """
    try:
        mode = ControlMode(mode)
    except ValueError:
        raise AerotowError(
            f"mode = {mode!r}: one of {', '.join(m.value for m in ControlMode)}"
        ) from None
    aware = sc.control.payload_aware.model_copy(
        update={"enabled": mode is ControlMode.PAYLOAD_AWARE}
    )
    control = sc.control.model_copy(update={"payload_aware": aware})
    return sc.model_copy(update={"control": control, "name": f"{sc.name} ({mode.label})"})


@dataclass(frozen=True)
class ModeResult:
    """One control mode's run of an experiment. The first four are of its first recovery (None
    without a fault or push): peak payload error (m), time until the error stays within 5 cm and
    1 cm (s, None if it never does), fitted time constant (s); then the run's payload error rms
    (m), largest tension (N), smallest robot separation (m), and the worst hold's payload
    position (m) and orientation (rad) errors (None without holds)."""

    peak_error_m: float | None
    within_5cm_after_s: float | None
    within_1cm_after_s: float | None
    time_constant_s: float | None
    payload_position_error_rms_m: float
    max_tension_n: float
    min_separation_m: float
    worst_hold_position_error_m: float | None
    worst_hold_orientation_error_rad: float | None

    def to_dict(self) -> dict:
        return asdict(self)


def compare_modes(sc: Scenario, out: Path | None = None) -> dict[ControlMode, ModeResult]:
    """Run ``sc`` in both modes (``MODES``, same seed; with ``out``, into ``out/<mode>``); returns
    mode -> :class:`ModeResult` (a ``ControlMode`` is its value as a key too)."""
    result = {}
    for mode in MODES:
        res = run(with_mode(sc, mode), None if out is None else out / mode, progress=False)
        sm = res.summary
        rec = sm.recoveries[0] if sm.recoveries else None
        result[mode] = ModeResult(
            peak_error_m=rec and rec.peak_error_m,
            within_5cm_after_s=rec and rec.within_5cm_after_s,
            within_1cm_after_s=rec and rec.within_1cm_after_s,
            time_constant_s=rec and rec.time_constant_s,
            payload_position_error_rms_m=sm.payload_position_error_rms_m,
            max_tension_n=sm.max_tension_n,
            min_separation_m=sm.min_separation_m,
            worst_hold_position_error_m=max(
                (h.payload_position_error_m for h in sm.holds), default=None
            ),
            worst_hold_orientation_error_rad=max(
                (h.payload_orientation_error_rad for h in sm.holds), default=None
            ),
        )
    return result
