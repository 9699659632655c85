"""The evaluation package: statistics against hand-computed values, t tables, score-test
inversion and simulated coverage; the heuristic's radii against its formula evaluated in the
world frame; learned-method plumbing with real policy objects; the runner's seeding."""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import raven_gym  # noqa: F401
from raven_gym.config import MpcConfig
from raven_gym.envs.direct_nav import command_from_action
from raven_gym.envs.raven_meta import action_from_radius
from raven_gym.evaluation import (
    Column,
    EpisodeResult,
    Evaluation,
    FixedRadiusMpc,
    InflationHeuristic,
    LearnedPolicy,
    ModelNotFoundError,
    TraceObserver,
    bootstrap_interval,
    column_intervals,
    paired_differences,
    run_column,
    setting_env_kwargs,
    t_interval,
    wilson_interval,
)
from raven_gym.evaluation.formatting import format_ci_table, format_paired_table
from raven_gym.evaluation.methods import LearnedMethodUnavailable, load_policy
from raven_gym.metrics import EpisodeMetrics

Z95 = 1.959963984540054


# ----------------------------------------------------------------------------- statistics
def test_wilson_matches_hand_computed_values() -> None:
    iv = wilson_interval(8, 10)  # textbook example: 8/10 -> [0.4902, 0.9433]
    assert iv.estimate == 0.8
    assert iv.low == pytest.approx(0.4902, abs=1e-4)
    assert iv.high == pytest.approx(0.9433, abs=1e-4)
    lo0 = wilson_interval(0, 10)  # upper bound z^2 / (n + z^2)
    assert lo0.low == 0.0 and lo0.high == pytest.approx(Z95**2 / (10 + Z95**2), rel=1e-12)
    hi = wilson_interval(10, 10)
    assert hi.high == 1.0 and hi.low == pytest.approx(10 / (10 + Z95**2), rel=1e-12)
    assert math.isnan(wilson_interval(0, 0).estimate)


@pytest.mark.parametrize(("k", "n"), [(1, 7), (13, 40), (199, 200), (57, 300)])
def test_wilson_is_the_inverted_score_test(k: int, n: int) -> None:
    # Oracle: the Wilson interval is {p : |k/n - p| <= z sqrt(p (1 - p) / n)}; find its two
    # ends by bisection on each side of k/n.
    phat = k / n

    def inside(p: float) -> bool:
        return abs(phat - p) <= Z95 * math.sqrt(p * (1 - p) / n)

    def edge(a: float, b: float) -> float:  # inside(a) != inside(b)
        for _ in range(200):
            m = 0.5 * (a + b)
            if inside(m) == inside(a):
                a = m
            else:
                b = m
        return 0.5 * (a + b)

    iv = wilson_interval(k, n)
    assert iv.low == pytest.approx(edge(phat, 1e-15), abs=1e-9)
    assert iv.high == pytest.approx(edge(phat, 1 - 1e-15), abs=1e-9)


def test_t_interval_matches_t_table() -> None:
    # t_{0.975, 4} = 2.776445 and t_{0.975, 9} = 2.262157 (printed t tables).
    iv = t_interval([1, 2, 3, 4, 5])
    half = 2.776445 * math.sqrt(2.5) / math.sqrt(5)
    assert iv.estimate == 3.0
    assert iv.low == pytest.approx(3.0 - half, abs=1e-5)
    assert iv.high == pytest.approx(3.0 + half, abs=1e-5)
    x = np.arange(10.0) ** 2
    iv = t_interval(x)
    half = 2.262157 * np.std(x, ddof=1) / math.sqrt(10)
    assert (iv.low, iv.high) == pytest.approx((x.mean() - half, x.mean() + half), abs=1e-4)
    single = t_interval([2.0])
    assert single.estimate == 2.0 and math.isnan(single.low) and math.isnan(single.high)
    with pytest.raises(ValueError, match="finite"):
        t_interval([1.0, math.nan])


def test_t_interval_covers_the_mean_95_percent_of_the_time() -> None:
    rng = np.random.default_rng(0)
    samples = rng.normal(3.0, 2.0, size=(4000, 8))
    hits = sum(t_interval(s).contains(3.0) for s in samples)
    assert 0.935 < hits / 4000 < 0.965


def test_bootstrap_is_reproducible_and_close_to_t_for_large_n() -> None:
    x = np.random.default_rng(1).normal(0.0, 1.0, 400)
    b1, b2 = bootstrap_interval(x, seed=3), bootstrap_interval(x, seed=3)
    assert b1 == b2
    t = t_interval(x)
    half = t.high - t.estimate
    assert abs(b1.low - t.low) < 0.1 * half and abs(b1.high - t.high) < 0.1 * half


