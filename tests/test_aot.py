"""Kernels compiled ahead of time (``aerotow._aot``): the same bits as the jitted kernels on the
arguments a plan gives them, arguments checked before they reach the extension, builds keyed by
their sources, and no numba in a process that only loads them."""

from __future__ import annotations

import importlib
import json
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from aerotow import _aot
from tests.fresh_python import SRC, fresh_python

PLAN_KERNELS = [
    "aerotow.plan._forces_kernel",
    "aerotow.plan._clearance_kernel",
    "aerotow.plan._topp_kernel",
    "aerotow.plan._evaluate_kernel",
]
KERNELS = [*PLAN_KERNELS, "aerotow.statics._direct_kernel"]

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler to build with")


def _same(a: object, b: object) -> bool:
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)
    return a == b or (a != a and b != b)


@pytest.mark.parametrize("module", KERNELS)
def test_module_is_built_and_exports_every_signature(module):
    """Every kernel module the plan command and its uniqueness helper load is built and serves
    each export ahead of time; the names not exported (the parallel kernels) and the constants
    are the jitted module's."""
    k = _aot.load(module)
    assert k.compiled_ahead, (
        _aot.build_dir(module).parent,
        list(_aot.build_dir(module).parent.iterdir()),
    )
    jit = importlib.import_module(module)
    for name in jit.AOT:
        assert getattr(k, name).__doc__.endswith("(aerotow._aot).")
    if module == "aerotow.plan._forces_kernel":
        assert k.OK == jit.OK == 0 and k.SLACK == jit.SLACK
        assert k.states_codes_parallel is jit.states_codes_parallel


@pytest.mark.parametrize("mission", ["transport-arena", "square-plate"])
def test_a_plan_gives_the_jitted_kernels_bits(monkeypatch, mission):
    """Every call a plan makes in its process (the validity checks of the smoothing and the
    timing, the time-optimal passes, the evaluation, the clearance, the uniqueness of its rest;
    the search's are in OMPL's child) to a kernel compiled ahead of time, repeated on the jitted
    kernel: the same outputs, bit for bit (a rounding difference would move the timing's
    repair, and the plan)."""
    from aerotow.plan.mission import load_mission
    from aerotow.plan.run import plan_mission

    calls: dict[str, list] = {}
    for module in KERNELS:
        k = _aot.load(module)
        assert k.compiled_ahead
        for name in importlib.import_module(module).AOT:
            fn = getattr(k, name)

            def record(*args, _fn=fn, _key=f"{module}.{name}"):
                out = _fn(*args)
                if len(calls.setdefault(_key, [])) < 40:
                    calls[_key].append((tuple(np.copy(a) if isinstance(a, np.ndarray) else a
                                              for a in args), out))  # fmt: skip
                return out

            monkeypatch.setattr(k, name, record)
    plan_mission(load_mission(mission), unique_samples=2)
    assert {"states_codes", "edge_code", "smallest", "passes", "robots_and_rates",
            "newton_batch_serial"} <= {key.rsplit(".", 1)[1] for key in calls}  # fmt: skip
    for key, rows in calls.items():
        module, name = key.rsplit(".", 1)
        jit = getattr(importlib.import_module(module), name)
        for args, out in rows:
            assert _same(out, jit(*args)), key


def test_serial_newton_is_the_parallel_one():
    """The direct problem's serial Newton (compiled ahead of time) and the threaded one give the
    same roots from the same random starts, bit for bit."""
    from aerotow.model import paper_team
    from aerotow.statics import _direct_kernel as jit
    from aerotow.statics.equilibrium import length_scale

    team = paper_team()
    rng = np.random.default_rng(3)
    S = 64
    att = np.ascontiguousarray(team.payload.attachments - team.payload.com)
    q = att + np.array([0.1, -0.2, 1.8]) + 0.2 * rng.standard_normal((3, 3))
    r0 = rng.standard_normal((S, 3)) * 0.2 + [0.0, 0.0, 1.0]
    R0 = np.ascontiguousarray(np.broadcast_to(np.eye(3), (S, 3, 3)))
    lam0 = np.abs(rng.standard_normal((S, 3)))
    args = (att, q, team.cable_lengths.copy(), np.arange(3, dtype=np.int64), team.weight,
            length_scale(team), 1e-12, 60, np.zeros((0, 12)))  # fmt: skip
    par = jit.newton_batch(r0, R0, lam0, *args)
    ahead = _aot.load("aerotow.statics._direct_kernel").newton_batch_serial(r0, R0, lam0, *args)
    assert par[4].any()  # some starts converge
    assert _same(par, ahead)


def test_arguments_are_checked_before_the_extension():
    """The extension checks nothing (a wrong dtype would crash the process): the guard converts
    a strided or integer array to the signature's C-contiguous dtype (the same result) and
    refuses a wrong number of dimensions or arguments with a TypeError."""
    k = _aot.load("aerotow.plan._clearance_kernel")
    rng = np.random.default_rng(0)
    robots = rng.standard_normal((5, 3, 3))
    att = rng.standard_normal((5, 3, 6))[:, :, ::2]  # strided
    tri = np.array([[0, 1, 2]])
    lo, hi = np.zeros((2, 3)), np.ones((2, 3))
    got = k.clearances(robots, att, tri.astype(np.int32), lo, hi)
    want = importlib.import_module("aerotow.plan._clearance_kernel").clearances(
        robots, np.ascontiguousarray(att), tri, lo, hi
    )
    assert _same(got, want)
    with pytest.raises(TypeError, match="argument 0 has 2 dimensions, not 3"):
        k.clearances(robots[0], att, tri, lo, hi)
    with pytest.raises(TypeError, match="missing 1 required positional argument"):
        k.clearances(robots, att, tri, lo)


