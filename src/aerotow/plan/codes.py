"""The validity codes the planning kernels return, without the kernels: a caller names a code
(a message, a count) without loading numba or a compiled module (``aerotow._aot``)."""

from __future__ import annotations

# any team (aerotow.plan._forces_kernel)
(
    OK,
    BELOW,
    SLACK,
    OVERLOAD,
    THRUST,
    SEPARATION,
    UNSTABLE,
    ROOM,
    OBST_ROBOT,
    OBST_CABLE,
    OBST_PLATE,
) = range(11)
NCODES = 11

# three robots in the paper's chart (aerotow.plan._validity_kernel)
(
    Q3_OK,
    Q3_FLIPPED,
    Q3_SLACK,
    Q3_OVERLOAD,
    Q3_SEPARATION,
    Q3_UNSTABLE,
    Q3_ROOM,
    Q3_OBST_ROBOT,
    Q3_OBST_CABLE,
    Q3_OBST_PLATE,
) = range(10)
