"""Cost relabelling: a new Minari dataset whose rewards are -cost under a cost model.

The source dataset is only read. Every episode's ``observation`` entries go
through ``CostModel.step_info(obs[:-1], actions, obs[1:])``; the result keeps the
source's observations, actions and flags, sets ``rewards = -cost`` and adds the
step infos ``cost``, ``hazard``, ``hazard_entry`` and ``elevation``. Infos have
T + 1 rows as Minari records them, so row 0 (the reset) gets cost 0, no hazard
entry, and the hazard flag and elevation of the first state.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.envs.registration import EnvSpec
from tqdm.auto import tqdm

from qprl_offline.costs import CostModel
from qprl_offline.data.storage import (
    ensure_writable,
    iter_episodes,
    load_dataset,
    read_qprl_metadata,
    write_dataset,
)
from qprl_offline.episodes import EpisodeArrays
from qprl_offline.errors import QPRLError
from qprl_offline.families.registry import (
    family_for_cost_type,
    family_for_env,
    resolve_cost_model,
)

COST_INFO_KEYS = ("cost", "hazard", "hazard_entry", "elevation")
"""Step-info keys a relabelled dataset carries (besides the source's own)."""


def relabel_episode(model: CostModel, episode: EpisodeArrays) -> EpisodeArrays:
    """One episode with rewards = -cost and the cost infos added (observations unchanged)."""
    obs = np.asarray(episode.observations["observation"])  # type: ignore[index]
    info = model.step_info(obs[:-1], episode.actions, obs[1:])
    first = obs[:1]
    infos = dict(episode.infos)
    for key in COST_INFO_KEYS:
        infos.pop(key, None)
    infos["cost"] = np.concatenate([np.zeros(1, np.float32), info["cost"].astype(np.float32)])
    infos["hazard"] = np.concatenate([model.hazard(first), info["hazard"]]).astype(bool)
    infos["hazard_entry"] = np.concatenate([[False], info["hazard_entry"]]).astype(bool)
    infos["elevation"] = np.concatenate(
        [model.elevation_at(model.positions(first)), info["elevation"]]
    ).astype(np.float32)
    return EpisodeArrays(
        observations=episode.observations,
        actions=episode.actions,
        rewards=-info["cost"].astype(np.float64),
        terminations=episode.terminations,
        truncations=episode.truncations,
        infos=infos,
        seed=None,
    )


def relabel_dataset(
    src_id: str,
    cost: str | Path | Mapping[str, Any] | CostModel,
    out_id: str,
    force: bool = False,
    progress: bool = False,
) -> Path:
    """Write ``out_id`` = ``src_id`` relabelled with a cost model; returns its folder.

    The source must have goal-dict observations with finite values; it is never modified.
    The output records ``qprl.cost_model`` (``model.describe()``), ``qprl.source_dataset``
    and ``qprl.kind = "relabelled"``, and keeps the source's env and eval env specs.
    """
    if src_id == out_id:
        raise QPRLError(
            f"Relabelling {src_id!r} onto itself would destroy the source; pick another --out."
        )
    ensure_writable(out_id, force)
    model = resolve_cost_model(cost)
    source = load_dataset(src_id, require_goals=True)
    src_meta = read_qprl_metadata(source)
    family = family_for_cost_type(model.describe().get("type"))
    env_id = source.env_spec.id if source.env_spec is not None else src_meta.get("env_id")
    data_family = family_for_env(env_id)
    if data_family is not None and data_family.name != family.name:
        raise QPRLError(
            f"Cost model {model.describe().get('name') or model.describe().get('type')!r} is a "
            f"{family.name} cost model (type {model.describe().get('type')!r}), but "
            f"{src_id!r} holds {data_family.name} data ({env_id}). Relabel it with a "
            f"{data_family.name} cost config (datasets/costs/)."
        )
    family.check_relabel(model, src_meta, src_id)
    episodes = []
    with tqdm(total=source.total_episodes, unit="episode", desc=f"relabel {out_id}",
              disable=not progress) as bar:  # closed (newline) even when a check fails
        for ep in iter_episodes(source):
            _check_finite_episode(src_id, ep)
            episodes.append(relabel_episode(model, ep))
            bar.update(1)
    raw = source.storage.metadata
    meta = {k: v for k, v in src_meta.items() if k not in ("library_version", "versions")}
    meta.update(
        kind="relabelled",
        source_dataset=src_id,
        source_kind=src_meta.get("kind"),
        cost_model=model.describe(),
    )
    name = model.describe().get("name") or type(model).__name__
    description = (
        f"{raw.get('description', src_id)} Relabelled from {src_id} with cost model {name!r}: "
        "rewards = -cost; step infos carry cost, hazard, hazard_entry and elevation."
    )
    eval_spec = raw.get("eval_env_spec")
    return write_dataset(
        out_id,
        episodes,
        observation_space=source.observation_space,
        action_space=source.action_space,
        env_spec=source.spec.env_spec,
        eval_env_spec=EnvSpec.from_json(eval_spec) if isinstance(eval_spec, str) else None,
        description=description,
        algorithm_name=raw.get("algorithm_name"),
        qprl_metadata=meta,
        force=force,
        progress=progress,
    )


def _check_finite_episode(dataset_id: str, ep: EpisodeArrays) -> None:
    for name, arr in (("observations['observation']", ep.observations["observation"]),
                      ("actions", ep.actions)):
        bad = ~np.isfinite(np.asarray(arr, dtype=np.float64)).all(axis=-1)
        if bad.any():
            raise QPRLError(
                f"Dataset {dataset_id!r}: episode {ep.id} has NaN or inf in {name} at step "
                f"{int(np.argmax(bad))}; costs would be undefined. Rebuild the dataset or drop "
                "that episode before relabelling."
            )
