"""The direct problem and stability: equilibria, their completeness, Hessians and frequencies."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from aerotow.errors import AerotowError
from aerotow.model import Pose
from aerotow.statics import _direct_kernel as kernel
from aerotow.statics import (
    equilibrium_residual,
    solve_normalized,
)
from aerotow.statics.direct import check_robots, equilibria, solve_taut_set
from aerotow.statics.normalized import sample_designs
from aerotow.statics.settle import settle
from aerotow.statics.stability import analyze, rests, uniqueness

from .rigid_rod import dominant_frequency, simulate

#: The representative configuration of Fig. 4(b)/Table I here (the paper does not publish its own):
#: robots of the inverse solution for the level payload at C = (0, 0, 1.5) m and normalized
#: coordinates (-0.04, -0.31, -0.48).
FIG4_FREE = (-0.04, -0.31, -0.48)
LEVEL = Pose.from_euler([0.0, 0.0, 1.5], 0.0, 0.0, 0.0)


def design(team, free, pose=LEVEL):
    return solve_normalized(team, pose.position, pose.rotation, *free).robots


def random_designs(team, seed, k):
    return [(pose, sol.robots) for pose, sol in sample_designs(team, k, seed)]


def test_jacobian_matches_finite_differences(team):
    rng = np.random.default_rng(0)
    a = np.ascontiguousarray(team.payload.attachments - team.payload.com)
    q = design(team, (0.1, -0.2, 0.3))
    for taut in ((0, 1, 2), (0, 2)):
        idx = np.array(taut)
        for _ in range(5):
            r = rng.normal(size=3) + [0, 0, 1.5]
            R = Rotation.random(random_state=rng.integers(1 << 30)).as_matrix()
            lam = rng.normal(size=len(idx))
            args = (a, q, team.cable_lengths, idx, team.weight, 0.6)
            J = kernel.jacobian(r, R, lam, *args)
            h = 1e-6
            Jn = np.zeros_like(J)
            for c in range(6 + len(idx)):
                dx = np.zeros(6 + len(idx))
                dx[c] = h

                def f(s, dx=dx, r=r, R=R, lam=lam, args=args):
                    Rs = Rotation.from_rotvec(s * dx[3:6]).as_matrix() @ R
                    return kernel.residual(r + s * dx[:3], Rs, lam + s * dx[6:], *args)

                Jn[:, c] = (f(1.0) - f(-1.0)) / (2 * h)
            np.testing.assert_allclose(J, Jn, atol=1e-7, rtol=1e-6)


def test_round_trip_design_pose_is_found_valid_and_stable(team):
    for pose, q in random_designs(team, 1, 12):
        found = solve_taut_set(team, q, (0, 1, 2))
        hit = [
            e
            for e in found
            if np.abs(e.position - pose.position).max() < 1e-8
            and np.abs(e.rotation - pose.rotation).max() < 1e-8
        ]
        assert len(hit) == 1
        e = hit[0]
        assert e.valid
        assert analyze(team, q, e).stable


def test_every_equilibrium_balances(team):
    for _, q in random_designs(team, 2, 3):
        for e in equilibria(team, q):
            # independent check through the statics module
            res = equilibrium_residual(
                q, e.attachments, e.position, team.payload.mass, team.gravity, e.tensions * 1.0
            )
            assert res < 1e-9
            assert e.force_residual < 1e-9 and e.moment_residual < 1e-9
            d = np.linalg.norm(q - e.attachments, axis=1)
            assert np.all(np.abs(d[e.taut] - team.cable_lengths[e.taut]) < 1e-10)
            assert np.all(e.tensions[~e.taut] == 0)
            if e.valid:
                assert np.all(d[~e.taut] <= team.cable_lengths[~e.taut] + 1e-12)
            # rigid payload: attachment points at their body distances
            np.testing.assert_allclose(
                e.attachments,
                e.position + (team.payload.attachments - team.payload.com) @ e.rotation.T,
                atol=1e-12,
            )


def morse_sum(found):
    return sum((-1) ** r.stability.signature[1] for r in found)


def test_representative_configuration(team):
    """At least five all-taut equilibria, exactly one stable (our Fig. 4(b) / Table I)."""
    q = design(team, FIG4_FREE)
    found = rests(team, q, include_slack=False)
    assert len(found) >= 5
    stable = [r for r in found if r.stability.stable]
    assert len(stable) == 1
    np.testing.assert_allclose(stable[0].equilibrium.position, LEVEL.position, atol=1e-8)
    # Morse theory: the all-taut configuration set is a closed 3-manifold (Euler characteristic 0),
    # so sum over critical points of (-1)^index must vanish if none was missed.
    assert morse_sum(found) == 0
    for r in found:
        assert r.stability.paper_eigenvalues is not None
        n_neg = int(np.sum(r.stability.paper_eigenvalues < 0))
        assert n_neg == r.stability.signature[1]  # same signature in the paper's chart


def test_morse_count_on_random_configurations(team):
    for _, q in random_designs(team, 3, 8):
        assert morse_sum(rests(team, q, include_slack=False)) == 0


def paper_potential(team, q, phi1, th1, phi2, ref):
    """V(phi1, theta1, phi2) built explicitly: p1 from its spherical coordinates, p2 on the circle
    of its height at distance |P1P2| from p1, p3 by trilateration; branches nearest ``ref``."""
    L = team.cable_lengths
    P = team.payload.attachments
    p1 = q[0] + L[0] * np.array(
        [np.sin(phi1) * np.cos(th1), np.sin(phi1) * np.sin(th1), np.cos(phi1)]
    )
    z2 = q[1, 2] + L[1] * np.cos(phi2)
    rho = L[1] * np.sin(phi2)  # p2 = q2 + (rho cos t, rho sin t, L cos phi2)
    d12 = np.linalg.norm(P[1] - P[0])
    # |p2 - p1|^2 = d12^2  ->  A cos t + B sin t = C
    dx, dy, dz = q[1, 0] - p1[0], q[1, 1] - p1[1], z2 - p1[2]
    A, B = 2 * rho * dx, 2 * rho * dy
    C = d12**2 - dx**2 - dy**2 - dz**2 - rho**2
    base, amp = np.arctan2(B, A), np.hypot(A, B)
    cands = []
    for sgn in (1, -1):
        t = base + sgn * np.arccos(np.clip(C / amp, -1, 1))
        cands.append(np.array([q[1, 0] + rho * np.cos(t), q[1, 1] + rho * np.sin(t), z2]))
    p2 = min(cands, key=lambda c: np.linalg.norm(c - ref[1]))
    # p3 from three spheres
    c = np.array([p1, p2, q[2]])
    rad = np.array([np.linalg.norm(P[2] - P[0]), np.linalg.norm(P[2] - P[1]), L[2]])
    ex = (c[1] - c[0]) / np.linalg.norm(c[1] - c[0])
    i = ex @ (c[2] - c[0])
    ey = c[2] - c[0] - i * ex
    j = np.linalg.norm(ey)
    ey /= j
    ez = np.cross(ex, ey)
    d = np.linalg.norm(c[1] - c[0])
    x = (rad[0] ** 2 - rad[1] ** 2 + d**2) / (2 * d)
    y = (rad[0] ** 2 - rad[2] ** 2 + i**2 + j**2) / (2 * j) - i / j * x
    z = np.sqrt(max(rad[0] ** 2 - x**2 - y**2, 0))
    p3 = min(
        (c[0] + x * ex + y * ey + s * z * ez for s in (1, -1)),
        key=lambda p: np.linalg.norm(p - ref[2]),
    )
    pts = np.array([p1, p2, p3])
    # centre of mass from the attachment points (rigid fit of the body points)
    body = P - P.mean(axis=0)
    U, _, Vt = np.linalg.svd((pts - pts.mean(axis=0)).T @ body)
    Rfit = U @ np.diag([1, 1, np.linalg.det(U @ Vt)]) @ Vt
    com = pts.mean(axis=0) + Rfit @ (team.payload.com - P.mean(axis=0))
    return team.weight * com[2]


def test_paper_hessian_matches_finite_differences(team):
    q = design(team, FIG4_FREE)
    for r in rests(team, q, include_slack=False):
        e = r.equilibrium
        d1 = e.attachments[0] - q[0]
        phi1 = np.arccos(d1[2] / team.cable_lengths[0])
        th1 = np.arctan2(d1[1], d1[0])
        phi2 = np.arccos((e.attachments[1] - q[1])[2] / team.cable_lengths[1])
        x0 = np.array([phi1, th1, phi2])
        h = 1e-4

        def potential(x, e=e):
            return paper_potential(team, q, *x, e.attachments)

        assert potential(x0) == pytest.approx(team.weight * e.position[2], abs=1e-10)
        Hn = np.zeros((3, 3))
        for a in range(3):
            for b in range(3):
                ea, eb = np.eye(3)[a] * h, np.eye(3)[b] * h
                Hn[a, b] = (
                    potential(x0 + ea + eb)
                    - potential(x0 + ea - eb)
                    - potential(x0 - ea + eb)
                    + potential(x0 - ea - eb)
                ) / (4 * h * h)
        np.testing.assert_allclose(
            r.stability.paper_hessian, Hn, atol=2e-5 * np.abs(Hn).max() + 1e-6
        )


def test_frequencies_match_rigid_rod_integration(team):
    """Small oscillations of the nonlinear rigid-rod model, started along each mode, oscillate at
    the predicted natural frequencies (within 2%; measured here to ~0.1%)."""
    q = design(team, (-0.2724, -0.3054, -0.3054))
    e = next(r for r in equilibria(team, q, include_slack=False) if r.valid)
    st = analyze(team, q, e)
    assert st.stable and len(st.frequencies_hz) == 3
    for k in range(3):
        mode = st.modes[k]
        mode = mode / np.abs(mode).max() * 1e-4
        r0 = e.position + mode[:3]
        R0 = Rotation.from_rotvec(mode[3:]).as_matrix() @ e.rotation
        period = 1 / st.frequencies_hz[k]
        t, r, R = simulate(
            team, q, e.taut, r0, R0, np.zeros(3), np.zeros(3), 6 * period, n_out=3000
        )
        disp = np.concatenate(
            [r - e.position, Rotation.from_matrix(R @ e.rotation.T).as_rotvec()], axis=1
        )
        coord = disp @ (st.modes[k] / np.linalg.norm(st.modes[k]))
        f_sim = dominant_frequency(t, coord)
        assert f_sim == pytest.approx(st.frequencies_hz[k], rel=0.02)
        assert f_sim == pytest.approx(st.frequencies_hz[k], rel=2e-3)


def test_paper_frequencies_are_below_two_hz(team):
    """The paper quotes 'fundamental frequencies of around 3-5 Hz'; for its own payload and cables
    the rigid-rod model gives 0.5-1.6 Hz (3.4-10 rad/s), so the paper's figure is likely rad/s."""
    for free in ((-0.2724, -0.3054, -0.3054), (0.0, 0.0, -0.9), (0.6, 0.45, -0.9)):
        q = design(team, free)
        e = next(
            r
            for r in equilibria(team, q, include_slack=False)
            if np.abs(r.position - LEVEL.position).max() < 1e-8
        )
        f = analyze(team, q, e).frequencies_hz
        assert f.min() > 0.4 and f.max() < 2.0


