"""``qprl fit --config trainers/qprl-pointmaze-umaze.yaml``: train a learner with LightningCLI.

The model section names its learner by ``class_path`` (LightningCLI's subclass mode), so one
command trains QPRL and every baseline: ``model: {class_path: qprl_offline.learners.qprl.QPRL,
init_args: {...}}``. Everything Lightning's CLI offers works: several ``--config`` files, dotted
overrides such as ``--model.init_args.critic.epsilon=0.1`` or ``--trainer.max_steps=5000``,
``--print_config``, and ``--ckpt_path last`` to resume a run from its last checkpoint. A learner
needs the data's dimensions and statistics; they are linked from the instantiated data module
(``learners.base.data_spec``) into its ``spec`` argument, so a config never repeats them and they
cannot disagree.
"""

from __future__ import annotations

import re
import sys
import warnings
from collections.abc import Mapping
from typing import Any

import lightning as L
from lightning.pytorch.cli import LightningCLI

from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.errors import QPRLError
from qprl_offline.learners import checkpoints, progress
from qprl_offline.learners.base import data_spec, read_checkpoint

# Lightning warnings that are about how we call it, not about the run: the CLI is given its
# args explicitly (qprl dispatches to it); checkpoints after manual optimisation hold the state
# after the step, which is what a resumed run needs; the data module streams whole batches and
# may have no validation split.
_QUIET = (
    "LightningCLI's args parameter is intended",
    "Using ModelCheckpoint with manual optimization",
    "Total length of `list` across ranks is zero",
    "Your `IterableDataset` has `__len__` defined",
    "You have overridden `transfer_batch_to_device` in `LightningModule`",
)

_LIGHTNING_CKPT_NAMES = ("last", "best", "hpc", "registry")
"""--ckpt_path values Lightning resolves itself (the run's own checkpoints)."""

TRAINER_DEFAULTS: dict[str, Any] = {
    "accelerator": "cpu",
    "devices": 1,
    "default_root_dir": "runs",
}


class FitCLI(LightningCLI):
    """LightningCLI with the data -> model link and the project's error style."""

    parsed = False
    """Set once the configuration was accepted (a later exit is not a config problem)."""

    def before_instantiate_classes(self) -> None:
        FitCLI.parsed = True
        trainer = self.config.get(self.subcommand, self.config).get("trainer") or {}
        steps = trainer.get("max_steps")
        if steps is not None and steps <= 0 and not trainer.get("max_epochs"):
            raise QPRLError(
                f"trainer.max_steps is {steps}: the data stream is endless, so a run needs a "
                "positive step budget (e.g. --trainer.max_steps 5000)."
            )

    def before_fit(self) -> None:
        checkpoints.install(self.trainer)
        callbacks = self.config.get(self.subcommand, self.config).get("trainer", {}).get(
            "callbacks") or []
        if not any("ProgressBar" in str(_class_path(cb)) for cb in callbacks):
            progress.install(self.trainer)  # Lightning's default bar, redrawn less often
        ckpt = self.config.get(self.subcommand, self.config).get("ckpt_path")
        if isinstance(ckpt, str) and ckpt not in _LIGHTNING_CKPT_NAMES:
            try:
                read_checkpoint(ckpt)  # missing, truncated or foreign: one clear paragraph
            except QPRLError as err:
                raise QPRLError(f"--ckpt_path: {err} To resume a run from its newest "
                                "checkpoint use --ckpt_path last; drop the flag to start "
                                "afresh.") from None

    def _parse_ckpt_path(self) -> None:
        # Lightning would re-parse the checkpoint's hyperparameters as the model's config. Ours
        # are stored as plain dicts (so checkpoints load with weights_only=True) and the config
        # given here already defines the model; the checkpoint supplies weights and training
        # state, and the learner checks on load that it fits the data.
        return

    def add_arguments_to_parser(self, parser: Any) -> None:
        parser.link_arguments(
            "data", "model.init_args.spec", compute_fn=data_spec, apply_on="instantiate"
        )
        # One seed for the run: the learner seeds its own weight init and the data module its
        # own batch stream, so seed_everything alone would leave both at their default, and
        # two different values would clash when Lightning merges their hyperparameters.
        for target in ("data.seed", "model.init_args.seed"):
            parser.link_arguments("seed_everything", target, compute_fn=run_seed,
                                  apply_on="parse")


def _class_path(callback: Any) -> str:
    """A configured callback's class path (a config mapping, a Namespace or an instance)."""
    if isinstance(callback, Mapping):
        return str(callback.get("class_path", ""))
    path = getattr(callback, "class_path", None)
    return str(path) if path is not None else type(callback).__name__


def run_seed(seed_everything: Any) -> int:
    """The integer seed of a run (``seed_everything: true`` or null mean 0 here)."""
    if isinstance(seed_everything, bool) or not isinstance(seed_everything, int):
        return 0
    return int(seed_everything)


def _run(args: list[str]) -> None:
    FitCLI(
        L.LightningModule,
        GoalDataModule,
        args=["fit", *args],
        subclass_mode_model=True,
        subclass_mode_data=False,
        seed_everything_default=0,
        trainer_defaults=TRAINER_DEFAULTS,
        save_config_kwargs={"overwrite": True},
        parser_kwargs={"fit": {"prog": "qprl fit"}},
        auto_configure_optimizers=False,
    )


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    FitCLI.parsed = False
    try:
        with warnings.catch_warnings():
            for message in _QUIET:
                warnings.filterwarnings("ignore", message=re.escape(message))
            _run(args)
    except SystemExit as exit_:
        # jsonargparse already printed usage and the reason (an unknown key, a bad value);
        # say in one line what to do about it.
        code = exit_.code if isinstance(exit_.code, int) else 1
        if code not in (0, None) and not FitCLI.parsed:
            print(
                "qprl fit: the configuration was rejected (see above). Check the key names "
                "against `qprl fit --print_config`, which lists every valid key and its default.",
                file=sys.stderr,
            )
        return int(code or 0)
    return 0
