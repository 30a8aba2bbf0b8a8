"""The columns of a run's log (``log.parquet``), defined once: the recorder writes them, the
figures and ``load_run`` read them, other tools (replay, campaigns) name them from here.

One row per log sample: ``t`` (s); the payload's position ``payload_x..z`` (m), quaternion
``payload_qw..qz`` (body to world), velocity ``payload_vx..vz`` (world, m/s) and angular velocity
``payload_wx..wz`` (MuJoCo's free-joint convention: body frame, rad/s); per robot i its position
``robot{i}_x..z``, quaternion ``robot{i}_qw..qz``, inputs ``robot{i}_nu1..nu4``, its cable's
``tension{i}`` (N) and ``taut{i}`` (1.0 or 0.0); then the commands: the payload pose
``payload_ref_x..z``, ``payload_ref_qw..qz`` and every robot's reference ``robot{i}_ref_x..z``.
"""

from __future__ import annotations

XYZ = ("x", "y", "z")
QUAT = ("qw", "qx", "qy", "qz")
NU = ("nu1", "nu2", "nu3", "nu4")

PAYLOAD_POSITION = [f"payload_{k}" for k in XYZ]
PAYLOAD_QUATERNION = [f"payload_{k}" for k in QUAT]
PAYLOAD_VELOCITY = [f"payload_v{k}" for k in XYZ]
PAYLOAD_ANGULAR_VELOCITY = [f"payload_w{k}" for k in XYZ]
PAYLOAD_REF_POSITION = [f"payload_ref_{k}" for k in XYZ]
PAYLOAD_REF_QUATERNION = [f"payload_ref_{k}" for k in QUAT]


def robot_position(i: int) -> list[str]:
    return [f"robot{i}_{k}" for k in XYZ]


def robot_quaternion(i: int) -> list[str]:
    return [f"robot{i}_{k}" for k in QUAT]


def robot_inputs(i: int) -> list[str]:
    return [f"robot{i}_{k}" for k in NU]


def robot_reference(i: int) -> list[str]:
    return [f"robot{i}_ref_{k}" for k in XYZ]


def tension(i: int) -> str:
    return f"tension{i}"


def taut(i: int) -> str:
    return f"taut{i}"


def columns(n: int) -> list[str]:
    """Every log column for n robots, in the order of the table."""
    cols = ["t", *PAYLOAD_POSITION, *PAYLOAD_QUATERNION, *PAYLOAD_VELOCITY]
    cols += PAYLOAD_ANGULAR_VELOCITY
    for i in range(n):
        cols += robot_position(i) + robot_quaternion(i) + robot_inputs(i) + [tension(i), taut(i)]
    cols += PAYLOAD_REF_POSITION + PAYLOAD_REF_QUATERNION
    cols += [c for i in range(n) for c in robot_reference(i)]
    return cols


def robot_count(names) -> int:
    """The number of robots of a log, from its column names."""
    return sum(1 for c in names if c.startswith("tension"))