def _m(length, pen, success=True, fell=False, ttc=None, clear=0.1) -> EpisodeMetrics:
    return EpisodeMetrics(
        path_length=float(length),
        time_to_completion=(float(ttc) if ttc is not None else 5.0) if success else None,
        max_penetration=float(pen),
        min_clearance=float(clear),
        success=success,
        fell=fell,
        duration=5.0,
        n_steps=250,
    )


def test_paired_differences_match_a_direct_computation() -> None:
    ref = [EpisodeResult(s, _m(9 + 0.1 * s, 0.05 * s, ttc=6 + s)) for s in range(6)]
    # The method's results come in another order, miss seed 0, fail seed 3.
    method = [
        EpisodeResult(s, _m(9 + 0.1 * s - 0.02 * s**2, 0.01 * s, success=s != 3, ttc=5 + s))
        for s in (5, 2, 4, 1, 3)
    ]
    d = paired_differences(method, ref)
    by = {r.seed: r.metrics for r in ref}
    diffs = np.array([r.metrics.path_length - by[r.seed].path_length for r in method])
    half = 2.776445 * np.std(diffs, ddof=1) / math.sqrt(5)  # t_{0.975, 4}
    assert d["path_length"].n == 5
    assert d["path_length"].estimate == pytest.approx(diffs.mean(), abs=1e-12)
    assert d["path_length"].low == pytest.approx(diffs.mean() - half, abs=1e-5)
    # Time to completion pairs only seeds where both succeeded: 5, 2, 4, 1 (difference -1 s).
    assert d["time_to_completion"].n == 4
    assert d["time_to_completion"].estimate == pytest.approx(-1.0)
    # Success: one failure in five pairs -> mean difference -0.2.
    assert d["success"].estimate == pytest.approx(-0.2)


def test_column_intervals_and_tables_show_the_intervals() -> None:
    results = [EpisodeResult(s, _m(10.0 + s, 0.0, success=s < 8)) for s in range(10)]
    iv = column_intervals(results)
    assert iv["success"].low == pytest.approx(0.4902, abs=1e-4)
    assert iv["time_to_completion"].n == 8  # successes only
    table = format_ci_table({"A": results})
    assert "80.0% [49.0, 94.3]" in table
    assert "8 / 10" in table
    other = [EpisodeResult(s, _m(9.0 + s, 0.0)) for s in range(10)]
    paired = format_paired_table({"A": results, "B": other}, {"A": "A", "B": "A"})
    assert "B − A" in paired and "-1.000" in paired and "+20.0 pp" in paired


# ------------------------------------------------------------------------------- methods
def test_fixed_radius_mpc_plans_with_its_radius_even_outside_the_default_range() -> None:
    for radius in (1.0, 2.0):
        m = FixedRadiusMpc(radius)
        env = gym.make(m.env_id, scenario="paper", delay=0.0, **m.env_kwargs())
        obs, info = env.reset(seed=0)
        m.reset(env, info)
        for _ in range(3):
            obs, *_, info = env.step(m.act(obs, env))
        np.testing.assert_allclose(info["radii"], radius, atol=1e-6)
        env.close()
    with pytest.raises(ValueError, match="radius"):
        FixedRadiusMpc(-1.0)


def test_heuristic_radii_follow_the_formula_in_the_world_frame() -> None:
    h = InflationHeuristic(r_base=1.0, gain=0.8, lag=0.15, r_cap=1.45, turn_lever=0.3)
    delay = 0.12
    env = gym.make(
        h.env_id, delay=delay, sigma_pos=0.0, sigma_psi=0.0, sigma_obs=0.0, **h.env_kwargs()
    )
    obs, info = env.reset(seed=4)
    h.reset(env, info)
    centers = env.unwrapped.obstacle_centers
    grown = behind = 0
    for _ in range(200):
        pose, cmd = info["pose"], info["command"]  # what the next action is computed from
        obs, _, term, trunc, info = env.step(h.act(obs, env))
        c, s = math.cos(pose[2]), math.sin(pose[2])
        v_world = np.array([c * cmd[0] - s * cmd[1], s * cmd[0] + c * cmd[1]])
        speed = math.hypot(cmd[0], cmd[1])
        ahead = (centers - pose[:2]) @ v_world > 0
        grow = 0.8 * (speed + 0.3 * abs(cmd[2])) * (delay + 0.15)
        expected = np.where(ahead, min(1.0 + grow, 1.45), 1.0)
        np.testing.assert_allclose(info["radii"], expected, atol=1e-6)
        grown += int(np.sum(expected > 1.05))
        behind += int(np.sum(~ahead & (speed > 0.2)))
        if term or trunc:
            break
    assert grown > 20 and behind > 20  # both branches of the formula were exercised
    env.close()