def test_settle_reaches_a_listed_stable_rest(team):
    q = design(team, FIG4_FREE)
    listed = [r.equilibrium for r in rests(team, q) if r.stability.stable]
    rng = np.random.default_rng(4)
    for _ in range(5):
        start = Pose(
            LEVEL.position + rng.normal(size=3) * 0.05,
            Rotation.from_rotvec(rng.normal(size=3) * 0.2).as_matrix(),
        )
        e = settle(team, q, start)
        assert e.valid
        assert any(np.abs(e.position - s.position).max() < 1e-7 for s in listed)


def test_slack_rest(team):
    """Bring robot 2 in toward the axis and 1.4 m down: at rest cable 2 hangs slack and two cables
    carry the payload."""
    q = design(team, (-0.2724, -0.3054, -0.3054)).copy()
    q[2, :2] *= 0.3
    q[2, 2] -= 1.4
    found = rests(team, q)
    stable = [r for r in found if r.stability.stable]
    assert stable, "a payload hanging below robots always has a stable rest"
    for r in stable:
        e = r.equilibrium
        assert e.valid and not e.taut[2] and e.taut[0] and e.taut[1]
        assert np.linalg.norm(q[2] - e.attachments[2]) < team.cable_lengths[2]
    e = settle(team, q, LEVEL)
    assert any(np.abs(e.position - r.equilibrium.position).max() < 1e-7 for r in stable)


