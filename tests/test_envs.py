"""The learning environments (aerotow.envs): Gymnasium's and PettingZoo's API checkers, seeded
determinism, the vector environment against the single one, endings, and the zero-residual
policy against the simulator's own run of the same scenario (an independent route: the runner's
event loop on one MjData, mj_step, its own contact gate)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

import aerotow.envs  # noqa: E402
from aerotow.envs import HOVER_ID, TRANSPORT_ID, RandomPushes, ScenarioEnv  # noqa: E402
from aerotow.envs.core import hover_scenario  # noqa: E402
from aerotow.errors import AerotowError  # noqa: E402


def short(duration: float = 0.5):
    return hover_scenario().model_copy(update={"duration": duration})


@pytest.mark.parametrize("env_id", [HOVER_ID, TRANSPORT_ID])
def test_gymnasium_env_checker(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    assert not [str(w.message) for w in caught]
    u = env.unwrapped
    assert u.physics_steps_per_action == 50 and u.n_robots == 3 and u.max_episode_steps == 200
    assert u.model.nu == 12
    assert env.observation_space.shape == (48,) and env.action_space.shape == (3, 3)


@pytest.mark.parametrize("task", ["hover", "transport"])
def test_pettingzoo_parallel_api(task):
    from pettingzoo.test import parallel_api_test

    env = aerotow.envs.parallel_env(task)
    parallel_api_test(env, num_cycles=20)
    assert env.possible_agents == ["robot_0", "robot_1", "robot_2"]
    obs, _ = env.reset(seed=3)
    assert all(o.shape == (41,) for o in obs.values())
    # each agent sees its own robot and cable: robot 1's block is robot 1's position
    core = env.core
    assert np.allclose(obs["robot_1"][:3], core.ls.pos[0, 1], atol=1e-6)
    assert np.isclose(obs["robot_2"][7], core.ls.tensions[0, 2], atol=1e-5)


def rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(obs)
    return np.array(out)


def test_seeded_determinism():
    env = gym.make(HOVER_ID, scenario=short(1.0), pushes=RandomPushes(window_s=(0.1, 0.5)))
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.1, 0.1, (15, 3, 3)).astype(np.float32)
    a = rollout(env, 7, actions)
    b = rollout(env, 7, actions)
    c = rollout(env, 8, actions)
    assert np.array_equal(a, b)
    # another seed: other motion-capture noise (observations differ from the first sample on)
    assert not np.allclose(a[0], c[0])
    # the action acts: another action sequence from the same seed gives other positions
    d = rollout(env, 7, actions * 0)
    assert np.abs(d[-1][10:19] - a[-1][10:19]).max() > 1e-3


def test_vector_env_matches_single_env_step_for_step():
    """Three teams in lock-step on rollout threads, with autoreset, against ScenarioEnv seeded as
    gymnasium seeds vector entries (seed + i); episodes of 10 steps, 23 steps (two resets)."""
    kw = {"scenario": short(0.5), "pushes": RandomPushes(window_s=(0.05, 0.3))}
    N, T = 3, 23
    venv = gym.make_vec(HOVER_ID, num_envs=N, vectorization_mode="vector_entry_point", **kw)
    assert venv.unwrapped.core.ls.E == N
    rng = np.random.default_rng(1)
    actions = rng.uniform(-0.2, 0.2, (T, N, 3, 3)).astype(np.float32)
    vobs = [venv.reset(seed=11)[0]]
    vrew, vdone = [], []
    for t in range(T):
        o, r, te, tr, _ = venv.step(actions[t])
        vobs.append(o)
        vrew.append(r)
        vdone.append(te | tr)
    vobs, vrew, vdone = np.array(vobs), np.array(vrew), np.array(vdone)
    assert vdone[9].all() and vdone[20].all() and vdone.sum() == 2 * N
    # gymnasium's own vectoriser over N single environments (same seeds, same autoreset mode)
    sync = gym.make_vec(HOVER_ID, num_envs=N, vectorization_mode="sync", **kw)
    sobs = [sync.reset(seed=11)[0]] + [sync.step(actions[t])[0] for t in range(T)]
    assert np.array_equal(np.array(sobs), vobs)
    for i in range(N):
        env = gym.make(HOVER_ID, **kw)
        obs, _ = env.reset(seed=11 + i)
        sobs, srew = [obs], []
        done = False
        for t in range(T):
            if done:  # next-step autoreset: this step resets, its action is not used
                obs, _ = env.reset()
                r, done = 0.0, False
            else:
                obs, r, te, tr, _ = env.step(actions[t, i])
                done = te or tr
            sobs.append(obs)
            srew.append(r)
        assert np.array_equal(np.array(sobs), vobs[:, i])
        # rewards: the same terms, summed in batched numpy (the last bits may differ)
        assert np.allclose(np.array(srew), vrew[:, i], rtol=0, atol=1e-12)


def test_zero_residual_holds_as_the_simulator_does(tmp_path):
    """The paper's push (2.5 N for 0.1 s at 5 s): the environment with a zero residual against
    aerotow.sim.run of the same scenario and seed, payload positions at every command tick."""
    from aerotow.sim import load_run, run
    from aerotow.sim.lockstep import Lockstep
    from aerotow.sim.scenario import load_scenario
    from aerotow.sim.setup import setup

    sc = load_scenario("disturbance-fig9b").model_copy(update={"duration": 8.0})
    res = run(sc, tmp_path / "run", progress=False)
    log, _ = load_run(tmp_path / "run")
    env = ScenarioEnv(sc, task="hover")
    env.reset(seed=sc.seed)
    pq = env.core.s.index.payload_qpos
    ours, errs = [], []
    for _ in range(env.max_episode_steps):
        *_, info = env.step(np.zeros((3, 3), dtype=np.float32))
        ours.append(env.core.ls.qpos(0)[pq : pq + 3].copy())
        errs.append(info["payload_error_m"])
    ours = np.array(ours)
    theirs = log[["payload_x", "payload_y", "payload_z"]].to_numpy()[
        5::5
    ]  # 100 Hz log, 20 Hz ticks
    assert len(theirs) == len(ours)
    # the environment acts from t = 0, the runner from its first tick at 0.05 s: both hold the
    # payload within a fraction of a millimetre of each other, through the push (0.28 m swing)
    assert np.abs(ours - theirs).max() < 1e-3
    swing = np.abs(theirs[:, 0]).max()
    assert 0.2 < swing < 0.4
    # the environment's error (true payload against the commanded pose) is the runner's, and the
    # swing decays (the paper's controller alone: slowly, about 0.06 m left after 3 s)
    assert abs(errs[-1] - np.linalg.norm(theirs[-1] - [0.0, 0.0, 1.5])) < 1e-3
    assert errs[-1] < 0.3 * swing and res.summary.max_tension_n < 3.0
    # the loop itself: keeping the hover inputs over the first period as the runner does, the
    # two routes differ only by MuJoCo's solver warm start (not carried across rollouts)
    ls = Lockstep(setup(sc), 1, nthread=1, command_at_start=False)
    ls.reset(0, sc.seed)
    same = []
    for _ in range(len(theirs)):
        ls.step()
        same.append(ls.qpos(0)[pq : pq + 3].copy())
    assert np.abs(np.array(same) - theirs).max() < 5e-5


def test_endings_and_bad_input():
    # motors off (nu mode, zero thrust): the team falls; the payload's feet (radius 15 mm) reach
    # the floor no sooner than a free fall from 1.49 m, sqrt(2 (1.49 - 0.016) / g) = 0.548 s (drag
    # slows it: 4.6 m/s at 0.55 s instead of 5.4), seen at the next command tick (a bounce
    # between ticks counts: every physics step is checked)
    env = gym.make(HOVER_ID, action_mode="nu", pushes=None)
    env.reset(seed=0)
    zero = np.zeros((3, 4), dtype=np.float32)
    for _k in range(40):
        _, _r, te, tr, info = env.step(zero)
        if te:
            break
    assert te and not tr and info["termination"] == "floor"
    t_fall = np.sqrt(2 * (1.49 - 0.016) / 9.81)
    assert t_fall <= info["time_s"] <= t_fall + 0.1
    # full thrust: the team climbs away; the payload 2 m (away_m) from its reference ends it
    full = np.tile(np.array([0.0, 0.0, 0.0, 1.0], dtype=np.float32), (3, 1))
    env.reset(seed=0)
    for _ in range(40):
        _, _, te, _, info = env.step(full)
        if te:
            break
    assert te and info["termination"] == "away from the reference"
    assert 2.0 < info["payload_error_m"] < 3.0
    # truncation at the episode length
    env = gym.make(HOVER_ID, scenario=short(0.25))
    env.reset(seed=0)
    ends = [env.step(np.zeros((3, 3), dtype=np.float32))[2:4] for _ in range(5)]
    assert ends[-1] == (False, True) and not any(any(e) for e in ends[:-1])
    # a box 0.2 m beyond robot 0's rotor disk (radius 0.3 m): a +0.3 m residual toward it flies
    # the robot into it
    from aerotow.model.scene import ObstacleSpec as Box
    from aerotow.sim.setup import setup

    sc = short(4.0)
    q0 = setup(sc).targets[0]
    box = Box(center=[q0[0] + 0.6, q0[1], q0[2]], size=[0.2, 0.2, 0.2])
    env = ScenarioEnv(sc.model_copy(update={"obstacles": [box]}), pushes=None)
    env.reset(seed=0)
    push = np.zeros((3, 3), dtype=np.float32)
    push[0, 0] = 0.3
    ends = []
    for _ in range(80):
        _, _, te, _, info = env.step(push)
        ends.append(info["termination"])
        if te:
            break
    assert te and ends[-1] == "obstacle" and set(ends[:-1]) == {""}
    # leaving the room: a box the payload hangs outside of ends the episode at once
    env = ScenarioEnv(short(1.0), bounds_m=((-10, -10, 0), (10, 10, 1.4)))
    env.reset(seed=0)
    assert env.step(np.zeros((3, 3), dtype=np.float32))[4]["termination"] == "left the room"
    with pytest.raises(AerotowError, match=r"^task = 'fly': one of hover, transport$"):
        ScenarioEnv("hover", task="fly")
    with pytest.raises(AerotowError, match=r"^action_mode = 'force'"):
        ScenarioEnv("hover", action_mode="force")
    with pytest.raises(AerotowError, match=r"^speed = 3: not an option of the environment \("):
        gym.make(HOVER_ID, speed=3)
    with pytest.raises(AerotowError, match=r"^num_envs = 0: must be at least 1$"):
        gym.make_vec(HOVER_ID, num_envs=0, vectorization_mode="vector_entry_point")
    with pytest.raises(AerotowError, match=r"^robots_fixed"):
        ScenarioEnv("free-oscillation")


def test_transport_reaches_its_goal_with_the_paper_controller():
    """Transport-v0 with a zero residual: the schedule carries the payload 0.8 m along x and
    0.2 m up (goal 0.82 m away at the start); the paper's controller ends within 5 cm of it."""
    env = gym.make(TRANSPORT_ID)
    env.reset(seed=0)
    zero = np.zeros((3, 3), dtype=np.float32)
    first = env.step(zero)[4]["goal_error_m"]
    assert abs(first - np.hypot(0.8, 0.2)) < 0.02
    done = False
    while not done:
        _, _, te, tr, info = env.step(zero)
        done = te or tr
    assert tr and not te and info["goal_error_m"] < 0.05


