"""The contact gate: MuJoCo's contact work is skipped while no contact pair can touch.

At each motion-capture sample the gate decides whether any explicit contact pair (ground, rotor
disks, the payload's rods or slab) can come within 10 cm before the next sample, from the geoms'
positions, bounding radii and the fastest joint speed (``_contact_kernel.pair_contact_possible``),
and the obstacle and wall boxes the same way (``obstacles.ObstacleGate``); MuJoCo's contact flag
is switched only when the answer changes. A pair that cannot touch yields no contact, so results
are identical with the gate on and off (tests/test_fidelity.py, tests/test_loop_parts.py). The
gate also counts the log samples in contact with a box.
"""

from __future__ import annotations

import mujoco
import numpy as np

#: m: a pair closer than this (plus what the fastest joint can cover in one period) keeps contacts on.
MARGIN_M = 0.1


class ContactGate:
    """Switches MuJoCo's contact flag at motion-capture samples; counts samples touching a box.

    A context manager: on exit the model's contact flag is put back as it was on entry (the gate
    changes the model's options while it runs).

    Attributes:
        gated: whether the gate acts (asked for, and the model has contact pairs).
        on: whether MuJoCo's contact work is on now.
        obstacles: the boxes' gate (``obstacles.ObstacleGate``), or None without boxes.
        box_contact_samples: log samples in contact with a box so far.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        enabled: bool,
        boxes,
        period: float,
        compiled: bool = True,
    ):
        """Args:
        model, data: the run's MuJoCo model and data.
        enabled: skip contact work while nothing can touch (``physics.skip_far_contacts``).
        boxes: the obstacles and walls (``obstacles.Boxes``), or None.
        period: s between motion-capture samples (the gate's horizon).
        compiled: decide with ``_contact_kernel.pair_contact_possible`` (numba), else with its
            twin (``_twins.PairContactCheck``, the same answers; ``aerotow.sim.kernels``).
        """
        m = model
        self.m, self.period = m, period
        self.gated = bool(enabled and m.npair > 0)
        self.on = True
        self._g1, self._g2 = m.pair_geom1.copy(), m.pair_geom2.copy()
        self._plane = m.geom_type[self._g1] == int(mujoco.mjtGeom.mjGEOM_PLANE)
        self._arm = float(np.linalg.norm(m.geom_pos[self._g2], axis=1).max()) if self.gated else 0.0
        self._rb = m.geom_rbound.copy()
        self._type, self._size = m.geom_type.copy(), m.geom_size.copy()
        self._xpos, self._xmat, self._qvel = data.geom_xpos, data.geom_xmat, data.qvel
        self._twin = self._kernel = None
        if compiled:
            from aerotow.sim._contact_kernel import pair_contact_possible

            self._kernel = pair_contact_possible
        else:
            from aerotow.sim._twins import PairContactCheck

            self._twin = PairContactCheck(
                self._type, self._size, self._g1, self._g2, self._rb, self._plane, self._arm,
                MARGIN_M,
            )  # fmt: skip
        self.obstacles = None
        if boxes is not None:
            from aerotow.sim.obstacles import ObstacleGate

            self.obstacles = ObstacleGate(m, boxes)
        self.box_contact_samples = 0
        self._saved_flags = int(m.opt.disableflags)

    def __enter__(self) -> ContactGate:
        self._saved_flags = int(self.m.opt.disableflags)
        return self

    def __exit__(self, *exc) -> None:
        self.m.opt.disableflags = self._saved_flags

    def update(self) -> None:
        """At a motion-capture sample: contacts on if a pair or a box can be touched before the
        next sample, off otherwise."""
        if not self.gated:
            return
        if self._twin is not None:
            need = self._twin(self._xpos, self._xmat, self._qvel, self.period)
        else:
            need = self._kernel(
                self._xpos, self._xmat, self._type, self._size, self._g1, self._g2, self._rb,
                self._plane, self._qvel, self.period, self._arm, MARGIN_M,
            )  # fmt: skip
        if self.obstacles is not None and not need:
            need = self.obstacles.near(
                self._xpos, float(np.abs(self._qvel).max()) * 2.0, self.period
            )
        if need != self.on:
            self.m.opt.disableflags ^= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
            self.on = need

    def count(self, data: mujoco.MjData) -> None:
        """At a log sample: count it if a contact involves a box."""
        if self.obstacles is not None and self.on and self.obstacles.touching(data):
            self.box_contact_samples += 1

    @property
    def obstacle_contacts(self) -> int | None:
        """Log samples in contact with a box (None: no boxes)."""
        return None if self.obstacles is None else self.box_contact_samples
