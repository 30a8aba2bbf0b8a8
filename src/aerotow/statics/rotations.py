"""Random rotations and rotations of rotation vectors for the direct problem's starts, as
``scipy.spatial.transform.Rotation`` computes them, without importing scipy.spatial.

``Rotation.random(n, random_state=rng).as_matrix()`` and ``Rotation.from_rotvec(v).as_matrix()``
are calls into scipy.spatial.transform's compiled backend (``_rotation_cy``); importing the
package for them costs 0.3-0.45 CPU-s (scipy.spatial's trees and hulls, scipy.linalg), which a
plan's uniqueness check paid in its helper process. The backend is loaded on its own
(``aerotow._scipy``) and called as ``Rotation`` calls it, so the matrices are scipy's to the
bit (``tests/test_direct.py``); where it cannot be loaded, ``Rotation`` serves.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from aerotow._scipy import compiled_module

_BACKEND = "scipy.spatial.transform._rotation_cy"


def _check(m: ModuleType) -> None:
    # a quarter turn about z, through the routines used below
    q = m.from_rotvec(np.array([[0.0, 0.0, np.pi / 2]]), degrees=False)
    M = np.asarray(m.as_matrix(m.from_quat(np.asarray(q), normalize=True, copy=False,
                                           scalar_first=False)))  # fmt: skip
    assert M.shape == (1, 3, 3) and np.allclose(M[0], [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    assert np.asarray(m.random(2, np.random.default_rng(0), shape=None)).shape == (2, 4)


def _backend() -> ModuleType | None:
    return compiled_module(_BACKEND, _check)


def random_matrices(num: int, rng: np.random.Generator) -> np.ndarray:
    """(num, 3, 3) uniformly random rotation matrices from rng:
    ``Rotation.random(num, random_state=rng).as_matrix()``, the same draws and bits."""
    cy = _backend()
    if cy is None:
        from scipy.spatial.transform import Rotation

        return Rotation.random(num, random_state=rng).as_matrix()
    q = np.asarray(cy.random(num, rng, shape=None), dtype=np.float64)
    q = cy.from_quat(q, normalize=True, copy=False, scalar_first=False)
    return np.asarray(cy.as_matrix(q))


def rotvec_matrices(rotvec: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices of the rotation vectors (N, 3), rad:
    ``Rotation.from_rotvec(rotvec).as_matrix()``, the same bits."""
    cy = _backend()
    if cy is None:
        from scipy.spatial.transform import Rotation

        return Rotation.from_rotvec(rotvec).as_matrix()
    q = cy.from_rotvec(np.asarray(rotvec, dtype=np.float64), degrees=False)
    return np.asarray(cy.as_matrix(q))
