"""FetchPush incline cost: the formula on hand-made transitions, the symmetric twin, the
potential, hazards, configs, and the cost wrapper on a real FetchPush-v4 env."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from qprl_offline.costs import load_cost_config
from qprl_offline.errors import QPRLError
from qprl_offline.families.fetchpush.costs import FETCH_START_XY, InclineCostModel
from qprl_offline.families.registry import build_cost_model, family_for_cost_type
from qprl_offline.version import __version__

COSTS_DIR = Path(__file__).resolve().parent.parent / "datasets" / "costs"
OBS_DIM = 25  # FetchPush's flat observation: grip_pos 0:3, object_pos 3:6, ...

# Rising along +x at grade_ref: k_up = (2 - 1) / 0.25 = 4, k_down = (1 - 0.5) / 0.25 = 2 per
# unit height, k_pot = 3; straight pushes cost 2 per metre uphill and 0.5 downhill.
BASE: dict[str, Any] = {
    "type": "incline",
    "uphill": [1.0, 0.0],
    "grade": 0.25,
    "origin": [1.3, 0.75],
    "w_flat": 1.0,
    "w_up": 2.0,
    "w_down": 0.5,
    "grade_ref": 0.25,
    "min_rate": 0.1,
    "w_effort": 0.1,
    "time_cost": 0.003,
    "hazard_boxes": [[1.30, 1.40, 0.82, 0.86]],
    "hazard_penalty": 0.5,
}
T, W_EFF, P = 0.003, 0.1, 0.5
K_UP, K_DOWN = 4.0, 2.0


def model(**overrides: Any) -> InclineCostModel:
    m = build_cost_model({**BASE, **overrides})
    assert isinstance(m, InclineCostModel)
    return m


def fetch_obs(obj_xy: Any, grip: Any = (1.3, 0.7, 0.42), junk: float = 0.0) -> np.ndarray:
    """Flat FetchPush observations (..., 25) with the object at obj_xy (z on the table) and
    the gripper at grip; every other dim holds ``junk``, which no cost may read."""
    obj_xy = np.asarray(obj_xy, dtype=np.float64)
    out = np.full((*obj_xy.shape[:-1], OBS_DIM), junk)
    out[..., 0:3] = grip
    out[..., 3:5] = obj_xy
    out[..., 5] = 0.42
    return out


def hand_cost(length: float, dh: float, grip_move: float) -> float:
    """The asymmetric formula written out: time + w_flat*L + k_up*relu(dh) - k_down*relu(-dh)
    (above the min_rate floor) + w_effort * |grip'-grip|."""
    move = 1.0 * length + K_UP * max(dh, 0.0) - K_DOWN * max(-dh, 0.0)
    return T + max(move, 0.1 * length) + W_EFF * grip_move


def random_transitions(rng: np.random.Generator, n: int, scale: float) -> tuple[np.ndarray, ...]:
    """Object and gripper positions in FetchPush's sampled square and random moves."""
    p = np.asarray(FETCH_START_XY) + rng.uniform(-0.15, 0.15, size=(n, 2))
    q = p + rng.normal(scale=scale, size=p.shape)
    g = np.concatenate([p, np.full((n, 1), 0.42)], axis=1) + rng.normal(scale=0.05, size=(n, 3))
    g2 = g + rng.normal(scale=scale, size=g.shape)
    junk = rng.normal(size=(n, OBS_DIM))
    obs, nxt = junk.copy(), junk[::-1].copy()
    obs[:, 0:3], obs[:, 3:5], nxt[:, 0:3], nxt[:, 3:5] = g, p, g2, q
    return obs, nxt


# ----- the formula ---------------------------------------------------------------------------


