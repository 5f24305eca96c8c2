"""A Lightning callback that evaluates the policy online every few thousand steps.

It logs ``eval/success``, ``eval/cost_efficiency``, ``eval/hazard_entries``, ``eval/cost``,
``eval/episode_length`` and, for models with a potential, ``eval/lyapunov_break_rate``, so
learning curves show task success against gradient steps next to the losses.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import lightning as L
from lightning.pytorch.callbacks import WeightAveraging

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.context import EvalContext, build_context, resolve_protocol
from qprl_offline.evaluation.evaluator import evaluate
from qprl_offline.evaluation.results import EvalResult
from qprl_offline.evaluation.vector_envs import (
    DEFAULT_NUM_ENVS,
    make_vector_env,
)
from qprl_offline.families.base import Protocol
from qprl_offline.families.registry import build_cost_model

LOGGED = {
    "eval/success": "success_rate",
    "eval/cost_efficiency": "cost_efficiency",
    "eval/hazard_entries": "hazard_entries",
    "eval/cost": "cost",
    "eval/episode_length": "episode_length",
    "eval/lyapunov_break_rate": "lyapunov_break_rate",
}
"""Logged key -> metric of the evaluation's headline summary."""


@contextlib.contextmanager
def averaged_weights(trainer: L.Trainer, pl_module: L.LightningModule) -> Iterator[None]:
    """Inside the block the module holds the average of a ``WeightAveraging`` callback (an
    EMA: ``optim.ema_decay``), the weights its checkpoints hold; the trained ones after it.
    Without such a callback nothing changes."""
    averaging = next((c for c in trainer.callbacks if isinstance(c, WeightAveraging)), None)
    if averaging is None:
        yield
        return
    # The callback's own validation hooks swap the average in and back out.
    averaging.on_validation_epoch_start(trainer, pl_module)
    try:
        yield
    finally:
        averaging.on_validation_epoch_end(trainer, pl_module)


