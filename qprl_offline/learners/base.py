"""What every learner shares: the data spec a model is built from, config plumbing,
checkpoints, dual-ascent multipliers, and ``GoalLearner``, the LightningModule plumbing.

* The data spec: dims, goal lifting, observation statistics, the median step cost and the
  cost model the data was relabelled with, so a checkpoint is self-contained.
* Config plumbing: each learner's config is a frozen dataclass of frozen section
  dataclasses; ``build_config`` accepts a section as its dataclass, a plain dict (how
  checkpoints store it) or None, and names any unknown key.
* ``GoalLearner``: spec, seeding, checkpoint metadata, ``load``, ``from_datamodule``, the
  goal-policy ``act``, one-backward manual optimisation with named parameter groups and the
  NaN guard.

Every learner takes one backward pass per step: the actor's path through the critic runs
with the critic frozen (so it trains only the actor, against the critic as it was before
the step), and one AdamW with named parameter groups (each with its own learning rate)
applies the update, which keeps Lightning's ``global_step`` equal to the number of training
steps (in manual optimisation Lightning counts every ``optimizer.step()`` call as a step).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
import platform
import typing
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import lightning
import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from lightning.pytorch.callbacks import EMAWeightAveraging
from torch import nn

from qprl_offline.data.batch import GoalBatch
from qprl_offline.data.goal_sampler import lift_goals
from qprl_offline.errors import QPRLError
from qprl_offline.learners.losses import Metrics
from qprl_offline.models.actions import BOX, BOX_DEFAULT, DISCRETE, ActionSpace
from qprl_offline.plain import to_plain
from qprl_offline.version import __version__

_C = TypeVar("_C")
_L = TypeVar("_L", bound="GoalLearner")

MULTIPLIER_MODES = ("softplus", "projected", "log")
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
    "cost_model",
    "action_space",
)
OPTIONAL_SPEC_KEYS = {"cost_model": None, "action_space": dict(BOX_DEFAULT)}
"""Keys a spec may lack (checkpoints written before they existed), with their default."""


# ---------------------------------------------------------------------- dual ascent


class DualMultiplier(nn.Module):
    """A Lagrange multiplier ``lambda >= 0`` learned by gradient *ascent* on its constraint.

    ``softplus``: ``lambda = softplus(raw)``, positive for any ``raw`` (QRL's choice).
    ``projected``: ``lambda = raw``, clamped to ``>= 0`` after every step by ``project_``.
    ``log``: ``lambda = exp(raw)``, with ``raw`` clamped to ``[log min_value, log max_value]``
    after every step: a step moves lambda by a factor, not an amount, and the floor keeps a
    multiplier whose constraint holds for a long time from dying (softplus decays towards
    zero and then needs thousands of steps to recover).
    ``ascent_loss(violation)`` is ``-lambda * violation`` with the violation held constant, so a
    descent step on it raises ``lambda`` while the constraint is broken (violation > 0) and
    lowers it while it holds.
    """

    def __init__(self, init: float, mode: str = "softplus", *, min_value: float = 1e-3,
                 max_value: float = 1e3):
        super().__init__()
        if mode not in MULTIPLIER_MODES:
            raise QPRLError(
                f"Unknown multiplier mode {mode!r}; use one of {MULTIPLIER_MODES} "
                "(softplus keeps lambda positive by construction, projected clamps it at 0, "
                "log moves it by factors between a floor and a ceiling)."
            )
        if init < 0 or (mode in ("softplus", "log") and init == 0):
            raise QPRLError(
                f"Lagrange multiplier init {init} must be > 0 for softplus and log, >= 0 for "
                "projected."
            )
        if mode == "log" and not 0 < min_value <= init <= max_value:
            raise QPRLError(
                f"A log multiplier needs 0 < min ({min_value}) <= init ({init}) <= max "
                f"({max_value})."
            )
        self.mode = mode
        self.log_bounds = (math.log(min_value), math.log(max_value)) if mode == "log" else None
        raw = {"softplus": _softplus_inverse(init), "log": math.log(init)}.get(mode, float(init))
        self.raw = nn.Parameter(torch.tensor(raw, dtype=torch.float32))

    def value(self) -> torch.Tensor:
        if self.mode == "softplus":
            return F.softplus(self.raw)
        return self.raw.exp() if self.mode == "log" else self.raw

    def ascent_loss(self, violation: torch.Tensor) -> torch.Tensor:
        return -self.value() * violation.detach()

    @torch.no_grad()
    def project_(self) -> None:
        if self.mode == "projected":
            self.raw.clamp_(min=0.0)
        elif self.log_bounds is not None:
            self.raw.clamp_(*self.log_bounds)


def _softplus_inverse(y: float) -> float:
    return y if y > 20.0 else math.log(math.expm1(y))


# ---------------------------------------------------------------------- data spec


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
        "env_kwargs": to_plain(getattr(dm, "env_kwargs", None) or {}),
        "cost_model": to_plain(getattr(dm, "cost_model_config", None)),
        "action_space": getattr(dm, "action_space", ActionSpace(BOX, int(dm.action_dim)))
        .describe(),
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
    discrete: bool = False,
) -> dict[str, Any]:
    """A spec from explicit dims (no data module): unit stats and a zero goal template;
    ``discrete`` makes the ``action_dim`` actions a Discrete space."""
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
            "cost_model": None,
            "action_space": ActionSpace(DISCRETE if discrete else BOX, action_dim).describe(),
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
    spec = {**OPTIONAL_SPEC_KEYS, **spec}
    missing = [k for k in SPEC_KEYS if k not in spec]
    unknown = [k for k in spec if k not in SPEC_KEYS]
    if missing or unknown:
        raise QPRLError(
            f"Invalid data spec: missing keys {missing}, unknown keys {unknown}. A spec has "
            f"exactly {list(SPEC_KEYS)}; build one with data_spec(dm) or make_spec(...)."
        )
    out = {k: to_plain(spec[k]) for k in SPEC_KEYS}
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
    if not isinstance(out["action_space"], Mapping):
        raise QPRLError(f"Invalid data spec: action_space {out['action_space']!r} must be a "
                        "mapping such as {'type': 'box'} or {'type': 'discrete', 'n': 4}.")
    ActionSpace.from_spec(out)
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
        spec = getattr(source, "spec", None)
        name = f"env {spec.id}" if spec is not None else f"env {type(source).__name__}"
        act = ActionSpace.from_gym(source.action_space, name).dim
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


def check_same_data(saved: Mapping[str, Any], current: Mapping[str, Any]) -> None:
    """A resumed run must continue on the very data it started on: the same dataset id, cost
    model and observation statistics (the data's fingerprint). Resuming on the symmetric twin
    or another maze would silently re-tag the checkpoint with that dataset's cost model."""
    differs = []
    for key in ("dataset_id", "cost_model", "step_cost"):
        if saved.get(key) is not None and saved.get(key) != current.get(key):
            differs.append(key)
    for key in ("obs_mean", "obs_std"):
        a, b = saved.get(key), current.get(key)
        if a is not None and b is not None and (
                len(a) != len(b) or not np.allclose(a, b, rtol=1e-5, atol=1e-6)):
            differs.append(key)
    if differs:
        raise QPRLError(
            f"This checkpoint was trained on {saved.get('dataset_id')!r}, and the run now reads "
            f"{current.get('dataset_id')!r}; they differ in {', '.join(differs)}. Resuming "
            "would continue on other data and re-tag the checkpoint with its cost model. To "
            "train on this dataset, start a fresh run: drop --ckpt_path, and give it its own "
            "folder (--trainer.default_root_dir and the checkpoint callback's dirpath)."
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


def read_checkpoint(path: str | Path, *, learner: str | None = None) -> dict[str, Any]:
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


DIVERGENCE_LIMIT = 1e10
"""A loss term beyond this magnitude has diverged (a sound run's terms stay below about 1e5:
distances in the hundreds of median steps, squared, times multipliers of at most 1e3)."""


def check_finite(
    losses: Mapping[str, torch.Tensor], step: int, *, last_checkpoint: str | None = None
) -> None:
    """Stop training on the first non-finite or exploding loss (beyond ``DIVERGENCE_LIMIT``),
    naming it and the step, before any update.

    Raising before ``optimizer.step`` keeps the weights (and every checkpoint on disk) as they
    were after the last good step.
    """
    values = torch.stack([v.detach().float().reshape(()) for v in losses.values()])
    if bool((values.abs() <= DIVERGENCE_LIMIT).all()):  # False for NaN as well
        return
    name, value = next((k, v) for k, v in losses.items()
                       if not bool(v.detach().abs().le(DIVERGENCE_LIMIT).all()))
    where = (
        f"The last good checkpoint is {last_checkpoint}."
        if last_checkpoint
        else "No checkpoint had been written yet."
    )
    raise QPRLError(
        f"Training stopped: loss {name!r} became {float(value.detach()):.6g} at step {step} "
        f"(diverged: beyond {DIVERGENCE_LIMIT:.0e} or not finite). The "
        f"weights were not updated with it. {where} Lower the learning rates, enable gradient "
        "clipping "
        "(optim.grad_clip_norm), or check the dataset for extreme costs."
    )


# ---------------------------------------------------------------------- policies


class GoalPolicy:
    """The goal-policy protocol over a torch policy: numpy ``act(obs, desired_goal) -> actions``
    (env actions: clipped box vectors, or greedy indices of a discrete space).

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
        action_space: ActionSpace | None = None,
    ):
        self._act_states = act_states
        self.obs_dim = int(obs_dim)
        self.action_dim = int(action_dim)
        self.action_space = action_space or ActionSpace(BOX, self.action_dim)
        self.temperature = 0.0
        """Discrete actions: 0 acts greedily; > 0 samples (``ActionSpace.to_env``)."""
        self.rng = np.random.default_rng(0)
        self.goal_dims = np.asarray(list(goal_dims), dtype=np.int64)
        self.goal_template = np.asarray(goal_template, dtype=np.float32).reshape(-1)
        self.device = torch.device(device)
        self.name = name

    def lift_goals(self, desired_goal: np.ndarray) -> np.ndarray:
        """Goal values -> goal states, exactly as the data module lifts training goals."""
        return lift_goals(desired_goal, self.goal_template, self.goal_dims)

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        vectors = self._action_vectors(observation, desired_goal)
        return self.action_space.to_env(vectors, self.temperature, self.rng)

    def action_preferences(self, observation: np.ndarray, desired_goal: np.ndarray
                           ) -> np.ndarray:
        """A discrete actor's distribution over the actions, (N, n) (or (n,) for one
        observation): what a shield ranks the safe actions by when it must replace the
        greedy one."""
        if not self.action_space.discrete:
            raise QPRLError(f"{self.name} acts in a continuous space; action preferences are "
                            "a discrete actor's distribution over its actions.")
        return self._action_vectors(observation, desired_goal).astype(np.float64)

    def _action_vectors(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """The actor's output vectors for checked (N, obs_dim) / (N, goal_dim) inputs."""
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
        out = actions.float().cpu().numpy()
        return out[0] if single else out

    def sample_actions(self, temperature: float, seed: int) -> None:
        """Act on a discrete space by sampling at ``temperature`` (0: greedy), from a
        generator seeded with ``seed``, so an evaluation stays reproducible."""
        if temperature > 0 and not self.action_space.discrete:
            raise QPRLError(f"{self.name} acts in a continuous space; an action temperature "
                            "applies to discrete actions only.")
        if not (np.isfinite(temperature) and temperature >= 0):
            raise QPRLError(f"The action temperature must be a number >= 0, got {temperature}.")
        self.temperature = float(temperature)
        self.rng = np.random.default_rng(seed)


# ---------------------------------------------------------------------- configs


@dataclass(frozen=True)
class OptimConfig:
    """Learning rates and update options of a baseline (AdamW, one parameter group per part)."""

    critic_lr: float = 3e-4
    """Learning rate of the critic (encoder, heads, dynamics; unused by GCBC)."""
    actor_lr: float = 3e-4
    """Learning rate of the actor."""
    multiplier_lr: float = 1e-2
    """Learning rate of Lagrange multipliers and of SAC's temperature (ascent)."""
    weight_decay: float = 0.0
    """Decoupled (AdamW) weight decay on network weights."""
    grad_clip_norm: float = 0.0
    """Clip each network group's gradient norm to this (0: no clipping)."""
    ema_decay: float = 0.0
    """Keep an exponential moving average of the weights (Lightning's ``EMAWeightAveraging``)
    and checkpoint, evaluate and act with it; 0 = off. Training itself is unchanged, so the
    same run gives both: the checkpoint's ``current_model_state`` holds the trained weights."""

    def __post_init__(self) -> None:
        for name in ("critic_lr", "actor_lr", "multiplier_lr"):
            if not getattr(self, name) > 0:
                raise QPRLError(f"Invalid config: optim.{name}={getattr(self, name)} must be > 0.")
        if not 0.0 <= self.ema_decay < 1.0:
            raise QPRLError(f"Invalid config: optim.ema_decay={self.ema_decay} must be in [0, 1) "
                            "(0 turns the weight average off; 0.999 averages ~1,000 steps).")


def config_to_dict(config: Any) -> dict[str, dict[str, Any]]:
    """A nested config as plain dicts (tuples as lists), safe for ``weights_only`` loading."""
    return {
        f.name: {
            k.name: list(v)
            if isinstance(v := getattr(getattr(config, f.name), k.name), tuple)
            else v
            for k in dataclasses.fields(getattr(config, f.name))
        }
        for f in dataclasses.fields(config)
    }


def _section_types(config_type: type) -> dict[str, type]:
    hints = typing.get_type_hints(config_type)
    return {f.name: hints[f.name] for f in dataclasses.fields(config_type)}


def coerce_section(cls: type[_C], value: Any, section: str, learner: str) -> _C:
    """A section given as its dataclass, a dict of its fields, or None (the defaults)."""
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if not isinstance(value, Mapping):
        raise QPRLError(f"{learner} config section {section!r} must be a mapping, got {value!r}.")
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(value) - set(fields))
    if unknown:
        raise QPRLError(
            f"Unknown {learner} config key(s) {[f'{section}.{k}' for k in unknown]}. Valid keys "
            f"of {section!r}: {sorted(fields)}."
        )
    defaults = cls()
    kwargs = {
        k: tuple(v) if isinstance(getattr(defaults, k), tuple) and isinstance(v, list) else v
        for k, v in value.items()
    }
    return cls(**kwargs)


def build_config(config_type: type[_C], sections: Mapping[str, Any], learner: str) -> _C:
    """The top-level config from a mapping of sections, naming unknown sections or keys."""
    types = _section_types(config_type)
    unknown = sorted(set(sections) - set(types))
    if unknown:
        raise QPRLError(
            f"Unknown {learner} config section(s) {unknown}; the sections are {sorted(types)} "
            "(plus seed and spec)."
        )
    return config_type(
        **{
            name: coerce_section(cls, sections.get(name), name, learner)
            for name, cls in types.items()
        }
    )


# ---------------------------------------------------------------------- helpers


@contextlib.contextmanager
def frozen(*modules: nn.Module) -> Iterator[None]:
    """Run a block with the modules' parameters not requiring grad (gradients pass through)."""
    params = [p for m in modules for p in m.parameters() if p.requires_grad]
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in params:
            p.requires_grad_(True)


class FrozenView:
    """Calls of ``module`` with its parameters detached: gradients reach the inputs, never the
    parameters. The same gradients as running it under :func:`frozen`, but without toggling
    ``requires_grad``, so a ``torch.compile`` of the caller stays one graph. Not an
    ``nn.Module`` itself, so the viewed module is not registered (or saved) twice."""

    def __init__(self, module: nn.Module):
        self.module = module

    def __call__(self, *args: Any) -> Any:
        params = {name: p.detach() for name, p in self.module.named_parameters()}
        return torch.func.functional_call(self.module, params, args)


@torch.no_grad()
def soft_update_(target: nn.Module, source: nn.Module, tau: float) -> None:
    """Polyak averaging ``target <- (1 - tau) target + tau source`` over parameters."""
    t_params = list(target.parameters())
    s_params = list(source.parameters())
    torch._foreach_lerp_(t_params, s_params, tau)


def target_copy(module: nn.Module) -> nn.Module:
    """A frozen copy of ``module`` to serve as its target network."""
    target = copy.deepcopy(module)
    target.requires_grad_(False)
    return target


# ---------------------------------------------------------------------- the base module


class GoalLearner(L.LightningModule):
    """LightningModule plumbing for a goal-conditioned offline learner.

    A subclass sets ``learner_name`` (= its module name, which the evaluator's loader looks
    up), ``display_name`` and ``config_type``, builds its networks inside ``self.seeded()``,
    and implements ``compute_losses``, ``param_groups`` and ``act_states``. Its ``__init__``
    lists the config sections as typed arguments (LightningCLI reads them from the signature)
    and passes them on here.
    """

    learner_name: ClassVar[str] = ""
    display_name: ClassVar[str] = ""
    config_type: ClassVar[type]
    progress_keys: ClassVar[Mapping[str, str]] = {}
    """Progress-bar label -> metric key."""
    val_keys: ClassVar[tuple[str, ...]] = ()
    """Metrics logged as ``val/<key>`` on validation batches."""
    _NOISE_SALT: ClassVar[int] = 0x5EED

    def __init__(self, sections: Mapping[str, Any], *, seed: int, spec: dict[str, Any] | None):
        super().__init__()
        self.automatic_optimization = False
        self.config = build_config(self.config_type, sections, self.display_name)
        self.spec = validate_spec(spec)
        self.seed = int(seed)
        self.save_hyperparameters(
            {**config_to_dict(self.config), "seed": self.seed, "spec": self.spec}
        )
        sp = self.spec
        self.register_buffer(
            "goal_template", torch.tensor(sp["goal_template"], dtype=torch.float32)
        )
        self.register_buffer("goal_dims", torch.tensor(sp["goal_dims"], dtype=torch.long))
        # Costs are measured in median step costs of the data: scaled cost = cost / step_cost.
        self.cost_scale = 1.0 / float(sp["step_cost"])
        # Sampling noise (SAC's actions, DDPG's target smoothing) comes from this generator, so
        # a seed fixes every loss; its state travels with checkpoints.
        self.noise_generator = torch.Generator().manual_seed(self.seed + self._NOISE_SALT)
        self._policy: GoalPolicy | None = None
        self._sampling: tuple[float, int] = (0.0, 0)
        self._built_policies: list[GoalPolicy] = []

    # ------------------------------------------------------------------ construction

    @contextlib.contextmanager
    def seeded(self) -> Iterator[None]:
        """Build networks here: their init depends on ``seed`` only, not on global RNG state."""
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            yield

    @classmethod
    def from_datamodule(cls: type[_L], dm: Any, **overrides: Any) -> _L:
        """A model sized for ``dm`` (dims, goal lifting, obs stats); overrides are config
        sections (dataclasses or dicts of fields, e.g. ``actor={"alpha_bc": 0.5}``) or seed."""
        sections = set(_section_types(cls.config_type))
        unknown = sorted(set(overrides) - sections - {"seed"})
        if unknown:
            raise QPRLError(
                f"{cls.display_name}.from_datamodule got unknown argument(s) {unknown}; use "
                f"config sections {sorted(sections)} (as dicts of fields) or seed."
            )
        return cls(spec=data_spec(dm), **overrides)

    @classmethod
    def load(cls: type[_L], path: str | Path, map_location: str | torch.device = "cpu") -> _L:
        """Load a checkpoint written by ``qprl fit`` (``torch.load(weights_only=True)``)."""
        payload = read_checkpoint(path, learner=cls.learner_name)
        return cls.from_payload(payload, path).to(map_location).eval()

    @classmethod
    def from_payload(cls: type[_L], payload: Mapping[str, Any], path: str | Path = "") -> _L:
        """The model of a checkpoint already read by ``read_checkpoint`` (so a caller that
        needs the payload too reads the file once)."""
        model = cls(**payload["hyper_parameters"])
        try:
            model.load_state_dict(payload["state_dict"])
        except RuntimeError as err:  # state_dict keys/shapes differ: another architecture
            first = str(err).strip().splitlines()
            meta = payload.get("qprl") or {}
            raise QPRLError(
                f"Checkpoint {str(path)!r} holds {cls.learner_name!r} weights that do not fit "
                f"this library's {cls.learner_name!r} model "
                f"({first[-1].strip() if first else err}). It was written by a different "
                f"version (it says {meta.get('library_version')!r}) or config; retrain it, or "
                "evaluate it with the version that wrote it."
            ) from None
        model._restore_noise(payload)
        return model.eval()

    def check_compatible(self, source: Any) -> None:
        """QPRLError naming both sides if ``source`` (data module, goal env, spec) differs."""
        check_compatible(
            self.spec, source, model_name=f"{self.display_name} model ({self.learner_name})"
        )

    # ------------------------------------------------------------------ randomness

    def standard_normal(self, *shape: int) -> torch.Tensor:
        """Standard normal noise from the module's own generator, on the module's device."""
        return torch.randn(shape, generator=self.noise_generator).to(self.device)

    def _restore_noise(self, checkpoint: Mapping[str, Any]) -> None:
        state = checkpoint.get("qprl_noise_state")
        if isinstance(state, torch.Tensor):
            self.noise_generator.set_state(state.to(torch.uint8).cpu())

    # ------------------------------------------------------------------ to implement

    def compute_losses(self, batch: GoalBatch) -> tuple[dict[str, torch.Tensor], Metrics]:
        """All of one step's losses (weighted, to be summed) and metrics. No backward here."""
        raise NotImplementedError

    def param_groups(self) -> list[tuple[str, list[nn.Parameter], float]]:
        """(name, parameters, learning rate) per optimiser group; 'lagrange' is not clipped."""
        raise NotImplementedError

    def act_states(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        """Actions for observations and goal *states* (torch in, torch out)."""
        raise NotImplementedError

    def after_update(self) -> None:
        """Called after every optimiser step (target networks, multiplier projections)."""

    # ------------------------------------------------------------------ optimisation

    def configure_callbacks(self) -> list[L.Callback]:
        """The weight average, where ``optim.ema_decay`` asks for one."""
        decay = self.config.optim.ema_decay  # type: ignore[attr-defined]
        if decay <= 0:
            return []
        # Buffers are constants from the data's spec (normalisers, goal indices): nothing to
        # average, and an average of integer index buffers would round them.
        return [EMAWeightAveraging(decay=decay, use_buffers=False)]

    def configure_optimizers(self) -> torch.optim.Optimizer:
        o: OptimConfig = self.config.optim  # type: ignore[attr-defined]
        groups, seen = [], set()
        for name, params, lr in self.param_groups():
            seen.update(id(p) for p in params)
            wd = 0.0 if name == "lagrange" else o.weight_decay
            groups.append({"params": params, "lr": lr, "weight_decay": wd, "name": name})
        missing = [n for n, p in self.named_parameters() if p.requires_grad and id(p) not in seen]
        if missing:
            raise RuntimeError(f"{self.display_name}: parameters in no optimiser group: {missing}")
        # Fused: one kernel updates every parameter, 3-4x faster than foreach on CPU at the
        # shipped QPRL size (scripts/bench_train.py --rounds 0 --optimizer).
        return torch.optim.AdamW(groups, fused=True)

    def apply_update(self, optimizer: Any) -> None:
        """After backward: optional per-group clipping, the step, then ``after_update``."""
        clip = self.config.optim.grad_clip_norm  # type: ignore[attr-defined]
        if clip > 0:
            for group in optimizer.param_groups:
                if group.get("name") != "lagrange":
                    torch.nn.utils.clip_grad_norm_(group["params"], clip)
        optimizer.step()
        self.after_update()

    def training_step(self, batch: GoalBatch, batch_idx: int) -> None:
        opt = self.optimizers()
        terms, metrics = self.compute_losses(batch)
        last = None
        if self._trainer is not None and self.trainer.checkpoint_callback is not None:
            last = getattr(self.trainer.checkpoint_callback, "last_model_path", None) or None
        check_finite(terms, self.global_step, last_checkpoint=last)
        total = sum(terms.values())
        opt.zero_grad(set_to_none=True)
        self.manual_backward(total)
        self.apply_update(opt)
        every = self.trainer.log_every_n_steps if self._trainer is not None else 1
        if self.global_step % max(every, 1) == 0 or self.global_step == 1:
            metrics["loss/total"] = total.detach()
            if batch.hazard_entries is not None:  # what oversampling does to the batches
                metrics["data/hazard_entry_frac"] = batch.hazard_entries.float().mean()
            self.log_dict(metrics, on_step=True, on_epoch=False, batch_size=batch.batch_size)
            if self.progress_keys:
                self.log_dict(
                    {label: metrics[key] for label, key in self.progress_keys.items()},
                    prog_bar=True,
                    logger=False,
                    on_step=True,
                    on_epoch=False,
                    batch_size=batch.batch_size,
                )

    def validation_step(self, batch: GoalBatch, batch_idx: int) -> None:
        # Validation must not shift the training noise stream: same seed, same training run.
        state = self.noise_generator.get_state()
        with torch.no_grad():
            _, metrics = self.compute_losses(batch)
        self.noise_generator.set_state(state)
        self.log_dict(
            {f"val/{k}": metrics[k] for k in self.val_keys if k in metrics},
            on_step=False,
            on_epoch=True,
            batch_size=batch.batch_size,
        )

    def transfer_batch_to_device(
        self, batch: Any, device: torch.device, dataloader_idx: int
    ) -> Any:
        # A GoalBatch moves itself (Lightning's generic walk over its fields costs time).
        if isinstance(batch, GoalBatch):
            return batch if batch.device == device else batch.to(device)
        return super().transfer_batch_to_device(batch, device, dataloader_idx)

    # ------------------------------------------------------------------ Lightning hooks

    def setup(self, stage: str) -> None:
        dm = getattr(self._trainer, "datamodule", None) if self._trainer is not None else None
        if dm is not None:
            self.check_compatible(dm)

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["qprl"] = checkpoint_metadata(self.learner_name)
        checkpoint["qprl_noise_state"] = self.noise_generator.get_state()

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        meta = checkpoint.get("qprl")
        if isinstance(meta, Mapping) and meta.get("learner") not in (None, self.learner_name):
            raise QPRLError(
                f"This checkpoint holds a {meta.get('learner')!r} model, not a "
                f"{self.display_name} one; load it with that learner's class."
            )
        # Resuming on other data: say so before the weights fail to fit with a size error.
        saved = checkpoint.get("hyper_parameters", {}).get("spec")
        if isinstance(saved, Mapping):
            try:
                check_compatible(saved, self.spec, model_name="checkpoint")
            except QPRLError as err:
                raise QPRLError(
                    f"{err} (Resuming a run on data other than its own is not possible.)"
                ) from None
            check_same_data(saved, self.spec)
        self._restore_noise(checkpoint)

    # ------------------------------------------------------------------ acting

    def lift_goals(self, desired_goal: torch.Tensor) -> torch.Tensor:
        """Goal-space values (N, G) -> goal states (N, obs_dim), as the data module lifts them."""
        out = self.goal_template.expand(*desired_goal.shape[:-1], -1).clone()
        out[..., self.goal_dims] = desired_goal.to(out.dtype)
        return out

    def goal_policy(
        self, act_states: Callable[[torch.Tensor, torch.Tensor], torch.Tensor]
    ) -> GoalPolicy:
        """A numpy goal policy over ``act_states``, lifting goals with this model's spec."""
        policy = GoalPolicy(
            act_states,
            obs_dim=self.spec["obs_dim"],
            action_dim=self.spec["action_dim"],
            goal_dims=self.spec["goal_dims"],
            goal_template=self.spec["goal_template"],
            device=self.device,
            name=self.display_name,
            action_space=self.action_space,
        )
        policy.sample_actions(*self._sampling)
        self._built_policies.append(policy)
        return policy

    def sample_actions(self, temperature: float, seed: int = 0) -> None:
        """Discrete actions: act by sampling the actor's distribution at ``temperature``
        (sharpened to p^(1/T); 0, the default, acts greedily). A deterministic greedy policy
        that takes one wrong step into a wall repeats it forever in a deterministic env;
        sampling walks out of it."""
        if temperature > 0 and not self.action_space.discrete:
            raise QPRLError(f"{self.display_name} acts in a continuous space; an action "
                            "temperature applies to discrete actions only.")
        for policy in self._built_policies:
            policy.sample_actions(temperature, seed)
        self._sampling = (float(temperature), int(seed))

    def policy(self) -> GoalPolicy:
        """The goal-policy protocol: numpy ``act(obs, desired_goal) -> actions``."""
        if self._policy is None:
            self._policy = self.goal_policy(self.act_states)
        self._policy.device = self.device
        return self._policy

    @property
    def action_space(self) -> ActionSpace:
        """The space the model acts in (from its data spec)."""
        return ActionSpace.from_spec(self.spec)

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """Env actions for (N, obs_dim) observations and (N, goal_dim) desired goals: in
        [-1, 1] for box actions, the greedy action index for discrete ones."""
        return self.policy().act(observation, desired_goal)

    def action_preferences(self, observation: np.ndarray, desired_goal: np.ndarray
                           ) -> np.ndarray:
        """Discrete actions: the actor's distribution over them (``GoalPolicy``)."""
        return self.policy().action_preferences(observation, desired_goal)