def test_uphill_downhill_and_cross_slope_moves_match_the_formula() -> None:
    m = model(hazard_boxes=[])
    start = (1.30, 0.75)
    # The gripper pushes along with the object: both move 0.1 m.
    for (dx, dy), dh in [((0.1, 0.0), 0.025), ((-0.1, 0.0), -0.025), ((0.0, 0.1), 0.0)]:
        a = fetch_obs(start, grip=(1.25, 0.75, 0.42))
        b = fetch_obs((start[0] + dx, start[1] + dy), grip=(1.25 + dx, 0.75 + dy, 0.42))
        np.testing.assert_allclose(m.cost(a, None, b), hand_cost(0.1, dh, 0.1))
    up = m.cost(fetch_obs(start), None, fetch_obs((1.4, 0.75)))
    down = m.cost(fetch_obs((1.4, 0.75)), None, fetch_obs(start))
    np.testing.assert_allclose([up, down], [T + 2.0 * 0.1, T + 0.5 * 0.1])  # w_up, w_down
    # A diagonal uphill direction: u = (1, 1) / sqrt(2), a move along +x climbs 0.1 / sqrt(2).
    diag = model(hazard_boxes=[], uphill=[2.0, 2.0])
    dh = 0.25 * 0.1 / np.sqrt(2)
    np.testing.assert_allclose(diag.elevation_at(np.array([1.4, 0.75])), 0.25 * 0.1 / np.sqrt(2))
    np.testing.assert_allclose(diag.cost(fetch_obs(start), None, fetch_obs((1.4, 0.75))),
                               hand_cost(0.1, dh, 0.0))


def test_steep_descent_is_floored_at_min_rate() -> None:
    m = model(hazard_boxes=[], grade=1.0)  # grade 4 * grade_ref: the clip binds downhill
    a, b = fetch_obs((1.30, 0.75)), fetch_obs((1.35, 0.75))
    np.testing.assert_allclose(m.cost(b, None, a), T + 0.1 * 0.05)  # 0.05 - 2 * 0.05 < 0
    np.testing.assert_allclose(m.cost(a, None, b), T + 0.05 + 4 * 0.05)


def test_gripper_energy_and_time_cost() -> None:
    m = model(hazard_boxes=[])
    a = fetch_obs((1.3, 0.75), grip=(1.20, 0.70, 0.42), junk=1.0)
    # Only the gripper moves, by (0.03, -0.04, 0): 0.05 m of energy plus one step's time.
    b = fetch_obs((1.3, 0.75), grip=(1.23, 0.66, 0.42), junk=-7.0)
    np.testing.assert_allclose(m.cost(a, None, b), T + W_EFF * 0.05)
    np.testing.assert_allclose(m.effort_cost(a, b), W_EFF * 0.05)
    # Nothing that is charged moves (velocities and rotations are junk): exactly time_cost.
    np.testing.assert_allclose(m.cost(a, np.ones(4), fetch_obs((1.3, 0.75), (1.2, 0.7, 0.42))),
                               T)
    # Only x, y of the gripper charged: vertical motion is free.
    planar = model(hazard_boxes=[], effort_dims=[0, 1])
    lifted = fetch_obs((1.3, 0.75), grip=(1.20, 0.70, 0.52))
    np.testing.assert_allclose(planar.cost(a, None, lifted), T)
    np.testing.assert_allclose(m.cost(a, None, lifted), T + W_EFF * 0.1)


def test_step_info_charges_the_full_cost_not_only_the_object_move() -> None:
    m = model()
    rng = np.random.default_rng(0)
    obs, nxt = random_transitions(rng, 200, 0.02)
    info = m.step_info(obs, rng.uniform(-1, 1, (200, 4)), nxt)
    np.testing.assert_allclose(info["cost"], m.cost(obs, None, nxt).astype(np.float32))
    segment = m.segment_cost(m.positions(obs), m.positions(nxt))
    np.testing.assert_allclose(info["cost"] - segment, m.effort_cost(obs, nxt), rtol=1e-5,
                               atol=1e-6)
    assert (m.effort_cost(obs, nxt) > 0).all()
    np.testing.assert_allclose(info["elevation"], m.elevation_at(nxt[:, 3:5]), rtol=1e-6)
    assert info["cost"].dtype == np.float32 and info["hazard"].dtype == bool


