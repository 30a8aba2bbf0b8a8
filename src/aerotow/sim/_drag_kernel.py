"""The quadratic drag of one model state, compiled (numba): at the motion-capture rate inside a
~100x real-time loop the numpy form (``mjcf.quadratic_drag_wrench``) costs as much as the physics.
A test checks the two against each other."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def add_quadratic_drag(
    xfrc, qpos, qvel, q0, v0, payload_body, robot_body, robot_dof, c_robot, c_pay, c_rot
):
    """In place: xfrc[payload_body] += the payload's drag (force along its body axes,
    -c_pay |v_k| v_k, torque -c_rot |w_k| w_k, both rotated to the world), xfrc[robot_body[i]] +=
    -c_robot |v_k| v_k with v the robot's world velocity (dofs robot_dof[i, :3]).

    xfrc: (nbody, 6); qpos, qvel: MuJoCo state; q0, v0: the payload's free-joint addresses;
    robot_dof: (n, >= 3) int; c_*: (3,)."""
    w, x, y, z = qpos[q0 + 3], qpos[q0 + 4], qpos[q0 + 5], qpos[q0 + 6]
    R = (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )
    for k in range(3):
        # body-frame velocity component k: (R^T v)_k
        vb = R[0][k] * qvel[v0] + R[1][k] * qvel[v0 + 1] + R[2][k] * qvel[v0 + 2]
        f = -c_pay[k] * abs(vb) * vb
        wb = qvel[v0 + 3 + k]
        t = -c_rot[k] * abs(wb) * wb
        for r in range(3):
            xfrc[payload_body, r] += R[r][k] * f
            xfrc[payload_body, 3 + r] += R[r][k] * t
    for i in range(robot_body.shape[0]):
        for k in range(3):
            v = qvel[robot_dof[i, k]]
            xfrc[robot_body[i], k] += -c_robot[k] * abs(v) * v
