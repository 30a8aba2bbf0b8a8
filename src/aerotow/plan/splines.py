"""The smoothing's and the timing's splines and running minima, by scipy's own compiled routines
without importing scipy's packages.

The timing interpolates quintic B-splines (``scipy.interpolate.make_interp_spline``: knots "not
a knot", the banded collocation system solved by LAPACK's ``gbsv``), evaluates them and their
derivatives (``BSpline.__call__``) and takes running minima and maxima
(``scipy.ndimage.minimum_filter1d``). Importing ``scipy.interpolate`` and ``scipy.ndimage`` for
that costs 0.4 CPU-s (they import scipy.linalg, scipy.special, scipy.optimize and
scipy.spatial, and parse hundreds of docstrings), most of the plan command's wait after the
search. The routines themselves are three compiled modules: ``scipy.interpolate._dierckx``
(collocation, evaluation), ``scipy.linalg._flapack`` (``dgbsv``) and ``scipy.ndimage._nd_image``
(the filters), which import nothing but numpy. They are loaded here from scipy's installation
on their own (10 ms, registered under their names, so a later ``import scipy.interpolate`` uses
the same modules) and called with the arguments scipy's Python code gives them, so the splines,
their values and the filters are scipy's to the bit (``tests/test_splines.py``: against the
public functions). Where they cannot be loaded (another scipy layout), the public functions
serve.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from aerotow._scipy import compiled_module

_EXTENSIONS = {
    "dierckx": "scipy.interpolate._dierckx",
    "flapack": "scipy.linalg._flapack",
    "nd_image": "scipy.ndimage._nd_image",
}


def _extension(key: str) -> ModuleType | None:
    """scipy's compiled module (``_EXTENSIONS``), loaded without its package and checked
    (``aerotow._scipy``); None where it cannot be (the callers then use scipy's public
    functions)."""
    return compiled_module(_EXTENSIONS[key], _CHECKS[key])


def load_routines() -> None:
    """Load (and check) every routine here now, e.g. while another process works."""
    for key in _EXTENSIONS:
        _extension(key)


def _check_dierckx(m: ModuleType) -> None:
    # the linear spline through (0, 0) and (1, 2) at 0.25; the collocation of its two points
    out = m.evaluate_spline(np.array([0.0, 0.0, 1.0, 1.0]), np.array([[0.0], [2.0]]), 1,
                            np.array([0.25]), 0, True)  # fmt: skip
    ab = np.zeros((4, 2), order="F")  # LAPACK's band storage: the diagonal in row 2
    m._coloc(np.array([0.0, 1.0]), np.array([0.0, 0.0, 1.0, 1.0]), 1, ab.T, 0)
    assert (
        out.shape == (1, 1) and out[0, 0] == 0.5 and ab.tolist() == [[0, 0], [0, 0], [1, 1], [0, 0]]
    )


def _check_flapack(m: ModuleType) -> None:
    _, _, x, info = m.dgbsv(0, 0, np.array([[2.0]], order="F"), np.array([[1.0]]))
    assert info == 0 and x[0, 0] == 0.5


def _check_nd_image(m: ModuleType) -> None:
    x, out = np.array([3.0, 1.0, 2.0, 5.0]), np.zeros(4)
    m.min_or_max_filter1d(x, 3, 0, out, 0, 0.0, 0, 1)
    assert out.tolist() == [1.0, 1.0, 1.0, 2.0]


# each routine's call, on a case whose answer is known: a scipy whose routines take other
# arguments fails it at load, and the public functions serve instead of a wrong call
_CHECKS = {"dierckx": _check_dierckx, "flapack": _check_flapack, "nd_image": _check_nd_image}


class Spline:
    """A B-spline u -> (d,) or scalar values: knots t (m,), coefficients c (m - k - 1, ...),
    degree k, like ``scipy.interpolate.BSpline`` (``extrapolate``: beyond the knots, the end
    polynomials; else nan). ``spline(x, nu)``: the nu-th derivative at x, shape x.shape + c's
    trailing shape."""

    __slots__ = ("_cc", "c", "extrapolate", "k", "t")

    def __init__(self, t: np.ndarray, c: np.ndarray, k: int, extrapolate: bool = True) -> None:
        c = np.ascontiguousarray(c)
        self.t, self.c, self.k, self.extrapolate = t, c, k, extrapolate
        self._cc = c.reshape(c.shape[0], -1)

    def __call__(self, x: np.ndarray | float, nu: int = 0) -> np.ndarray:
        x = np.asarray(x)
        shape = x.shape
        x = np.ascontiguousarray(x.ravel(), dtype=np.float64)
        ext = _extension("dierckx")
        if ext is None:
            from scipy.interpolate import BSpline

            out = BSpline.construct_fast(self.t, self.c, self.k, self.extrapolate)(x, nu)
            return out.reshape(shape + self.c.shape[1:])
        out = ext.evaluate_spline(self.t, self._cc, self.k, x, nu, self.extrapolate)
        return out.reshape(shape + self.c.shape[1:])


def _float(x: object) -> np.ndarray:
    x = np.ascontiguousarray(x)
    return x.astype(np.result_type(x.dtype, np.float64), copy=False)


def interp_spline(x: np.ndarray, y: np.ndarray, k: int) -> Spline:
    """The B-spline of odd degree k (1, 3, 5) through the points (x (m,), y (m, ...)), x strictly
    increasing: ``scipy.interpolate.make_interp_spline(x, y, k)`` (not-a-knot), the same knots
    and coefficients."""
    x, y = _float(x), _float(y)
    if not (np.isfinite(x).all() and np.isfinite(y).all()):
        raise ValueError("Array must not contain infs or nans.")
    if x.ndim != 1 or x.size != y.shape[0] or np.any(x[1:] <= x[:-1]):
        raise ValueError(f"interp_spline: x {x.shape} must increase strictly along y {y.shape}")
    if k == 1:
        return Spline(np.r_[x[0], x, x[-1]], np.ascontiguousarray(y), 1)
    if k % 2 != 1:
        raise ValueError(f"interp_spline: degree {k} must be odd")
    coloc, flapack = _extension("dierckx"), _extension("flapack")
    if coloc is None or flapack is None:
        from scipy.interpolate import make_interp_spline

        b = make_interp_spline(x, y, k=k)
        return Spline(np.asarray(b.t), np.asarray(b.c), k)
    # not-a-knot: the interior knots are the points but the (k - 1) / 2 next to either end
    k2 = (k + 1) // 2
    t = np.r_[(x[0],) * (k + 1), x.copy()[k2:-k2], (x[-1],) * (k + 1)]
    nt = t.size - k - 1
    ab = np.zeros((3 * k + 1, nt), dtype=np.float64, order="F")
    coloc._coloc(x, t, k, ab.T, 0)
    extra = int(np.prod(y.shape[1:]))
    rhs = np.empty((nt, extra), dtype=y.dtype)
    rhs[:] = y.reshape(-1, extra)
    _, _, c, info = flapack.dgbsv(k, k, ab, rhs, overwrite_ab=True, overwrite_b=True)
    if info > 0:
        raise np.linalg.LinAlgError("Colocation matrix is singular.")
    if info < 0:
        raise ValueError(f"illegal value in {-info}-th argument of internal gbsv")
    return Spline(t, np.ascontiguousarray(c.reshape((nt,) + y.shape[1:])), k)


def basis_element(t: np.ndarray, extrapolate: bool = True) -> Spline:
    """The B-spline basis function on the knots t (k + 2,): ``BSpline.basis_element``."""
    t = _float(t)
    k = t.shape[0] - 2
    t = np.r_[(t[0] - 1,) * k, t, (t[-1] + 1,) * k]
    c = np.zeros_like(t)
    c[k] = 1.0
    return Spline(t, c, k, extrapolate)


def _filter(x: np.ndarray, size: int, mode: str, minimum: bool) -> np.ndarray:
    ext = _extension("nd_image")
    if ext is None:
        from scipy import ndimage

        f = ndimage.minimum_filter1d if minimum else ndimage.maximum_filter1d
        return f(x, size, mode=mode)
    x = np.asarray(x)
    if size < 1:
        raise RuntimeError("incorrect filter size")
    out = np.zeros(x.shape, dtype=x.dtype)
    ext.min_or_max_filter1d(x, size, -1 % max(x.ndim, 1), out, _MODES[mode], 0.0, 0, int(minimum))
    return out


_MODES = {"nearest": 0, "wrap": 1, "reflect": 2, "mirror": 3, "constant": 4}


def minimum_filter1d(x: np.ndarray, size: int, mode: str = "reflect") -> np.ndarray:
    """The running minimum of x (m,) over windows of ``size``: ``scipy.ndimage``'s."""
    return _filter(x, size, mode, True)


def maximum_filter1d(x: np.ndarray, size: int, mode: str = "reflect") -> np.ndarray:
    """The running maximum of x (m,) over windows of ``size``: ``scipy.ndimage``'s."""
    return _filter(x, size, mode, False)
