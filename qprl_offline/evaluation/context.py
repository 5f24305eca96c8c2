"""One evaluation context, built once: what an evaluation needs besides the policy.

``qprl eval``, the periodic-evaluation callback and the benchmark all evaluate a model
under a protocol, a cost model and its dataset's env. :class:`EvalContext` gathers them
with the family and its scenario (whose oracle or reference rollouts are computed once and
then shared by the episodes, the diagnostics and the report's figures), and
:func:`context_for_checkpoint` derives it from a checkpoint alone: the checkpoint's data
spec records the cost model and the env, so the training dataset is not needed.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import Family, Protocol, Scenario
from qprl_offline.families.envs import make_env
from qprl_offline.families.protocols import default_protocol, load_protocol
from qprl_offline.families.registry import (
    build_cost_model,
    family_for_cost_type,
    family_for_env,
    get_family,
)
from qprl_offline.models.actions import ActionSpace


@dataclass
class EvalContext:
    """A protocol, a cost model, the env it runs in, and the family's scenario for them."""

    protocol: Protocol
    cost_model: CostModel
    env_id: str
    env_kwargs: dict[str, Any]
    family: Family
    scenario: Scenario

    def eval_env_kwargs(self) -> dict[str, Any]:
        """The dataset's env kwargs with the protocol's evaluation settings forced."""
        return self.family.eval_env_kwargs(self.env_kwargs, self.protocol)

    def action_space(self) -> ActionSpace:
        """The evaluation env's action space (its kwargs can choose it, e.g. continuous)."""
        env = self.family.wrap_env(make_env(self.env_id, self.eval_env_kwargs()))
        try:
            return ActionSpace.from_gym(env.action_space, f"env {self.env_id!r}")
        finally:
            env.close()

    def with_counts(self, episodes_per_task: int | None = None,
                    random_goals: int | None = None) -> EvalContext:
        """The same context with other episode counts; the scenario (oracle) is kept, since
        it does not depend on how many episodes run."""
        changes = {k: v for k, v in (("episodes_per_task", episodes_per_task),
                                     ("random_goals", random_goals))
                   if v is not None and getattr(self.protocol, k) != v}
        if not changes:
            return self
        return dataclasses.replace(self, protocol=self.protocol.with_overrides(**changes))

    def close(self) -> None:
        self.scenario.close()


def build_context(protocol: Protocol, cost_model: CostModel | Mapping[str, Any],
                  env_id: str | None = None, env_kwargs: Mapping[str, Any] | None = None
                  ) -> EvalContext:
    """The context of ``protocol`` under ``cost_model`` in the env ``env_id`` (default: the
    protocol's) with the dataset's ``env_kwargs``; refuses a cost model of another family."""
    cost_model = build_cost_model(cost_model)
    family = get_family(protocol.family)
    owner = family_for_cost_type(cost_model.describe().get("type"))
    if owner is not family:
        raise QPRLError(
            f"Protocol {protocol.name!r} is a {family.name} protocol but the cost model "
            f"{cost_model!r} is a {owner.name} one. Evaluate with the cost model of the "
            f"{family.name} dataset, or pick a {owner.name} protocol."
        )
    env_id = env_id or protocol.env_id
    env_kwargs = dict(env_kwargs or {})
    scenario = family.scenario(protocol, cost_model, env_id, env_kwargs)
    return EvalContext(protocol, cost_model, env_id, env_kwargs, family, scenario)


def resolve_protocol(protocol: Protocol | str | Path | None, env_id: str,
                     env_kwargs: Mapping[str, Any] | None, *,
                     family: Family | None = None) -> Protocol:
    """A protocol object, file or shipped name; None gives the env family's default."""
    if isinstance(protocol, Protocol):
        return protocol
    if protocol is not None:
        return load_protocol(protocol)
    return default_protocol(env_id, env_kwargs, family=family)


# --------------------------------------------------------------------------------------------
# Checkpoints
# --------------------------------------------------------------------------------------------


@dataclass
class LoadedCheckpoint:
    """A learned model with the env and cost model of the data it was trained on."""

    path: str
    model: Any
    learner: str
    dataset_id: str | None
    env_id: str
    env_kwargs: dict[str, Any]
    cost_model: CostModel


