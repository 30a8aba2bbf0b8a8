"""Which kernels a run calls: numba's compiled ones, or their pure-Python twins.

The event loop's per-event work (the motion-capture estimate, the contact gate, the drag, the
avoidance field and the position law) is compiled with numba, a few microseconds per call. But
loading a compiled kernel, even from numba's cache, loads numba and its whole registry (and,
through it, ``scipy.linalg``): about 0.4 s of CPU time, more than the rest of
``aerotow simulate hover --duration 10`` without its figure. The twins (``sim._twins``,
``control._twins``) do the same operations in the same order in Python and numpy, so they give
the same numbers bit for bit (tests/test_twins.py), at some tens of microseconds more per event
for a team of three: a run shorter than ``COMPILED_FROM_S`` simulated seconds finishes sooner
with them than numba loads. A longer run loads the kernels before its stepping starts
(``load_compiled``), so its real-time factor is the compiled one.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from aerotow.sim.setup import Setup

#: s of simulated time from which a run uses the compiled kernels (shorter: the twins).
COMPILED_FROM_S = 30.0


def use_compiled(duration: float, compiled: bool | None = None) -> bool:
    """Whether a run of ``duration`` s calls the compiled kernels: ``compiled`` where given, else
    from ``COMPILED_FROM_S`` on."""
    return bool(compiled) if compiled is not None else duration >= COMPILED_FROM_S


def load_compiled(s: Setup) -> None:
    """Every compiled kernel a run of ``s`` calls, called once on small arrays, so that numba
    loads them (from its cache) before the stepping, not inside its timing."""
    from aerotow.control.avoidance import repulsion
    from aerotow.control.position import ControllerState, PIDGains, Reference, position_control
    from aerotow.sim._contact_kernel import pair_contact_possible
    from aerotow.sim._drag_kernel import add_quadratic_drag
    from aerotow.sim._estimate_kernel import mocap_update

    z = np.zeros((2, 3))
    mocap_update(z, z, z.copy(), z.copy(), np.zeros(0), 0.5, 1.0)
    # the types the run passes (MuJoCo's geom ids are int32): one specialisation to load
    ids = np.zeros(1, dtype=np.int32)
    pair_contact_possible(
        z, np.zeros((2, 9)), np.zeros(2, dtype=np.int32), z.copy(), ids, ids, np.ones(2),
        np.zeros(1, dtype=bool), np.zeros(3), 0.01, 1.0, 0.1,
    )  # fmt: skip
    c3 = np.zeros(3)
    add_quadratic_drag(
        np.zeros((2, 6)), np.zeros(7), np.zeros(6), 0, 0, 1, np.zeros(1, dtype=np.int64),
        np.zeros((1, 6), dtype=np.int32), c3, c3, c3,
    )  # fmt: skip
    repulsion(z, np.ones(2), velocities=z)  # with braking
    repulsion(z, np.ones(2))
    position_control(
        s.vehicle, PIDGains(), ControllerState(), z, z, np.zeros(2), Reference(z, z, z, z),
        dt=0.05, gravity=9.81,
    )  # fmt: skip