def test_uniqueness_reports_other_stable_rests(team):
    # Fig. 9(b): the design is the only stable rest; Fig. 9(c): another stable rest exists
    u = uniqueness(team, design(team, (-0.2724, -0.3054, -0.3054)), LEVEL, include_slack=False)
    assert u.found and u.design_stable and u.unique and not u.others
    u = uniqueness(team, design(team, (0.0, 0.0, -0.9)), LEVEL, include_slack=False)
    assert u.found and u.design_stable and not u.unique and len(u.others) >= 1


@pytest.mark.parametrize(
    ("robots", "needle"),
    [
        (np.full((3, 3), np.nan), "NaN"),
        (np.zeros((2, 3)), "needs 3 positions"),
        (np.array([[0, 0, 2.0], [5, 0, 2], [0.5, 1, 2]]), "further apart"),
        (np.array([[0, 0, 2.0], [0.1, 0, 2], [0.5, 1, 2]]), "collide"),
    ],
)
def test_bad_robot_input(team, robots, needle):
    with pytest.raises(AerotowError, match=needle):
        check_robots(team, robots)


def test_morse_check_repairs_a_sparse_search(team):
    """With very few starts rests are missed; the Morse count notices and fresh, denser deflated
    searches add the missing ones (never spurious ones)."""
    from aerotow.statics.taut_set import _morse_complete

    repaired = 0
    for _, q in random_designs(team, 5, 6):
        full = solve_taut_set(team, q, (0, 1, 2))
        sparse = solve_taut_set(team, q, (0, 1, 2), samples=12)
        without = solve_taut_set(team, q, (0, 1, 2), samples=12, morse_retries=0)

        def inside(small, big):
            return all(
                any(np.abs(e.position - f.position).max() < 1e-7 for f in big) for e in small
            )

        assert inside(without, sparse) and inside(sparse, full)
        if not _morse_complete(team, q, without) and len(sparse) > len(without):
            repaired += 1
        if _morse_complete(team, q, sparse):
            assert len(sparse) == len(full)
    assert repaired >= 1