def test_heuristic_turn_term_adds_the_yaw_rate_lever() -> None:
    # Hand-computed: delay 0.1 s + lag 0.15 s, k = 0.4, c = 0.5 m, r_cap 1.5 m.
    h = InflationHeuristic(gain=0.4, lag=0.15, r_cap=1.5, delay=0.1, turn_lever=0.5)
    env = gym.make(h.env_id, **h.env_kwargs())
    obs, info = env.reset(seed=0)
    h.reset(env, info)
    env.close()
    obstacles = np.array([[2.0, 0.0], [-2.0, 0.0], [0.0, 3.0]])  # ahead, behind, beside
    r = h.radii(np.array([0.6, 0.0, -0.8]), obstacles)
    # ahead: 1 + 0.4 * (0.6 + 0.5 * 0.8) * 0.25 = 1.1; behind / beside (v . o <= 0): 1.0
    np.testing.assert_allclose(r, [1.1, 1.0, 1.0], atol=1e-12)
    # a (2,) command has no yaw rate: the speed-only formula, 1 + 0.4 * 0.6 * 0.25
    np.testing.assert_allclose(h.radii(np.array([0.6, 0.0]), obstacles)[0], 1.06, atol=1e-12)
    # the cap still binds: 1 + 0.4 * (1.0 + 0.5 * 1.0) * 0.25 = 1.15 < 1.5, with k = 4 -> 2.5
    h.gain = 4.0
    assert h.radii(np.array([1.0, 0.0, 1.0]), obstacles)[0] == pytest.approx(1.5)
    with pytest.raises(ValueError, match="turn_lever"):
        InflationHeuristic(turn_lever=-0.1)
    with pytest.raises(ValueError, match="command"):
        h.radii(np.zeros(4), obstacles)


def test_heuristic_reach_inflates_only_obstacles_ahead_and_near() -> None:
    # Hand-computed: k = 0.4, delay 0.1 s + lag 0.15 s, c = 0, reach 2.5 m, command (0.6, 0, 0):
    # inflated radius 1 + 0.4 * 0.6 * 0.25 = 1.06 for obstacles ahead within 2.5 m.
    h = InflationHeuristic(gain=0.4, lag=0.15, delay=0.1, reach=2.5)
    env = gym.make(h.env_id, **h.env_kwargs())
    obs, info = env.reset(seed=0)
    h.reset(env, info)
    env.close()
    obstacles = np.array([[2.0, 1.0], [2.0, 2.0], [-1.0, 0.5], [2.5, 0.0]])
    # ahead 2.24 m | ahead 2.83 m | behind 1.1 m | ahead exactly at the reach
    np.testing.assert_allclose(h.radii(np.array([0.6, 0.0, 0.0]), obstacles),
                               [1.06, 1.0, 1.0, 1.06], atol=1e-12)
    h.reach = None  # the default: every obstacle ahead
    np.testing.assert_allclose(h.radii(np.array([0.6, 0.0, 0.0]), obstacles),
                               [1.06, 1.06, 1.0, 1.06], atol=1e-12)
    # a 1 m ramp around 2 m: full growth within 1.5 m, half at 2 m, none from 2.5 m on
    h.reach, h.reach_ramp = 2.0, 1.0
    ramp = np.array([[1.5, 0.0], [2.0, 0.0], [0.0, 2.25], [2.5, 0.0], [-1.0, 0.0]])
    np.testing.assert_allclose(h.radii(np.array([0.6, 0.6, 0.0]), ramp),
                               [1.0 + 0.4 * 0.6 * 2 ** 0.5 * 0.25,
                                1.0 + 0.5 * 0.4 * 0.6 * 2 ** 0.5 * 0.25,
                                1.0 + 0.25 * 0.4 * 0.6 * 2 ** 0.5 * 0.25, 1.0, 1.0], atol=1e-12)
    with pytest.raises(ValueError, match="reach"):
        InflationHeuristic(reach=0.0)
    with pytest.raises(ValueError, match="reach_ramp"):
        InflationHeuristic(reach=2.0, reach_ramp=-1.0)


def _gap_violation(r, dist, is_open, margin, lo, hi) -> float:
    """Largest violation of the keep-gaps constraints over the pairs that radii in [lo, hi]
    can satisfy (brute force over the pairs)."""
    worst = 0.0
    k = len(r)
    for i in range(k):
        for j in range(i + 1, k):
            if is_open[i, j]:
                bound = dist[i, j] - margin
                if bound >= 2 * lo:
                    worst = max(worst, r[i] + r[j] - bound)
            else:
                bound = dist[i, j] + margin
                if bound <= 2 * hi:
                    worst = max(worst, bound - (r[i] + r[j]))
    return worst