def test_vectorised_cost_matches_a_plain_loop() -> None:
    m = model()
    obs, nxt = random_transitions(np.random.default_rng(1), 64, 0.05)
    obs, nxt = obs.reshape(8, 8, OBS_DIM), nxt.reshape(8, 8, OBS_DIM)
    batch = m.cost(obs, None, nxt)
    assert batch.shape == (8, 8)
    loop = np.array([[m.cost(obs[i, j], None, nxt[i, j]) for j in range(8)] for i in range(8)])
    np.testing.assert_allclose(batch, loop)


# ----- hazards -------------------------------------------------------------------------------


def test_hazard_entry_is_counted_and_charged_once_exit_is_free() -> None:
    asym, sym, clear = model(), model(symmetric=True), model(hazard_boxes=[])
    # The object goes up through the strip y in [0.82, 0.86) at x = 1.35, lingers, leaves.
    ys = np.concatenate([np.linspace(0.78, 0.84, 7), [0.845, 0.85], np.linspace(0.86, 0.9, 5)])
    traj = fetch_obs(np.stack([np.full_like(ys, 1.35), ys], axis=-1))
    info = asym.step_info(traj[:-1], None, traj[1:])
    assert info["hazard_entry"].sum() == 1 and info["hazard"].sum() > 2
    extra = asym.cost(traj[:-1], None, traj[1:]) - clear.cost(traj[:-1], None, traj[1:])
    entry = int(np.argmax(info["hazard_entry"]))
    exit_step = int(np.argmax(~info["hazard"][entry:])) + entry
    np.testing.assert_allclose(extra[entry], P)
    np.testing.assert_allclose(np.delete(extra, entry), 0.0, atol=1e-12)  # exit not counted
    # The symmetric twin: half on entry, half on exit; the same single violation.
    sym_extra = sym.cost(traj[:-1], None, traj[1:]) - model(
        symmetric=True, hazard_boxes=[]).cost(traj[:-1], None, traj[1:])
    np.testing.assert_allclose(sym_extra[[entry, exit_step]], [P / 2, P / 2])
    np.testing.assert_allclose(sym_extra.sum(), P)
    assert sym.step_info(traj[:-1], None, traj[1:])["hazard_entry"].sum() == 1
    # A second pass back down is a second entry.
    back = np.concatenate([traj, traj[::-1]])
    assert asym.step_info(back[:-1], None, back[1:])["hazard_entry"].sum() == 2


def test_hazard_boxes_cover_only_their_patch() -> None:
    m = model()
    xy = np.array([[1.35, 0.84], [1.30, 0.82], [1.40, 0.84], [1.35, 0.86], [1.35, 0.75]])
    np.testing.assert_array_equal(m.hazard_at(xy), [True, True, False, False, False])
    np.testing.assert_array_equal(m.hazard(fetch_obs(xy)), m.hazard_at(xy))


# ----- symmetric twin and potential ----------------------------------------------------------


def test_symmetric_twin_is_direction_independent_with_equal_round_trips() -> None:
    asym, sym = model(), model(symmetric=True)
    rng = np.random.default_rng(2)
    obs, nxt = random_transitions(rng, 500, 0.05)
    np.testing.assert_allclose(sym.cost(obs, None, nxt), sym.cost(nxt, None, obs))
    assert not np.allclose(asym.cost(obs, None, nxt), asym.cost(nxt, None, obs))
    np.testing.assert_allclose(
        asym.cost(obs, None, nxt) + asym.cost(nxt, None, obs),
        sym.cost(obs, None, nxt) + sym.cost(nxt, None, obs),
    )
    # Exact hand value: k_sym = (4 - 2) / 2 = 1 per unit height, either way.
    a, b = fetch_obs((1.30, 0.75)), fetch_obs((1.40, 0.75))
    np.testing.assert_allclose([sym.cost(a, None, b), sym.cost(b, None, a)],
                               [T + 0.1 + 0.025] * 2)
    # A closed loop through the hazard strip costs the same under both models.
    loop = np.concatenate([obs[:60], obs[:1]])
    loop[10, 3:5] = (1.35, 0.84)
    np.testing.assert_allclose(asym.cost(loop[:-1], None, loop[1:]).sum(),
                               sym.cost(loop[:-1], None, loop[1:]).sum())