def test_bound_constants_are_checked_once_and_the_call_is_the_kernels():
    """``Bound``: the checker's constants bound (checked and converted once), the leading
    arguments checked per call; the same codes as the unbound kernel, a bound constant of the
    wrong shape refused at binding, and it pickles (a helper process gets the plan's checker)."""
    import pickle

    from aerotow.plan.forces import ForceChecker
    from aerotow.plan.mission import load_mission
    from aerotow.plan.run import mission_team

    m = load_mission("square-plate")
    chk = ForceChecker.of(mission_team(m), m)
    rng = np.random.default_rng(1)
    S = np.zeros((50, chk.dim))
    S[:, 2] = 1.5
    S[:, :6] += 0.1 * rng.standard_normal((50, 6))
    module = "aerotow.plan._forces_kernel"
    codes = _aot.Bound(module, "states_codes", *chk.consts)
    want = _aot.load(module).states_codes(S, np.zeros((0, 6)), *chk.consts)
    assert _same(codes(S, np.zeros((0, 6))), want)
    assert _same(codes(np.asfortranarray(S), np.zeros((0, 6), np.float32)), want)  # converted
    assert _same(pickle.loads(pickle.dumps(codes))(S, np.zeros((0, 6))), want)
    with pytest.raises(TypeError, match="argument 0 has 1 dimensions, not 2"):
        codes(S[0], np.zeros((0, 6)))
    with pytest.raises(TypeError, match="argument 2 has 3 dimensions, not 2"):
        _aot.Bound(module, "states_codes", chk.consts[0][None], *chk.consts[1:])


PROBE = """
from numba import njit

SCALE = 3

AOT = {"axpy": "f8[::1](f8, f8[::1], f8[::1])"}


@njit(cache=True, error_model="numpy")
def axpy(a, x, y):
    return a * x / y + SCALE
"""


def _probe(tmp_path, text: str) -> dict:
    """Build and load the probe kernel module in a fresh interpreter (AEROTOW_AOT_DIR in
    tmp_path); returns what that process saw."""
    pkg = tmp_path / "src" / "aotprobe"
    pkg.mkdir(parents=True, exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "_k.py").write_text(textwrap.dedent(text))
    code = (
        "import json, sys\n"
        "import numpy as np\n"
        "from aerotow import _aot\n"
        "k = _aot.load('aotprobe._k')\n"
        "a = k.axpy(2.0, np.array([1.0, 2.0]), np.array([0.0, 4.0])).tolist()\n"
        "print(json.dumps({'ahead': k.compiled_ahead, 'numba': 'numba' in sys.modules,"
        " 'out': a, 'dir': str(_aot.build_dir('aotprobe._k')), 'scale': k.SCALE}))\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([SRC, str(tmp_path / "src")]),
           "AEROTOW_AOT_DIR": str(tmp_path / "aot")}  # fmt: skip
    for _ in range(2):  # the first builds (numba loaded), the second only loads
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             env=env, timeout=300)  # fmt: skip
        assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_build_is_loaded_without_numba_and_rebuilt_when_its_source_changes(tmp_path):
    """A process that loads a built kernel imports no numba and gets the jitted semantics
    (error_model numpy: a division by zero is inf, not an exception); an edit of the kernel's
    source is a new key, so the next process builds it again and runs the new code."""
    first = _probe(tmp_path, PROBE)
    assert first["ahead"] and not first["numba"]
    assert first["out"] == [float("inf"), 4.0] and first["scale"] == 3
    second = _probe(tmp_path, PROBE.replace("SCALE = 3", "SCALE = 5"))
    assert second["ahead"] and second["out"] == [float("inf"), 6.0]
    assert second["dir"] != first["dir"]
    # the older build of the same module is removed when the new one is in place
    assert sorted(p.name for p in (tmp_path / "aot").iterdir()) == [second["dir"].rsplit("/", 1)[1]]


def test_a_failed_build_falls_back_to_the_jit_and_says_why(tmp_path):
    """A signature the compiler cannot take (here an 'A'-layout array) fails the build: the
    module's functions come from the jitted module (the same results), the reason is kept
    beside the build, and the next process does not try again."""
    bad = PROBE.replace('"f8[::1](f8, f8[::1], f8[::1])"', '"f8[:](f8, f8[:], f8[:])"')
    seen = _probe(tmp_path, bad)
    assert not seen["ahead"] and seen["numba"]
    assert seen["out"] == [float("inf"), 4.0]
    (note,) = (tmp_path / "aot").glob("*.failed.txt")
    assert "must be C-contiguous" in note.read_text()


def test_switched_off_by_the_environment():
    """AEROTOW_AOT=0: every kernel is the jitted module's (numba loaded)."""
    out = fresh_python(
        "import os, sys\n"
        "os.environ['AEROTOW_AOT'] = '0'\n"
        "from aerotow import _aot\n"
        "k = _aot.load('aerotow.plan._topp_kernel')\n"
        "print(k.compiled_ahead, 'numba' in sys.modules)\n"
        "print(k.passes.__module__, 'numba' in sys.modules)\n"
    )
    # nothing is loaded until a kernel is asked for, then the jitted module
    assert out.split() == ["False", "False", "aerotow.plan._topp_kernel", "True"]