def test_keep_gap_topology_satisfies_every_pair_within_bounds() -> None:
    """Random scenes of 2-5 obstacles (dense, 4 m x 4 m) and random radii: afterwards every
    satisfiable pair keeps its gap open / closed by the margin, every radius is in bounds, and
    radii that violate nothing are returned unchanged."""
    from raven_gym.planning.gaps import keep_gap_topology, pair_distances

    rng = np.random.default_rng(0)
    moved = 0
    for _ in range(3000):
        k = int(rng.integers(2, 6))
        c = rng.uniform(0.0, 4.0, (k, 2))
        dist = np.hypot(*(c[:, None, :] - c[None, :, :]).transpose(2, 0, 1))
        np.testing.assert_allclose(pair_distances(c), dist, atol=1e-12)
        is_open = dist > 2.0
        r0 = rng.uniform(0.9, 1.2, k)
        r = keep_gap_topology(r0, dist, is_open, 0.02, 0.9, 1.2)
        assert np.all(r >= 0.9 - 1e-12) and np.all(r <= 1.2 + 1e-12)
        assert _gap_violation(r, dist, is_open, 0.02, 0.9, 1.2) < 1e-9
        if _gap_violation(r0, dist, is_open, 0.02, 0.9, 1.2) <= 0.0:
            np.testing.assert_array_equal(r, r0)
        else:
            moved += 1
    assert moved > 500  # the constraints were active in many scenes
    # hand-computed: D = 2.03 m open at r_0 = 1: 1.1 + 1.08 -> 2.01 = D - m, half each
    two = np.array([[0.0, 0.0], [2.03, 0.0]])
    d2 = pair_distances(two)
    np.testing.assert_allclose(keep_gap_topology(np.array([1.1, 1.08]), d2, d2 > 2.0,
                                                 0.02, 0.9, 1.2), [1.015, 0.995])
    # D = 1.96 m closed at r_0 = 1: r_base 0.965 would open it -> raised to (D + m) / 2
    d2 = pair_distances(np.array([[0.0, 0.0], [1.96, 0.0]]))
    np.testing.assert_allclose(keep_gap_topology(np.array([0.965, 0.965]), d2, d2 > 2.0,
                                                 0.02, 0.9, 1.2), [0.99, 0.99])


def test_heuristic_keep_gaps_latches_the_topology_per_episode() -> None:
    """Two obstacles 2.01 m apart (open at r_0 = 1 m) ahead of a fast robot: the plain
    heuristic closes the gap, ``keep_gaps`` keeps it open by the margin; the open/closed
    decision is the first step's, so a later noisy estimate of 1.99 m does not close it, and
    a reset decides anew."""
    h = InflationHeuristic(gain=0.5, lag=0.15, delay=0.1, keep_gaps=1.0, gap_margin=0.02)
    plain = InflationHeuristic(gain=0.5, lag=0.15, delay=0.1)
    env = gym.make(h.env_id, **h.env_kwargs())
    obs, info = env.reset(seed=0)
    h.reset(env, info)
    plain.reset(env, info)
    cmd = np.array([1.0, 0.0, 0.0])
    gap = np.array([[2.0, -1.005], [2.0, 1.005], [-3.0, 0.0]])
    assert plain.radii(cmd, gap)[:2].sum() > 2.01  # 2 x 1.125: closes it
    r = h.radii(cmd, gap)
    assert r[0] + r[1] == pytest.approx(2.01 - 0.02) and r[2] == pytest.approx(1.0)
    nearer = gap.copy()
    nearer[1, 1] = 0.985  # now 1.99 m apart: closed at r_0, but the episode decided open
    r = h.radii(cmd, nearer)
    assert r[0] + r[1] == pytest.approx(1.99 - 0.02)
    h.reset(env, info)
    env.close()
    r = h.radii(cmd, nearer)  # a new episode that starts with 1.99 m: closed, kept closed
    assert r[0] + r[1] >= 1.99 + 0.02 - 1e-12
    with pytest.raises(ValueError, match="keep_gaps"):
        InflationHeuristic(keep_gaps=0.0)
    with pytest.raises(ValueError, match="gap_margin"):
        InflationHeuristic(gap_margin=-0.1)


class ConstantRadiusPolicy:
    """A real policy object: the meta action of one radius for every obstacle."""

    def __init__(self, radius: float, k: int = 3, r_min: float = 0.8, r_max: float = 1.5):
        self.action = np.full(k, action_from_radius(radius, r_min, r_max), dtype=np.float32)
        self.seen: list[tuple[int, ...]] = []

    def predict(self, observation, deterministic=True):
        self.seen.append(np.shape(observation))
        return self.action.copy(), None