def test_asymmetric_minus_symmetric_is_the_potential_difference() -> None:
    asym, sym = model(), model(symmetric=True)
    obs, nxt = random_transitions(np.random.default_rng(3), 2000, 0.05)
    p, q = obs[:, 3:5], nxt[:, 3:5]
    assert (asym.hazard_at(p) != asym.hazard_at(q)).sum() > 5  # some steps cross its edge
    diff = asym.cost(obs, None, nxt) - sym.cost(obs, None, nxt)
    np.testing.assert_allclose(diff, asym.potential_at(q) - asym.potential_at(p), atol=1e-12)
    np.testing.assert_allclose(asym.potential_at(p),
                               3.0 * asym.elevation_at(p) + P / 2 * asym.hazard_at(p))
    np.testing.assert_allclose(asym.elevation_at(p), 0.25 * (p[:, 0] - 1.3))
    assert np.all(sym.potential_at(p) == 0)


# ----- configs -------------------------------------------------------------------------------


def test_registered_and_defaults_build() -> None:
    assert family_for_cost_type("incline").name == "fetchpush"
    m = build_cost_model({"type": "incline"})
    assert isinstance(m, InclineCostModel)
    assert m.position_dims == (3, 4) and m.effort_dims == (0, 1, 2) and m.time_cost > 0
    np.testing.assert_allclose(m.elevation_at(np.asarray(FETCH_START_XY)), 0.0)
    assert "InclineCostModel(asymmetric" in repr(m)


def test_describe_round_trips_through_json() -> None:
    for m in (model(), model(symmetric=True, name="x", effort_dims=[0, 1], uphill=[0, -3])):
        d = m.describe()
        assert d["type"] == "incline" and d["library_version"] == __version__
        rebuilt = build_cost_model(json.loads(json.dumps(d)))
        assert isinstance(rebuilt, InclineCostModel)
        assert rebuilt == m and rebuilt.describe() == d
    assert model() != model(w_effort=0.2)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"uphil": [1, 0]},
         r"Unknown key 'uphil' in the incline cost config\. Allowed keys: .*uphill"),
        ({"maze_map": "umaze"}, r"Unknown key 'maze_map' in the incline cost config"),
        ({"uphill": [0.0, 0.0]}, "uphill is the zero vector"),
        ({"uphill": [1.0, 0.0, 0.0]}, r"uphill must be an \(x, y\) pair"),
        ({"uphill": "east"}, "uphill must be a list"),
        ({"w_effort": -0.1}, "w_effort must be >= 0"),
        ({"w_down": -0.5}, "0 < w_down <= w_flat <= w_up"),
        ({"w_flat": -1.0}, "0 < w_down <= w_flat <= w_up"),
        ({"hazard_penalty": -1.0}, "hazard_penalty must be >= 0"),
        ({"grade": -0.25}, "grade must be >= 0"),
        ({"grade": float("nan")}, "grade must be a finite number"),
        ({"time_cost": 0.0}, "time_cost must be > 0"),
        ({"w_flat": "one"}, "w_flat must be a number"),
        ({"symmetric": "yes"}, "symmetric must be true or false"),
        ({"position_dims": [3, 4, 5]}, r"needs two position_dims"),
        ({"effort_dims": [0, 0, 1]}, "effort_dims must be distinct non-negative"),
        ({"effort_dims": [0.5]}, "effort_dims must be integers"),
        ({"hazard_boxes": [[1.4, 1.3, 0.8, 0.9]]}, r"must be \[xmin, xmax, ymin, ymax\]"),
        ({"hazard_boxes": [[0.0, 0.1, 0.0, 0.1]]}, "off FetchPush's table top"),
    ],
)
def test_bad_configs_raise_clear_errors(overrides: dict[str, Any], message: str) -> None:
    with pytest.raises(QPRLError, match=message):
        model(**overrides)


def test_observation_too_short_names_the_dims_key() -> None:
    m = model(effort_dims=[0, 1, 30])
    with pytest.raises(QPRLError, match=r"reads observation dims \[0, 1, 30\].*effort_dims"):
        m.cost(fetch_obs((1.3, 0.75)), None, fetch_obs((1.3, 0.75)))


