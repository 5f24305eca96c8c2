"""Pieces every learner shares: dual-ascent multipliers, the data spec a model is built from,
checkpoint metadata and checks, a finite-loss guard, and the numpy goal-policy adapter.
"""

from __future__ import annotations

import json
import math
import platform
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import lightning
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from qprl_offline.errors import QPRLError
from qprl_offline.version import __version__

MULTIPLIER_MODES = ("softplus", "projected")
SPEC_KEYS = (
    "obs_dim",
    "action_dim",
    "goal_dim",
    "goal_dims",
    "goal_template",
    "obs_mean",
    "obs_std",
    "step_cost",
    "dataset_id",
    "env_id",
    "env_kwargs",
)


# ---------------------------------------------------------------------- dual ascent


class DualMultiplier(nn.Module):
    """A Lagrange multiplier ``lambda >= 0`` learned by gradient *ascent* on its constraint.

    ``softplus``: ``lambda = softplus(raw)``, positive for any ``raw`` (QRL's choice).
    ``projected``: ``lambda = raw``, clamped to ``>= 0`` after every step by ``project_``.
    ``ascent_loss(violation)`` is ``-lambda * violation`` with the violation held constant, so a
    descent step on it raises ``lambda`` while the constraint is broken (violation > 0) and
    lowers it while it holds.
    """

    def __init__(self, init: float, mode: str = "softplus"):
        super().__init__()
        if mode not in MULTIPLIER_MODES:
            raise QPRLError(
                f"Unknown multiplier mode {mode!r}; use one of {MULTIPLIER_MODES} "
                "(softplus keeps lambda positive by construction, projected clamps it at 0)."
            )
        if init < 0 or (mode == "softplus" and init == 0):
            raise QPRLError(
                f"Lagrange multiplier init {init} must be > 0 for softplus, >= 0 for projected."
            )
        self.mode = mode
        raw = _softplus_inverse(init) if mode == "softplus" else float(init)
        self.raw = nn.Parameter(torch.tensor(raw, dtype=torch.float32))

    def value(self) -> torch.Tensor:
        return F.softplus(self.raw) if self.mode == "softplus" else self.raw

    def ascent_loss(self, violation: torch.Tensor) -> torch.Tensor:
        return -self.value() * violation.detach()

    @torch.no_grad()
    def project_(self) -> None:
        if self.mode == "projected":
            self.raw.clamp_(min=0.0)


def _softplus_inverse(y: float) -> float:
    return y if y > 20.0 else math.log(math.expm1(y))


# ---------------------------------------------------------------------- data spec