class GoToGoalPolicy:
    """A real DirectNav policy: proportional control to the goal from the actor observation
    (body-frame goal at indices 8:12), as normalised actions in [-1, 1]."""

    u_min, u_max = np.array([-0.5, -0.5, -1.0]), np.array([1.0, 0.5, 1.0])

    def predict(self, observation, deterministic=True):
        gx, gy, s, c = observation[8:12]
        d = math.hypot(gx, gy)
        turn = math.atan2(s, c) if d < 0.6 else math.atan2(gy, gx)
        u = np.array([1.2 * gx, 1.2 * gy, 2.0 * turn])
        if d > 0.6:  # face the goal first, then walk
            u[:2] *= max(0.0, math.cos(math.atan2(gy, gx)))
        u = np.clip(u, self.u_min, self.u_max)
        a = np.where(u >= 0, u / self.u_max, -u / self.u_min)
        return a.astype(np.float32)


def test_learned_policy_acts_like_the_method_it_wraps() -> None:
    policy = ConstantRadiusPolicy(1.0)
    learned = LearnedPolicy(None, "RavenMeta-v0", policy=policy)
    kwargs = setting_env_kwargs("random", (0.02, 0.02, 0.02))
    ev = Evaluation([FixedRadiusMpc(1.0), learned], [0.06], episodes=2, seed=11, env_kwargs=kwargs)
    ev.run()
    a, b = (ev.column(m, 0.06).results for m in ev.methods)
    assert [r.seed for r in a] == [11, 12] == [r.seed for r in b]
    assert [r.metrics for r in a] == [r.metrics for r in b]
    assert set(policy.seen) == {(30,)}  # the actor observation only, never the critic's 60
    ev.close()


def test_learned_policy_of_another_observation_size_is_refused_by_name() -> None:
    import types

    policy = GoToGoalPolicy()
    policy.observation_space = types.SimpleNamespace(shape=(27,))  # a K = 3 DirectNav policy
    m = LearnedPolicy(None, "DirectNav-v0", policy=policy)
    env = gym.make("DirectNav-v0")
    m.reset(env, {})  # 27 = 15 + 4 * 3: accepted
    for kwargs, size in (({"num_obstacles": 4}, 31), ({"pose_history": 2}, 33)):
        other = gym.make("DirectNav-v0", **kwargs)
        with pytest.raises(ValueError, match=rf"expects observations of shape \(27,\).*"
                                             rf"pose_history=\d+ and obstacle_motion=.static. "
                                             rf"gives \({size},\)"):
            m.reset(other, {})
        other.close()
    env.close()


def test_learned_direct_nav_policy_reaches_the_goal() -> None:
    m = LearnedPolicy(None, "DirectNav-v0", policy=GoToGoalPolicy())
    col = Column(m, 0.0, {"num_obstacles": 0, "delay": 0.0, "sigma_pos": 0.0, "sigma_psi": 0.0})
    assert run_column(col, [0, 1])
    assert all(r.metrics.success for r in col.results), [r.metrics for r in col.results]
    assert m.name == "RL" and m.params()["env_id"] == "DirectNav-v0"
    col.env.close()


def test_learned_policy_model_directory_checks(tmp_path: Path) -> None:
    with pytest.raises(ModelNotFoundError, match=r"python train\.py --algo ppo --env DirectNav-v0"):
        LearnedPolicy(tmp_path / "none", "DirectNav-v0")
    with pytest.raises(ValueError, match="env_id"):
        LearnedPolicy(None, "Humanoid-v5", policy=GoToGoalPolicy())
    (tmp_path / "config.json").write_text(
        json.dumps({"env_id": "RavenMeta-v0", "env_kwargs": {"r_max": 1.8, "delay": [0, 0.08]}})
    )
    with pytest.raises(ValueError, match="trained on RavenMeta-v0"):
        LearnedPolicy(tmp_path, "DirectNav-v0", policy=GoToGoalPolicy())
    m = LearnedPolicy(tmp_path, "RavenMeta-v0", policy=ConstantRadiusPolicy(1.0))
    # Layout arguments only, not the training delay (and no histories: a profile must not
    # add them).
    assert m.env_kwargs() == {"r_max": 1.8, "pose_history": 0, "command_history": 0}
    # The action projection is part of the action map the model was trained with: it is kept.
    (tmp_path / "config.json").write_text(json.dumps(
        {"env_id": "RavenMeta-v0", "env_kwargs": {"r_max": 1.2, "r_min": 0.9, "keep_gaps": 1.0,
                                                  "sigma_obs": 0.0}}))
    m = LearnedPolicy(tmp_path, "RavenMeta-v0", policy=ConstantRadiusPolicy(1.0))
    assert m.env_kwargs() == {"r_max": 1.2, "r_min": 0.9, "keep_gaps": 1.0, "pose_history": 0,
                              "command_history": 0}
    env = gym.make(m.env_id, **m.env_kwargs())
    assert env.unwrapped.keep_gaps == 1.0
    env.close()