@pytest.mark.parametrize(
    "name, update",
    [
        ("thrust-failure", {"duration": 6.0}),
        ("hover", {"duration": 3.0, "rates": {"latency_s": 0.03},
                   "wind": {"force": [0.3, 0.0, 0.0], "gust_std": 0.2, "gust_tau": 0.5},
                   "control": {"payload_aware": {"enabled": True, "kp": 0.5}},
                   "disturbances": [{"time": 1.0, "duration": 0.1, "force": [0.0, 2.0, 0.0]}]}),
    ],
)  # fmt: skip
def test_lockstep_is_the_runner_with_faults_latency_gusts_and_payload_aware(tmp_path, name, update):
    """The lock-step loop (keeping the hover inputs over the first period, as the runner does)
    against the runner's own log: a robot's thrust cut (thrust-failure), and a 30 ms command
    latency with wind gusts, a push and the payload-aware outer loop."""
    from aerotow.sim import load_run, run
    from aerotow.sim.lockstep import Lockstep
    from aerotow.sim.scenario import load_scenario, scenario_from_dict
    from aerotow.sim.setup import setup

    base = load_scenario(name).model_dump(mode="python")
    for key, value in update.items():
        base[key] = base[key] | value if isinstance(value, dict) else value
    sc = scenario_from_dict(base)
    run(sc, tmp_path / "run", progress=False)
    log, _ = load_run(tmp_path / "run")
    theirs = log[["payload_x", "payload_y", "payload_z"]].to_numpy()[5::5]
    s = setup(sc)
    ls = Lockstep(s, 2, nthread=1, command_at_start=False)
    for e in range(2):
        ls.reset(e, sc.seed + e)  # team 1: another seed (other noise), stepped alongside
    pq = s.index.payload_qpos
    ours = []
    for _ in range(len(theirs)):
        ls.step()
        ours.append(ls.qpos(0)[pq : pq + 3].copy())
    ours = np.array(ours)
    swing = np.abs(theirs - theirs[0]).max()
    assert swing > 0.02  # something happened
    assert np.abs(ours - theirs).max() < 2e-4  # measured 9e-6 m and 3.6e-5 m (swings 0.37, 0.25 m)
    assert np.abs(ls.qpos(1)[pq : pq + 3] - ours[-1]).max() > 1e-6