def learner_class(name: str) -> Any:
    """The learner class a checkpoint names (``qprl_offline.learners.<name>``)."""
    try:
        module = importlib.import_module(f"qprl_offline.learners.{name}")
    except ImportError as err:
        raise QPRLError(
            f"The checkpoint holds a {name!r} model, but this library has no learner of that "
            "name (qprl_offline.learners). Is it from a newer version?"
        ) from err
    cls = getattr(module, "LEARNER", None)
    if cls is None:
        raise QPRLError(f"qprl_offline.learners.{name} defines no LEARNER to load.")
    return cls


def load_checkpoint(path: str | Path, cost_config: Mapping[str, Any] | None = None
                    ) -> LoadedCheckpoint:
    """Load a model and take its env and cost model from its data spec.

    Checkpoints written before the spec carried the cost model take it from their training
    dataset's metadata instead. ``cost_config`` is only accepted for data that carries no
    cost model (raw or foreign data); one that disagrees with the data's own is refused, so
    train and eval agree.
    """
    from qprl_offline.learners.base import read_checkpoint

    payload = read_checkpoint(path)
    learner = str(payload["qprl"].get("learner"))
    model = learner_class(learner).from_payload(payload, path)
    spec = dict(model.spec)
    dataset_id = spec.get("dataset_id")
    trained_cost = spec.get("cost_model")
    metadata: dict[str, Any] = {}
    if trained_cost is None and dataset_id:
        metadata = _dataset_metadata(path, dataset_id)
        trained_cost = metadata.get("cost_model")
    if trained_cost is not None:
        cost_model = build_cost_model(trained_cost)
        if cost_config is not None and build_cost_model(cost_config) != cost_model:
            raise QPRLError(
                f"--cost differs from the cost model dataset {dataset_id!r} was relabelled with "
                f"({cost_model!r}); evaluation always uses the dataset's own. Drop --cost."
            )
    elif cost_config is not None:
        cost_model = build_cost_model(cost_config)
    else:
        raise QPRLError(
            f"Checkpoint {str(path)!r} was trained on {dataset_id or 'data'!r}, which carries no "
            "cost model (a raw or foreign dataset). Pass --cost COST.yaml (e.g. "
            "datasets/costs/umaze-asym.yaml) to say which cost to evaluate under."
        )
    env_id = spec.get("env_id") or metadata.get("env_id")
    if not env_id:
        raise QPRLError(
            f"Checkpoint {str(path)!r} does not say which env its data came from (no env_id in "
            "its spec or its dataset's metadata); it cannot be evaluated online."
        )
    env_kwargs = dict(spec.get("env_kwargs") or metadata.get("env_kwargs") or {})
    return LoadedCheckpoint(path=str(path), model=model.eval(), learner=learner,
                            dataset_id=dataset_id, env_id=str(env_id), env_kwargs=env_kwargs,
                            cost_model=cost_model)


def _dataset_metadata(path: str | Path, dataset_id: str) -> dict[str, Any]:
    from qprl_offline.data.storage import load_dataset, read_qprl_metadata

    try:
        return read_qprl_metadata(load_dataset(dataset_id))
    except QPRLError as err:
        raise QPRLError(
            f"Checkpoint {str(path)!r} predates checkpoints that carry their cost model, and "
            f"the dataset it was trained on ({dataset_id!r}), which the evaluator needs for "
            f"its cost model and env, cannot be read: {err}"
        ) from None


def context_for_checkpoint(loaded: LoadedCheckpoint,
                           protocol: Protocol | str | Path | None = None) -> EvalContext:
    """The evaluation context of a loaded checkpoint (``protocol`` None: the default one)."""
    family = family_for_env(loaded.env_id) or family_for_cost_type(
        loaded.cost_model.describe().get("type"))
    proto = resolve_protocol(protocol, loaded.env_id, loaded.env_kwargs, family=family)
    return build_context(proto, loaded.cost_model, loaded.env_id, loaded.env_kwargs)


def context_for_cost(cost_model: CostModel,
                     protocol: Protocol | str | Path | None = None) -> EvalContext:
    """The context of a scripted policy (expert, random) under a cost model: no dataset,
    so the env comes from the protocol and the cost model's family."""
    family = family_for_cost_type(cost_model.describe().get("type"))
    env_kwargs = family.env_kwargs_of_cost(cost_model)
    proto = resolve_protocol(protocol, "", env_kwargs, family=family)
    return build_context(proto, cost_model, proto.env_id, env_kwargs)