def test_learned_policy_sets_the_torch_threads_when_it_loads_a_model() -> None:
    torch = pytest.importorskip("torch")
    model = Path(__file__).resolve().parent.parent / "models" / "raven_meta_base"
    if not (model / "model.zip").is_file():
        pytest.skip("no shipped RAVEN model in this checkout")
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        LearnedPolicy(model, "RavenMeta-v0", torch_threads=None)
        assert torch.get_num_threads() == 2  # None leaves torch alone
        LearnedPolicy(model, "RavenMeta-v0")
        assert torch.get_num_threads() == 1  # the default: one thread
        with pytest.raises(ValueError, match="torch_threads"):
            LearnedPolicy(model, "RavenMeta-v0", torch_threads=0)
    finally:
        torch.set_num_threads(before)


def test_learned_policy_rejects_a_policy_for_another_observation_layout() -> None:
    policy = GoToGoalPolicy()
    policy.observation_space = gym.spaces.Box(-1, 1, (27,))
    m = LearnedPolicy(None, "DirectNav-v0", policy=policy)
    env = gym.make("DirectNav-v0", num_obstacles=2)
    _, info = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"\(27,\).*\(23,\)"):
        m.reset(env, info)
    env.close()


@pytest.mark.skipif(
    __import__("importlib").util.find_spec("raven_gym.training") is not None,
    reason="the trainer is installed; its loader is tested with it",
)
def test_load_policy_without_the_trainer_says_so(tmp_path: Path) -> None:
    with pytest.raises(LearnedMethodUnavailable, match=r"raven_gym\.training"):
        load_policy(tmp_path)


# -------------------------------------------------------------------------------- runner
def test_every_method_sees_the_same_seeded_scenarios() -> None:
    tracer = TraceObserver(episodes=2)
    ev = Evaluation(
        [FixedRadiusMpc(1.2), LearnedPolicy(None, "DirectNav-v0", policy=GoToGoalPolicy())],
        [0.0, 0.06],
        episodes=2,
        seed=7,
        env_kwargs=setting_env_kwargs(),
    )
    ev.run(observers=[tracer])
    traces = list(tracer.traces.values())
    assert len(traces) == 4
    for i in range(2):
        first = traces[0][i]
        assert first.seed == 7 + i
        for other in traces[1:]:
            np.testing.assert_array_equal(other[i].start, first.start)
            np.testing.assert_array_equal(other[i].goal, first.goal)
            np.testing.assert_array_equal(other[i].centers, first.centers)
    assert not np.array_equal(traces[0][0].centers, traces[0][1].centers)
    ev.close()


def test_an_episode_does_not_depend_on_the_episodes_before_it() -> None:
    kwargs = {"delay": 0.06, "sigma_pos": 0.02, "scenario": "random"}
    a = Column(InflationHeuristic(), 0.06, {**kwargs, **InflationHeuristic().env_kwargs()})
    b = Column(InflationHeuristic(), 0.06, dict(a.env_kwargs))
    run_column(a, [5, 6])
    run_column(b, [6])
    assert a.results[1] == b.results[0]
    a.env.close()
    b.env.close()


def test_stop_keeps_only_finished_episodes() -> None:
    calls = {"n": 0}

    def stop() -> bool:
        calls["n"] += 1
        return calls["n"] > 700  # part-way through the second (or a later) episode

    ev = Evaluation([FixedRadiusMpc()], [0.0, 0.06], episodes=3, env_kwargs={"scenario": "paper"})
    assert ev.run(stop=stop) is False and ev.interrupted
    col = ev.columns[0]
    assert 1 <= len(col.results) < 3 and ev.columns[1].results == []
    assert all(r.metrics.success for r in col.results)  # only whole episodes are kept
    ev.close()


def test_a_wrapper_horizon_shorter_than_the_envs_is_an_error() -> None:
    m = FixedRadiusMpc()
    col = Column(m, 0.0, {}, env=gym.make(m.env_id, max_episode_steps=5))
    with pytest.raises(RuntimeError, match="episode_metrics"):
        run_column(col, [0])
    col.env.close()


def test_evaluation_rejects_bad_settings() -> None:
    with pytest.raises(ValueError, match="duplicate"):
        Evaluation([FixedRadiusMpc(), FixedRadiusMpc()], [0.0], episodes=1)
    with pytest.raises(ValueError, match="seed"):
        Evaluation([FixedRadiusMpc()], [0.0], episodes=1, seed=-1)
    ev = Evaluation([FixedRadiusMpc()], [0.0], episodes=1, env_kwargs={"locomotion": "nope"})
    with pytest.raises(ValueError, match=r"MPC 1.0 m @ 0 s: .*locomotion"):
        ev.make_envs()
    with pytest.raises(ValueError, match="sigma_obs"):
        setting_env_kwargs("random", (0.0, 0.0, -1.0))