def test_direct_result_is_typed_and_matches_the_design():
    """statics.direct_result.DirectResult: the Fig. 9(b) robots' rests, the level design pose found
    as the only stable one (the paper's claim for Fig. 9(b)), and to_dict() plain JSON."""
    import json

    from aerotow.model import Pose, paper_team
    from aerotow.statics import rests, solve_normalized
    from aerotow.statics.direct_result import DirectResult

    team = paper_team()
    pose = Pose.from_vector(np.array([0.0, 0.0, 1.5, 0.0, 0.0, 0.0]))
    q = solve_normalized(team, pose.position, pose.rotation, -0.2724, -0.3054, -0.3054).robots
    found = rests(team, q, samples=32, include_slack=False)
    res = DirectResult.of(q, found, pose)
    assert res.design is not None and res.design.found and res.design.unique
    assert res.design.distance < 1e-8 and res.stable_count == 1
    far = DirectResult.of(q, found, Pose.from_vector(np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])))
    assert not far.design.found and far.design.other_stable_indices == [res.design.index]
    d = json.loads(json.dumps(res.to_dict()))  # no numpy left in it
    assert d["stable_count"] == 1 and len(d["equilibria"]) == len(found)
    assert d["design"]["index"] == res.design.index


def test_single_cable_families_are_typed_and_the_json_is_their_to_dict(team, capsys):
    """``Equilibrium.family`` is a ``HangingFamily`` (cable, side, yaw intervals); the ``family``
    objects of ``aerotow direct --json`` are its ``to_dict()`` (the keys of before: kind,
    free_yaw, valid_yaw_intervals_rad, yaw_rad), and the whole JSON is ``DirectResult``'s."""
    import json

    from aerotow.cli.main import main
    from aerotow.statics import HangingFamily
    from aerotow.statics.direct_result import DirectResult

    q = design(team, FIG4_FREE)
    args = ["direct", "--robots", *map(str, q.ravel()), "--samples", "16", "--json"]
    assert main(args) == 0
    printed = json.loads(capsys.readouterr().out)
    found = rests(team, q, samples=16, seed=0)
    assert printed == json.loads(json.dumps(DirectResult.of(q, found).to_dict()))
    fams = [r.equilibrium.family for r in found if r.equilibrium.family is not None]
    assert len(fams) == 2 * team.n  # one per cable and side
    assert all(isinstance(f, HangingFamily) for f in fams)
    assert sorted((f.cable, f.side) for f in fams) == sorted(
        (i, s) for i in range(team.n) for s in ("below", "above")
    )
    shown = [e["family"] for e in printed["equilibria"] if e["family"] is not None]
    assert shown == [json.loads(json.dumps(f.to_dict())) for f in fams]
    for f, e in zip(fams, shown, strict=True):
        assert set(e) == {"kind", "free_yaw", "valid_yaw_intervals_rad", "yaw_rad"}
        assert e["free_yaw"] is True and e["kind"].startswith(f"hanging from cable {f.cable},")
        if f.valid_yaw_intervals_rad:  # the member shown lies in its first valid interval
            lo, hi = f.valid_yaw_intervals_rad[0]
            assert lo <= f.yaw_rad <= hi


def test_start_rotations_are_scipys_without_scipy_spatial():
    """The direct problem's random start orientations and its twin steps' rotations
    (``aerotow.statics.rotations``: scipy.spatial.transform's compiled backend, loaded without
    the package) are ``Rotation.random`` and ``Rotation.from_rotvec``, bit for bit."""
    from scipy.spatial.transform import Rotation

    from aerotow.statics import rotations

    assert rotations._backend() is not None
    for seed in range(4):
        got = rotations.random_matrices(128, np.random.default_rng(seed))
        want = Rotation.random(128, random_state=np.random.default_rng(seed)).as_matrix()
        assert np.array_equal(got, want)
        v = 0.4 * np.random.default_rng(seed).standard_normal((64, 3))
        assert np.array_equal(rotations.rotvec_matrices(v), Rotation.from_rotvec(v).as_matrix())