def _plain(value: Any) -> Any:
    """Numpy scalars/arrays and tuples -> JSON types, so hparams load with weights_only=True."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return json.loads(json.dumps(value, default=str))


def data_spec(dm: Any) -> dict[str, Any]:
    """What a model must know about its data, as plain types: dims, goal lifting, obs stats.

    ``step_cost`` is the median step cost of the training transitions: learners measure
    distances in units of it, so one set of hyperparameters fits datasets with different
    cost scales. It is 1.0 where the data module does not expose its transitions.
    """
    step_cost = 1.0
    transitions = getattr(dm, "train_transitions", None)
    if transitions is not None:
        costs = np.asarray(transitions.costs)[np.asarray(transitions.valid_indices)]
        if costs.size and np.isfinite(costs).all() and float(np.median(costs)) > 0:
            step_cost = float(np.median(costs))
    spec = {
        "obs_dim": int(dm.obs_dim),
        "action_dim": int(dm.action_dim),
        "goal_dim": int(dm.goal_dim),
        "goal_dims": [int(d) for d in np.asarray(dm.goal_dims).reshape(-1)],
        "goal_template": np.asarray(dm.goal_template, dtype=np.float64).reshape(-1).tolist(),
        "obs_mean": np.asarray(dm.obs_mean, dtype=np.float64).reshape(-1).tolist(),
        "obs_std": np.asarray(dm.obs_std, dtype=np.float64).reshape(-1).tolist(),
        "step_cost": step_cost,
        "dataset_id": getattr(dm, "dataset_id", None),
        "env_id": getattr(dm, "env_id", None),
        "env_kwargs": _plain(getattr(dm, "env_kwargs", None) or {}),
    }
    return validate_spec(spec)


def make_spec(
    obs_dim: int,
    action_dim: int,
    goal_dims: Sequence[int],
    *,
    obs_mean: Sequence[float] | None = None,
    obs_std: Sequence[float] | None = None,
    goal_template: Sequence[float] | None = None,
    step_cost: float = 1.0,
) -> dict[str, Any]:
    """A spec from explicit dims (no data module): unit stats and a zero goal template."""
    mean = [0.0] * obs_dim if obs_mean is None else list(obs_mean)
    return validate_spec(
        {
            "obs_dim": obs_dim,
            "action_dim": action_dim,
            "goal_dim": len(goal_dims),
            "goal_dims": list(goal_dims),
            "goal_template": list(mean) if goal_template is None else list(goal_template),
            "obs_mean": mean,
            "obs_std": [1.0] * obs_dim if obs_std is None else list(obs_std),
            "step_cost": step_cost,
            "dataset_id": None,
            "env_id": None,
            "env_kwargs": {},
        }
    )


def validate_spec(spec: Mapping[str, Any] | None) -> dict[str, Any]:
    """Check a spec's keys and shapes; a wrong one is a user mistake, said in one paragraph."""
    if spec is None:
        raise QPRLError(
            "This learner needs the data's dimensions and statistics (spec=None was given). "
            "Build it with `QPRL.from_datamodule(dm)`, pass `spec=make_spec(obs_dim, "
            "action_dim, goal_dims)`, or run it through `qprl fit`, which links them from data."
        )
    missing = [k for k in SPEC_KEYS if k not in spec]
    unknown = [k for k in spec if k not in SPEC_KEYS]
    if missing or unknown:
        raise QPRLError(
            f"Invalid data spec: missing keys {missing}, unknown keys {unknown}. A spec has "
            f"exactly {list(SPEC_KEYS)}; build one with data_spec(dm) or make_spec(...)."
        )
    out = {k: _plain(spec[k]) for k in SPEC_KEYS}
    obs_dim, goal_dims = int(out["obs_dim"]), [int(d) for d in out["goal_dims"]]
    for key in ("goal_template", "obs_mean", "obs_std"):
        if len(out[key]) != obs_dim:
            raise QPRLError(
                f"Invalid data spec: {key} has {len(out[key])} entries but obs_dim is {obs_dim}."
            )
    if len(goal_dims) != int(out["goal_dim"]) or not all(0 <= d < obs_dim for d in goal_dims):
        raise QPRLError(
            f"Invalid data spec: goal_dims {goal_dims} must be goal_dim={out['goal_dim']} "
            f"observation indices in 0..{obs_dim - 1}."
        )
    if not float(out["step_cost"]) > 0:
        raise QPRLError(f"Invalid data spec: step_cost {out['step_cost']} must be > 0.")
    return out


def dims_of(source: Any) -> tuple[dict[str, int], str]:
    """(obs_dim, action_dim, goal_dim) of a data module, a goal-dict gym env or a spec dict."""
    if isinstance(source, Mapping):
        dims = {k: int(source[k]) for k in ("obs_dim", "action_dim", "goal_dim")}
        return dims, str(source.get("dataset_id") or "the given spec")
    if hasattr(source, "observation_space") and hasattr(source, "action_space"):
        space = source.observation_space
        try:
            obs = int(np.prod(space["observation"].shape))
            goal = int(np.prod(space["desired_goal"].shape))
        except (KeyError, TypeError) as err:
            raise QPRLError(
                f"Env {source} has observation space {space}; a goal-conditioned learner needs "
                "a Dict space with 'observation' and 'desired_goal'."
            ) from err
        act = int(np.prod(source.action_space.shape))
        spec = getattr(source, "spec", None)
        name = f"env {spec.id}" if spec is not None else f"env {type(source).__name__}"
        return {"obs_dim": obs, "action_dim": act, "goal_dim": goal}, name
    dims = {k: int(getattr(source, k)) for k in ("obs_dim", "action_dim", "goal_dim")}
    return dims, f"dataset {getattr(source, 'dataset_id', type(source).__name__)}"


def check_compatible(spec: Mapping[str, Any], source: Any, *, model_name: str = "model") -> None:
    """Raise QPRLError naming both sides when a model's dims differ from a dataset's or env's."""
    theirs, what = dims_of(source)
    ours = {k: int(spec[k]) for k in ("obs_dim", "action_dim", "goal_dim")}
    if ours != theirs:
        trained_on = spec.get("dataset_id") or "explicit dims"
        raise QPRLError(
            f"Dimension mismatch: the {model_name} was built for {trained_on} with "
            f"{_fmt(ours)}, but {what} has {_fmt(theirs)}. Use a checkpoint trained on data "
            "with the same observation, action and goal spaces (or train a new one)."
        )


def _fmt(dims: Mapping[str, int]) -> str:
    return ", ".join(f"{k}={v}" for k, v in dims.items())


# ---------------------------------------------------------------------- checkpoints