def test_lockstep_lanes_and_cut_calls_keep_every_team_its_own_numbers():
    """Five teams in two lanes (threads), each with its own events inside the capture periods
    (pushes starting and ending off the 10 ms grid, a thrust fault, a 33 ms command latency,
    gusts on some), a reset in the middle: every team's states after every physics step equal
    that team stepped alone, bit for bit (a team's rollout is cut only at its own events), and one
    lane gives the same numbers as two."""
    from dataclasses import replace

    from aerotow.sim.disturbances import Fault, Push, Wind
    from aerotow.sim.lockstep import Lockstep
    from aerotow.sim.scenario import scenario_from_dict
    from aerotow.sim.setup import setup

    base = short(0.6).model_dump(mode="python")
    base["rates"] = base["rates"] | {"latency_s": 0.033}
    s = setup(scenario_from_dict(base))
    E, T = 5, 12
    dists = [
        replace(
            s.disturbances,
            pushes=(Push(0.013 + 0.071 * e, 0.0237, (1.5, -0.5 * e, 0.0)),) * (e % 3),
            faults=(Fault(1, 0.104, 0.3, 0.5),) if e == 3 else (),
            wind=Wind((0.0, 0.1, 0.0), 0.1, 0.7) if e % 2 else s.disturbances.wind,
        )
        for e in range(E)
    ]
    rng = np.random.default_rng(3)
    res = rng.uniform(-0.05, 0.05, (T, E, 3, 3))
    runs = {}
    for nthread in (1, 2):
        ls = Lockstep(setup(scenario_from_dict(base)), E, nthread=nthread)
        assert len(ls._lanes) == nthread
        for e in range(E):
            ls.reset(e, 40 + e, dists[e])
        trace = []
        for t in range(T):
            if t == 5:
                ls.reset(2, 99, dists[2])
            ls.step(res[t])
            trace.append(ls.trace.copy())
        runs[nthread] = np.array(trace)  # (T, E, K, nstate)
    assert np.array_equal(runs[1], runs[2])
    for e in range(E):
        one = Lockstep(setup(scenario_from_dict(base)), 1, nthread=1)
        one.reset(0, 40 + e, dists[e])
        for t in range(T):
            if t == 5 and e == 2:
                one.reset(0, 99, dists[2])
            one.step(res[t, e : e + 1])
            assert np.array_equal(one.trace[0], runs[2][t, e]), (e, t)
    # the events acted: the pushed teams' payloads left the others' paths
    pq = s.index.payload_qpos
    end = runs[2][-1, :, -1, pq : pq + 2]
    assert np.abs(end[1] - end[0]).max() > 1e-4