def test_command_scaling_of_the_go_to_goal_stand_in() -> None:
    # The stand-in's normalisation is the inverse of the env's command map.
    p = GoToGoalPolicy()
    obs = np.zeros(15, dtype=np.float32)
    obs[8:12] = (0.3, -0.1, 0.0, 1.0)
    a = p.predict(obs)
    u = command_from_action(a.tolist(), p.u_min.tolist(), p.u_max.tolist())
    np.testing.assert_allclose(u, [0.36, -0.12, 0.0], atol=1e-6)


def test_mpc_command_on_direct_nav_reproduces_the_mpc_baseline():
    """Oracle: the MPC baseline on RavenMeta-v0 (same seeds, delay, noise). MpcCommand drives
    DirectNav-v0 with its own DAVG + cf-MPC on the (float32) actor observation, so the two
    trajectories may differ only by that rounding."""
    from raven_gym.evaluation.methods import FixedRadiusMpc, MpcCommand

    seeds = [4000, 4001]
    common = {**setting_env_kwargs(sigmas=(0.02, 0.02, 0.02)), "delay": 0.06,
              "max_episode_seconds": 6.0}
    ref = Column(FixedRadiusMpc(1.05), 0.06, {**common, **FixedRadiusMpc(1.05).env_kwargs()})
    run_column(ref, seeds)
    method = MpcCommand(1.05)
    col = Column(method, 0.06, {**common, "decimation": 1})
    run_column(col, seeds)
    for a, b in zip(ref.metrics, col.metrics):
        assert a.success == b.success and a.fell == b.fell and a.n_steps == b.n_steps
        assert b.path_length == pytest.approx(a.path_length, rel=1e-4)
        assert b.max_penetration == pytest.approx(a.max_penetration, abs=1e-4)
    assert method.params() == {"method": "mpc_command", "radius": 1.05, "lookahead": 0,
                               "decimation": None, "anchored": True}
    assert method.key == "mpc_command_1.05" and method.env_id == "DirectNav-v0"
    with pytest.raises(ValueError, match="radius"):
        MpcCommand(0.0)


def test_command_lookahead_sends_the_plan_ahead():
    """MpcConfig.command_lookahead j: from rest with the goal straight ahead the MPC
    accelerates as hard as its rate bounds allow, so (analytic) its first move is
    du_max * ctrl_dt = 0.02 m/s and its input j steps ahead 0.02 + j * du_max * dt_mpc; the
    sent command is that input, and the next tick's bounds start from it (second command
    0.42 + 0.02 + 0.4 = 0.84 m/s at j = 4). j = 0 is the paper's MPC (0.02, 0.04, ...)."""
    expected = {0: [0.02, 0.04], 4: [0.42, 0.84]}
    for j, want in expected.items():
        method = FixedRadiusMpc(1.0, lookahead=j)
        env = gym.make("RavenMeta-v0", delay=0.0, sigma_pos=0.0, sigma_psi=0.0, sigma_obs=0.0,
                       num_obstacles=1, **method.env_kwargs())
        obs, info = env.reset(seed=0, options={"start": [0.0, 0.0, 0.0], "goal": [4.0, 0.0, 0.0],
                                               "obstacles": [[0.0, 3.0]]})
        method.reset(env, info)
        got = []
        for _ in range(2):
            obs, _, _, _, info = env.step(method.act(obs, env))
            got.append(info["command"][0])
        np.testing.assert_allclose(got, want, atol=1e-4)
        env.close()
    assert FixedRadiusMpc(1.1, lookahead=4).params() == {"method": "mpc", "radius": 1.1,
                                                          "lookahead": 4}
    assert FixedRadiusMpc(1.1, lookahead=4).key == "mpc_1.1_lead4"
    with pytest.raises(ValueError, match="command_lookahead"):
        MpcConfig(command_lookahead=20)


