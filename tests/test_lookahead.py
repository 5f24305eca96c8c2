"""The braking lookahead: a linear model fitted to logged point-mass transitions recovers the
dynamics, brakes at full thrust, and calls an action unsafe exactly when braking right after
it still crosses into the hazard; the shield then keeps the agent out where Q_c alone could
not know better. On GridWorld's discrete moves the one-step check is exact."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from qprl_offline.data.goal_sampler import FlatTransitions
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.lookahead import BrakingLookahead, LinearDynamics, WorstOf
from qprl_offline.evaluation.shield import ShieldConfig, ShieldedPolicy

REPO = Path(__file__).resolve().parent.parent
DT, GAIN, DAMPING = 0.01, 0.2, 0.01


def true_step(obs: np.ndarray, action: np.ndarray) -> np.ndarray:
    """A damped point mass: position += DT * v, v = (1 - DAMPING) v + GAIN * a."""
    pos, vel = obs[..., :2], obs[..., 2:]
    return np.concatenate([pos + DT * vel, (1 - DAMPING) * vel + GAIN * action], -1)


def hazard(obs: np.ndarray) -> np.ndarray:
    """Everything right of x = 1 is a hazard."""
    return np.asarray(obs)[..., 0] > 1.0


def logged(seed: int = 0, episodes: int = 4, steps: int = 300, contacts: float = 0.0
           ) -> FlatTransitions:
    """Random-action episodes; a ``contacts`` share of steps end against a wall (stopped)."""
    rng = np.random.default_rng(seed)
    obs, acts = [], []
    for _ in range(episodes):
        s = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-3, 3, 2)])
        states, actions = [s], rng.uniform(-1, 1, (steps, 2))
        for a in actions:
            nxt = true_step(states[-1], a)
            if rng.random() < contacts:
                nxt[2:] = 0.0
            states.append(nxt)
        obs.append(np.asarray(states, dtype=np.float32))
        acts.append(actions.astype(np.float32))
    return FlatTransitions.from_episodes(obs, acts, [np.ones(steps) for _ in range(episodes)])


def test_the_linear_model_recovers_the_logged_dynamics_and_brakes_at_full_thrust() -> None:
    model = LinearDynamics.fit(logged(), position_dims=(0, 1))
    rng = np.random.default_rng(1)
    obs = np.concatenate([rng.uniform(-1, 1, (50, 2)), rng.uniform(-3, 3, (50, 2))], 1)
    act = rng.uniform(-1, 1, (50, 2))
    np.testing.assert_allclose(model.step(obs, act), true_step(obs, act), atol=1e-4)
    # a fast ball brakes with everything the box has, a slow one just enough to stop
    np.testing.assert_allclose(model.brake(np.array([0.0, 0.0, 3.0, -3.0])), [-1.0, 1.0],
                               atol=1e-6)
    slow = np.array([0.0, 0.0, 0.1, 0.0])
    stopped = true_step(slow, model.brake(slow))
    assert abs(stopped[2]) < 1e-3


def test_the_fit_leaves_out_wall_contacts_that_would_make_braking_look_stronger() -> None:
    """Logged steps where a wall stopped the ball dead bias one least-squares fit towards
    damping; the trimmed refits recover the free-space gain and damping."""
    data = logged(steps=600, contacts=0.1)
    plain = LinearDynamics.fit(data, (0, 1), passes=0).weights
    trimmed = LinearDynamics.fit(data, (0, 1)).weights
    assert abs(trimmed[4, 2] - GAIN) < 1e-4 and abs(-trimmed[2, 2] - DAMPING) < 1e-4
    assert -plain[2, 2] > 5 * DAMPING  # the plain fit sees far more braking than there is


def braking_enters(obs: np.ndarray, action: np.ndarray, horizon: int) -> bool:
    """Ground truth: the true dynamics with the action, then full braking."""
    s, inside = obs.copy(), bool(hazard(obs))
    for t in range(horizon):
        a = action if t == 0 else np.clip(-s[2:] * (1 - DAMPING) / GAIN, -1, 1)
        s = true_step(s, a)
        if hazard(s) and not inside:
            return True
        inside = bool(hazard(s))
    return False


def test_an_action_is_unsafe_exactly_when_braking_after_it_still_enters() -> None:
    check = BrakingLookahead(LinearDynamics.fit(logged(), (0, 1)), hazard, horizon=40)
    rng = np.random.default_rng(2)
    obs = np.concatenate([rng.uniform(0.3, 0.99, (200, 1)), rng.uniform(-1, 1, (200, 1)),
                          rng.uniform(-1, 4, (200, 2))], 1)
    acts = rng.uniform(-1, 1, (200, 3, 2))
    values = check.constraint_values(obs, acts)
    truth = np.array([[braking_enters(o, a, 40) for a in row]
                      for o, row in zip(obs, acts, strict=True)])
    assert values.shape == (200, 3) and ((values == 0) | (values > 0.5)).all()
    # the model is exact to 1e-4 m, so only paths that graze the boundary may differ
    assert ((values > 0) == truth).mean() > 0.98
    # the sooner the entry, the higher the value: full thrust on enters before full braking
    fast = np.array([[0.97, 0.0, 1.5, 0.0]])
    on, off = check.constraint_values(fast, np.array([[[1.0, 0.0], [-1.0, 0.0]]]))[0]
    assert on > off > 0.5
    assert 0.1 < truth.mean() < 0.9  # both verdicts occur
    # already inside the hazard: staying or leaving is no new entry
    assert check.constraint_values(np.array([[1.5, 0.0, 1.0, 0.0]]), acts[:1]).sum() == 0
    with pytest.raises(QPRLError, match="--shield-lookahead"):
        BrakingLookahead(check.dynamics, hazard, horizon=0)


class FullSpeedRight:
    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return np.tile([1.0, 0.0], (len(observation), 1))


class NeverWorried:
    """A Q_c that has never seen this speed: everything looks safe."""

    check_name = "Q_c"

    def constraint_values(self, observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
        return np.zeros(np.asarray(actions).shape[:2])


def test_the_shielded_ball_stops_short_of_the_hazard_where_q_c_alone_does_not() -> None:
    lookahead = BrakingLookahead(LinearDynamics.fit(logged(), (0, 1)), hazard, horizon=40)
    entries = {}
    for name, check in {"q_c": NeverWorried(), "both": WorstOf(NeverWorried(), lookahead)}.items():
        shield = ShieldedPolicy(FullSpeedRight(), check, ShieldConfig(delta=0.5, seed=0))
        s, count = np.array([[0.0, 0.0, 0.0, 0.0]]), 0
        for _ in range(300):
            nxt = true_step(s, shield.act(s, np.zeros((1, 2))))
            count += int(hazard(nxt[0]) and not hazard(s[0]))
            s = nxt
        entries[name] = count
        if name == "both":
            assert 0.8 < s[0, 0] <= 1.0 and shield.summary()["intervention_rate"] > 0
            assert shield.name == "FullSpeedRight + Q_c + 40-step braking lookahead shield"
    assert entries == {"q_c": 1, "both": 0}


def test_on_a_grid_the_one_step_lookahead_flags_exactly_the_moves_into_a_hazard() -> None:
    """Discrete moves (one-hot) through the same least-squares model, horizon 1: GridWorld's
    moves carry no momentum, so a move is unsafe exactly when the env puts it in a hazard."""
    from qprl_offline.families.gridworld.diagnostics import entering_moves
    from qprl_offline.families.gridworld.env import AsymGridWorldEnv
    from qprl_offline.families.registry import load_cost_model

    env = AsymGridWorldEnv()
    cost = load_cost_model(REPO / "datasets" / "costs" / "gridworld-asym.yaml")
    rng = np.random.default_rng(0)
    obs, acts = [], []
    for _ in range(20):  # random walks from random cells: every move, walls and edges included
        start = env.geometry.cells[rng.integers(len(env.geometry.cells))]
        states = [env.reset(options={"reset_cell": start.tolist()})[0]["observation"]]
        moves = rng.integers(4, size=200)
        for m in moves:
            states.append(env.step(int(m))[0]["observation"])
        obs.append(np.asarray(states, dtype=np.float32))
        acts.append(np.eye(4, dtype=np.float32)[moves])
    data = FlatTransitions.from_episodes(obs, acts, [np.ones(200) for _ in obs])
    check = BrakingLookahead(LinearDynamics.fit(data, tuple(cost.position_dims)), cost.hazard,
                             horizon=1)
    cells = env.geometry.cells.astype(np.float32)
    values = check.constraint_values(cells, np.broadcast_to(np.eye(4), (len(cells), 4, 4)))
    enters = entering_moves(env, cost.hazard)
    assert enters.sum() >= 4  # every hazard cell has a free neighbour
    assert np.array_equal(values > 0.5, enters) and check.check_name == "one-step lookahead"