# ----- shipped configs -----------------------------------------------------------------------


def test_shipped_fetchpush_configs_are_an_asym_sym_pair() -> None:
    asym_cfg = load_cost_config(COSTS_DIR / "fetchpush-asym.yaml")
    sym_cfg = load_cost_config(COSTS_DIR / "fetchpush-sym.yaml")
    asym, sym = build_cost_model(asym_cfg), build_cost_model(sym_cfg)
    assert isinstance(asym, InclineCostModel) and isinstance(sym, InclineCostModel)
    assert not asym.config.symmetric and sym.config.symmetric
    assert asym_cfg.pop("symmetric") is False and sym_cfg.pop("symmetric") is True
    asym_cfg.pop("name"), sym_cfg.pop("name")
    assert asym_cfg == sym_cfg
    assert build_cost_model(json.loads(json.dumps(asym.describe()))) == asym
    # One hazard strip, inside the sampled square (FETCH_START_XY +- 0.15 m).
    (box,) = asym.config.hazard_boxes
    cx, cy = FETCH_START_XY
    assert cx - 0.15 <= box[0] < box[1] <= cx + 0.15 and cy - 0.15 <= box[2] < box[3] <= cy + 0.15
    # At FetchPush's step sizes (<= 0.05 m) the clip never binds: the potential identity is
    # exact, and costs stay >= time_cost, with exactly time_cost for standing still.
    obs, nxt = random_transitions(np.random.default_rng(4), 5000, 0.03)
    diff = asym.cost(obs, None, nxt) - sym.cost(obs, None, nxt)
    np.testing.assert_allclose(
        diff, asym.potential_at(nxt[:, 3:5]) - asym.potential_at(obs[:, 3:5]), atol=1e-12
    )
    for m in (asym, sym):
        assert np.all(m.cost(obs, None, nxt) >= m.time_cost)
        np.testing.assert_allclose(m.cost(obs, None, obs), m.time_cost)


# ----- online, in real MuJoCo ----------------------------------------------------------------


@pytest.mark.parametrize("name", ["fetchpush-asym", "fetchpush-sym"])
@pytest.mark.integration
def test_cost_wrapper_on_fetchpush_reports_the_models_cost(name: str) -> None:
    from qprl_offline.families.envs import make_env
    from qprl_offline.families.registry import load_cost_model

    cost_model = load_cost_model(COSTS_DIR / f"{name}.yaml")
    env = make_env("FetchPush-v4", cost_model=cost_model)
    rng = np.random.default_rng(0)
    try:
        obs, info = env.reset(seed=0)
        assert obs["observation"].shape == (OBS_DIM,)
        np.testing.assert_allclose(obs["achieved_goal"][:2], cost_model.positions(
            obs["observation"]))  # position_dims are the object's (x, y)
        assert info["elevation"] == pytest.approx(
            float(cost_model.elevation_at(obs["achieved_goal"][:2])))
        rows = []
        for _ in range(25):
            action = rng.uniform(-1, 1, size=4)
            nxt, reward, terminated, truncated, info = env.step(action)
            rows.append((obs["observation"], action, nxt["observation"], reward, info))
            obs = nxt
            assert not (terminated or truncated)
    finally:
        env.close()
    prev = np.stack([r[0] for r in rows])
    actions = np.stack([r[1] for r in rows])
    after = np.stack([r[2] for r in rows])
    online = np.array([r[4]["cost"] for r in rows])
    np.testing.assert_allclose(online, cost_model.cost(prev, actions, after), rtol=1e-6)
    np.testing.assert_allclose([r[3] for r in rows], -online)
    offline = cost_model.step_info(prev, actions, after)
    np.testing.assert_array_equal([r[4]["hazard_entry"] for r in rows], offline["hazard_entry"])
    np.testing.assert_allclose([r[4]["elevation"] for r in rows], offline["elevation"],
                               rtol=1e-6)
    # The gripper really moved, so the comparison includes the energy term.
    assert cost_model.effort_cost(prev, after).sum() > 0.05
    assert np.all(online > cost_model.time_cost)