def test_free_first_move_labels_do_not_depend_on_the_previous_command():
    """``anchored=False``: the label is a function of the geometry, not of the previous
    command in the observation (the same observation with two different previous commands
    gives the same label, to the solver's tolerance), while the anchored teacher's label moves
    with it (its first move is rate-bounded from that command)."""
    from raven_gym.evaluation.methods import MpcCommand

    env = gym.make("DirectNav-v0", decimation=5, delay=0.0, sigma_pos=0.0, sigma_psi=0.0,
                   sigma_obs=0.0)
    obs, info = env.reset(seed=0, options={"start": [1.0, 0.0, 0.0], "goal": [7.0, 0.5, 0.0],
                                           "obstacles": [[4.0, 0.2], [5.5, 2.5], [3.0, -2.5]]})
    k = env.unwrapped.num_obstacles
    other = {key: value.copy() for key, value in obs.items()}
    other["actor"][12 + 4 * k : 12 + 4 * k + 3] = (0.6, -0.3, 0.5)
    labels = {}
    for anchored in (True, False):
        method = MpcCommand(1.1, lookahead=4, anchored=anchored)
        method.reset(env, info)
        labels[anchored] = (method.act(obs, env), method.act(other, env))
    np.testing.assert_allclose(labels[False][0], labels[False][1], atol=1e-3)
    assert np.max(np.abs(labels[True][0] - labels[True][1])) > 0.1
    assert MpcCommand(1.1, anchored=False).key == "mpc_command_1.1_free"
    with pytest.raises(ValueError, match="anchored"):
        MpcCommand(1.1, anchored=1)
    env.close()


def test_mpc_command_plans_for_the_held_command():
    """With decimation d the command is held for d ticks, so the MPC's first move may change
    the previous command by the slew over the hold, du_max * d * ctrl_dt, not one tick's.
    Oracles: from rest with the goal straight ahead and nothing in the way the first command is
    exactly that bound (1 m/s^2 * 5 * 0.02 s = 0.1 m/s, the MPC accelerates as hard as it may),
    every later command changes by at most it, and the held-command controller still reaches
    the goal of that scene (a controller planning per tick would creep at 0.02 m/s per 0.1 s)."""
    from raven_gym.evaluation.methods import MpcCommand

    env = gym.make("DirectNav-v0", decimation=5, num_obstacles=1, max_episode_seconds=12.0)
    far = [[0.0, 3.0]]
    obs, info = env.reset(seed=0, options={"start": [0.0, 0.0, 0.0], "goal": [3.0, 0.0, 0.0],
                                           "obstacles": far})
    method = MpcCommand(1.0)
    method.reset(env, info)
    u = env.unwrapped
    prev = np.zeros(3)
    for k in range(200):
        a = method.act(obs, env)
        command = command_from_action(a.tolist(), u.u_min.tolist(), u.u_max.tolist())
        bound = np.array(MpcConfig().du_max) * 5 * 0.02
        if k == 0:
            assert command[0] == pytest.approx(0.1, abs=1e-6)
        assert np.all(np.abs(command - prev) <= bound + 1e-6)
        prev = command
        obs, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            break
    metrics = info["episode_metrics"]
    assert metrics.success and metrics.time_to_completion < 6.0
    env.close()


def test_free_first_move_mpc_command_is_invariant_to_a_rigid_motion_of_the_scene():
    """The DirectNav students' teacher (``anchored=False``, lookahead 4, as in the shipped
    recipes) labels a state by the scene in the robot's body frame alone: rotating and
    translating robot, goal and obstacles together leaves its label unchanged (oracle: the
    planar Euclidean group acts on the scene; the planner's discs and the MPC's body-frame
    command are equivariant). This is why an actor may drop the world-frame fields."""
    from raven_gym.evaluation.methods import MpcCommand

    teacher = MpcCommand(1.1, lookahead=4, anchored=False)
    env = gym.make("DirectNav-v0", decimation=5)
    rng = np.random.default_rng(0)
    k = env.unwrapped.num_obstacles
    moved = 0
    for j in range(12):
        obs, info = env.reset(seed=300000 + j)
        teacher.reset(env, info)
        for _ in range(int(rng.integers(0, 25))):
            obs, _, term, trunc, info = env.step(teacher.act(obs, env))
            if term or trunc:
                break
        if term or trunc:
            continue
        th_, tx, ty = rng.uniform(-math.pi, math.pi), *rng.uniform(-3.0, 3.0, 2)
        c, s = math.cos(th_), math.sin(th_)
        x = obs["actor"].astype(np.float64).copy()
        for i in [0, 4, *range(12, 12 + 2 * k, 2)]:  # points: robot, goal, obstacles
            x[i], x[i + 1] = c * x[i] - s * x[i + 1] + tx, s * x[i] + c * x[i + 1] + ty
        for i in (2, 6):  # headings as (sin, cos)
            a = math.atan2(x[i], x[i + 1]) + th_
            x[i], x[i + 1] = math.sin(a), math.cos(a)
        label = teacher.act(obs, env)
        teacher.reset(env, info)
        np.testing.assert_allclose(teacher.act({"actor": x}, env), label, atol=1e-4)
        moved += int(np.abs(label).max() > 0.1)
    env.close()
    assert moved >= 8  # the labels compared are real commands, not the robot at rest