class PeriodicEvalCallback(L.Callback):
    """Run a cheap online evaluation every ``every_n_steps`` gradient steps (rank 0 only).

    Args:
        every_n_steps: evaluation period in optimizer steps (``trainer.global_step``).
        protocol: a Protocol, a protocol file/name, or None for the dataset env's default.
        episodes: episodes per fixed task (small: this runs inside training).
        random_goals: random-goals episodes per evaluation (0 = off).
        cost_model: cost model (or config); None takes the model's data spec's (the dataset's).
        num_envs: envs stepped together; the vector env is built once and reused.
        vector_mode: 'sync' (in this process, the default: the envs stay open for the whole
            run, and worker processes would hold memory while training), 'async' (one
            process per env) or 'auto' (see ``vector_envs.DEFAULT_VECTOR_MODE``).
        workers: processes forked for each evaluation, each running a share of the
            episodes on a copy of the envs (``evaluator.episodes_in_workers``): for cores
            the training leaves idle; 1 (the default) evaluates in this process.
        at_end: also evaluate when training ends.
    """

    def __init__(
        self,
        every_n_steps: int = 2_000,
        protocol: Protocol | str | Path | None = None,
        episodes: int = 2,
        random_goals: int = 0,
        cost_model: CostModel | Mapping[str, Any] | None = None,
        num_envs: int = DEFAULT_NUM_ENVS,
        vector_mode: str = "sync",
        workers: int | str = 1,
        at_end: bool = True,
    ) -> None:
        super().__init__()
        if every_n_steps < 1 or episodes < 1 or num_envs < 1:
            raise QPRLError(
                "PeriodicEvalCallback needs every_n_steps, episodes and num_envs >= 1; got "
                f"{every_n_steps}, {episodes}, {num_envs}."
            )
        self.every_n_steps = int(every_n_steps)
        self._protocol_arg = protocol
        self.episodes = int(episodes)
        self.random_goals = int(random_goals)
        self._cost_arg = cost_model
        self.num_envs = int(num_envs)
        self.vector_mode = vector_mode
        self.workers = workers
        self.at_end = bool(at_end)
        self.context: EvalContext | None = None
        self.history: list[tuple[int, dict[str, float]]] = []
        self.last_result: EvalResult | None = None
        self._vec: Any = None
        self._last_step = -1

    # ----- setup from the data module ----------------------------------------------------

    def setup(self, trainer: L.Trainer, pl_module: L.LightningModule, stage: str) -> None:
        if stage != "fit":
            return
        spec = getattr(pl_module, "spec", None) or {}
        dm = getattr(trainer, "datamodule", None)
        cost = self._cost_arg
        if cost is None:
            cost = spec.get("cost_model") or getattr(dm, "cost_model_config", None)
        if cost is None:
            raise QPRLError(
                "PeriodicEvalCallback found no cost model: the dataset carries none (a raw "
                "dataset?). Train on a relabelled dataset or pass cost_model=... ."
            )
        self._cost_model = build_cost_model(cost)
        self._env_id = str(spec.get("env_id") or getattr(dm, "env_id", None) or "")
        self._env_kwargs = dict(spec.get("env_kwargs") or getattr(dm, "env_kwargs", None) or {})
        proto = resolve_protocol(self._protocol_arg, self._env_id, self._env_kwargs)
        self._protocol = proto.with_overrides(episodes_per_task=self.episodes,
                                              random_goals=self.random_goals)

    @property
    def protocol(self) -> Protocol | None:
        """The protocol the periodic evaluations run (after ``setup``)."""
        return getattr(self, "_protocol", None)

    def _ensure_env(self) -> EvalContext:
        if self.context is None:
            assert self.protocol is not None
            self.context = build_context(self.protocol, self._cost_model,
                                         self._env_id or None, self._env_kwargs)
        if self._vec is None:
            self._vec = make_vector_env(self.context.env_id, self.context.eval_env_kwargs(),
                                        num_envs=self.num_envs, mode=self.vector_mode)
        return self.context

    # ----- running ---------------------------------------------------------------------------

    def run(self, trainer: L.Trainer, pl_module: L.LightningModule) -> dict[str, float]:
        """Evaluate now and log; returns the logged numbers."""
        context = self._ensure_env()
        was_training = pl_module.training
        pl_module.eval()
        try:
            with averaged_weights(trainer, pl_module):  # what the checkpoints hold
                result = evaluate(pl_module, context, vector_env=self._vec, diagnostics=False,
                                  record_trajectories=False, workers=self.workers)
        finally:
            pl_module.train(was_training)
        self.last_result = result
        head = result.headline()
        logged = {key: float(head[m]) for key, m in LOGGED.items()
                  if m in head and head[m] is not None and math.isfinite(float(head[m]))}
        step = int(trainer.global_step)
        self.history.append((step, logged))
        if trainer.loggers:
            for logger in trainer.loggers:
                logger.log_metrics(logged, step=step)
        return logged

    def on_train_batch_end(self, trainer: L.Trainer, pl_module: L.LightningModule,
                           outputs: Any, batch: Any, batch_idx: int) -> None:
        step = int(trainer.global_step)
        if (
            trainer.is_global_zero
            and step > 0
            and step % self.every_n_steps == 0
            and step != self._last_step
            and not trainer.sanity_checking
        ):
            self._last_step = step
            self.run(trainer, pl_module)

    def on_train_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if self.at_end and trainer.is_global_zero and int(trainer.global_step) != self._last_step:
            self._last_step = int(trainer.global_step)
            self.run(trainer, pl_module)

    def teardown(self, trainer: L.Trainer, pl_module: L.LightningModule, stage: str) -> None:
        if self._vec is not None:
            self._vec.close()
            self._vec = None
        if self.context is not None:
            self.context.close()
            self.context = None

    def state_dict(self) -> dict[str, Any]:
        return {"history": [[s, dict(m)] for s, m in self.history]}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.history = [(int(s), dict(m)) for s, m in state_dict.get("history", [])]