def checkpoint_metadata(learner: str) -> dict[str, Any]:
    """Versions stored beside the weights, so a checkpoint says what wrote it."""
    return {
        "learner": learner,
        "library_version": __version__,
        "torch_version": str(torch.__version__),
        "lightning_version": str(lightning.__version__),
        "python_version": platform.python_version(),
    }


def load_checkpoint(path: str | Path, *, learner: str | None = None) -> dict[str, Any]:
    """``torch.load(weights_only=True)`` with user-facing errors and a check of what wrote it."""
    path = Path(path)
    if not path.is_file():
        raise QPRLError(
            f"Checkpoint {str(path)!r} does not exist. `qprl fit` writes checkpoints under "
            "runs/<name>/checkpoints/ (last.ckpt is the newest)."
        )
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # truncated, not a torch file, or unsafe pickle content
        raise QPRLError(
            f"Checkpoint {str(path)!r} could not be read with torch.load(weights_only=True) "
            f"({type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}). It may be "
            "truncated or not a checkpoint written by this library."
        ) from err
    meta = payload.get("qprl") if isinstance(payload, Mapping) else None
    if not isinstance(meta, Mapping) or "hyper_parameters" not in payload:
        raise QPRLError(
            f"Checkpoint {str(path)!r} was not written by a qprl-offline learner (it has no "
            "'qprl' metadata or hyperparameters)."
        )
    if learner is not None and meta.get("learner") != learner:
        raise QPRLError(
            f"Checkpoint {str(path)!r} holds a {meta.get('learner')!r} model, not {learner!r}; "
            f"load it with that learner's class."
        )
    return dict(payload)


def check_finite(
    losses: Mapping[str, torch.Tensor], step: int, *, last_checkpoint: str | None = None
) -> None:
    """Stop training on the first non-finite loss, naming it and the step, before any update.

    Raising before ``optimizer.step`` keeps the weights (and every checkpoint on disk) as they
    were after the last good step.
    """
    values = torch.stack([v.detach().float().reshape(()) for v in losses.values()])
    if bool(torch.isfinite(values).all()):
        return
    name, value = next((k, v) for k, v in losses.items() if not torch.isfinite(v).all())
    where = (
        f"The last good checkpoint is {last_checkpoint}."
        if last_checkpoint
        else "No checkpoint had been written yet."
    )
    raise QPRLError(
        f"Training stopped: loss {name!r} became {float(value.detach())} at step {step}. The "
        f"weights were not updated with it. {where} Lower the learning rates, enable gradient "
        "clipping "
        "(optim.grad_clip_norm), or check the dataset for extreme costs."
    )


# ---------------------------------------------------------------------- policies


class GoalPolicy:
    """The goal-policy protocol over a torch policy: numpy ``act(obs, desired_goal) -> actions``.

    Desired goals (goal space) are lifted to goal states exactly as the data module lifts
    training goals: the goal template with the goal dims replaced.
    """

    def __init__(
        self,
        act_states: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
        *,
        obs_dim: int,
        action_dim: int,
        goal_dims: Sequence[int],
        goal_template: Sequence[float] | np.ndarray,
        device: torch.device | str = "cpu",
        name: str = "policy",
    ):
        self._act_states = act_states
        self.obs_dim = int(obs_dim)
        self.action_dim = int(action_dim)
        self.goal_dims = np.asarray(list(goal_dims), dtype=np.int64)
        self.goal_template = np.asarray(goal_template, dtype=np.float32).reshape(-1)
        self.device = torch.device(device)
        self.name = name

    def lift_goals(self, desired_goal: np.ndarray) -> np.ndarray:
        goals = np.asarray(desired_goal, dtype=np.float32)
        out = np.empty(goals.shape[:-1] + (self.obs_dim,), dtype=np.float32)
        out[...] = self.goal_template
        out[..., self.goal_dims] = goals
        return out

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float32)
        goal = np.asarray(desired_goal, dtype=np.float32)
        single = obs.ndim == 1
        if single:
            obs, goal = obs[None], goal[None]
        if (
            obs.ndim != 2
            or goal.ndim != 2
            or obs.shape[1] != self.obs_dim
            or goal.shape[1] != len(self.goal_dims)
            or obs.shape[0] != goal.shape[0]
        ):
            raise QPRLError(
                f"{self.name}.act expects observations (N, {self.obs_dim}) and desired goals "
                f"(N, {len(self.goal_dims)}), got {obs.shape} and {goal.shape}. Is this "
                "checkpoint meant for this environment?"
            )
        with torch.inference_mode():
            actions = self._act_states(
                torch.from_numpy(obs).to(self.device),
                torch.from_numpy(self.lift_goals(goal)).to(self.device),
            )
        out = actions.float().cpu().numpy().clip(-1.0, 1.0)
        return out[0] if single else out
