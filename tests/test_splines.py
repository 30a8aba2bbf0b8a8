"""The timing's splines and running minima (``aerotow.plan.splines``: scipy's compiled routines,
loaded without scipy's packages) against scipy's public functions, bit for bit, and the plan
command's process without scipy's packages."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import ndimage
from scipy.interpolate import BSpline, make_interp_spline

from aerotow.plan import splines
from tests.fresh_python import fresh_python


def test_the_compiled_routines_are_loaded():
    """On the scipy this project installs, the three routines load (no fall-back)."""
    for key in ("dierckx", "flapack", "nd_image"):
        assert splines._extension(key) is not None, key


@pytest.mark.parametrize("k", [1, 3, 5])
@pytest.mark.parametrize("shape", [(), (4,), (2, 3)])
def test_interp_spline_is_make_interp_spline(k, shape):
    """Knots, coefficients, and values and derivatives up to the degree (inside, at the knots and
    beyond the ends) are make_interp_spline's, bit for bit, on uneven points and random values."""
    rng = np.random.default_rng(k + len(shape))
    x = np.cumsum(rng.uniform(0.05, 1.0, 40))
    y = rng.standard_normal((40, *shape))
    ours, ref = splines.interp_spline(x, y, k), make_interp_spline(x, y, k=k)
    assert np.array_equal(ours.t, ref.t) and np.array_equal(ours.c, ref.c)
    xs = np.concatenate([np.linspace(x[0] - 1, x[-1] + 1, 301), x])
    for nu in range(k + 1):
        a, b = ours(xs, nu), ref(xs, nu)
        assert a.shape == b.shape == xs.shape + shape
        assert np.array_equal(a, b), nu
    assert np.array_equal(ours(2.5), ref(2.5))  # a scalar


def test_basis_element_is_scipys():
    """The quintic B-spline kernel of the smoothing: BSpline.basis_element's, nan outside."""
    t = np.linspace(-3.0, 3.0, 7)
    xs = np.linspace(-3.5, 3.5, 999)
    a = splines.basis_element(t, extrapolate=False)(xs)
    b = BSpline.basis_element(t, extrapolate=False)(xs)
    assert np.array_equal(a, b, equal_nan=True) and np.isnan(a).any()


@pytest.mark.parametrize("mode", ["nearest", "reflect"])
def test_filters_are_ndimages(mode):
    rng = np.random.default_rng(1)
    x = rng.standard_normal(500)
    b = rng.random(500) < 0.05
    for size in (1, 5, 129, 1025):
        assert np.array_equal(
            splines.minimum_filter1d(x, size, mode), ndimage.minimum_filter1d(x, size, mode=mode)
        )
        got = splines.maximum_filter1d(b, size, mode)
        assert got.dtype == bool
        assert np.array_equal(got, ndimage.maximum_filter1d(b, size, mode=mode))


def test_bad_points_are_refused():
    x = np.array([0.0, 1.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    with pytest.raises(ValueError, match="must increase strictly"):
        splines.interp_spline(x, np.zeros(7), 5)
    with pytest.raises(ValueError, match="infs or nans"):
        splines.interp_spline(np.arange(7.0), np.r_[np.zeros(6), np.nan], 5)


def test_plan_command_imports_no_scipy_package(tmp_path):
    """``aerotow plan`` times the path with scipy's three compiled routines and imports none of
    scipy's packages (scipy.interpolate, scipy.ndimage, scipy.linalg)."""
    out = fresh_python(
        "import json, sys\n"
        "from aerotow.cli.main import main\n"
        f"rc = main(['plan', 'reorient', '--out', {str(tmp_path / 'p')!r}])\n"
        "print(json.dumps([rc, sorted(m for m in sys.modules if m.startswith('scipy'))]))\n"
    )
    rc, mods = json.loads(out.strip().splitlines()[-1])
    assert rc == 0
    assert mods == [
        "scipy.interpolate._dierckx",
        "scipy.linalg._flapack",
        "scipy.ndimage._nd_image",
    ]


def test_a_scipy_whose_routines_differ_gets_the_public_functions(monkeypatch):
    """Where a routine fails its known-answer check at load (another scipy's arguments), the
    public functions serve: the same splines, values and minima."""
    from aerotow import _scipy

    monkeypatch.setattr(_scipy, "_cache", {})
    monkeypatch.setitem(splines._CHECKS, "dierckx", lambda m: m.no_such_routine)
    monkeypatch.setitem(splines._CHECKS, "nd_image", lambda m: m.no_such_routine)
    assert splines._extension("dierckx") is None and splines._extension("nd_image") is None
    rng = np.random.default_rng(4)
    x, y = np.cumsum(rng.uniform(0.1, 1.0, 30)), rng.standard_normal((30, 2))
    s, ref = splines.interp_spline(x, y, 5), make_interp_spline(x, y, k=5)
    xs = np.linspace(x[0], x[-1], 97)
    for nu in range(4):
        assert np.array_equal(s(xs, nu), ref(xs, nu))
    v = rng.standard_normal(200)
    assert np.array_equal(
        splines.minimum_filter1d(v, 9, "nearest"), ndimage.minimum_filter1d(v, 9, mode="nearest")
    )
