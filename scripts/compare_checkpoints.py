"""Do two checkpoints hold the same trained weights? For a run with a weight average
(``optim.ema_decay``), its trained weights are the checkpoint's ``current_model_state``, so
this checks that the average left training unchanged.

    python scripts/compare_checkpoints.py RUN_A.ckpt RUN_B.ckpt [RUN_A2.ckpt RUN_B2.ckpt ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch


def trained_weights(payload: dict) -> dict[str, torch.Tensor]:
    """The weights the optimiser left: ``current_model_state`` beside an average, else the
    checkpoint's own ``state_dict``."""
    return payload.get("current_model_state") or payload["state_dict"]


def compare(a: Path, b: Path) -> str:
    pa, pb = (torch.load(p, map_location="cpu", weights_only=True) for p in (a, b))
    wa, wb = trained_weights(pa), trained_weights(pb)
    if set(wa) != set(wb):
        return f"{a} / {b}: different parameters ({sorted(set(wa) ^ set(wb))[:5]} ...)"
    same = all(torch.equal(wa[k], wb[k]) for k in wb)
    return (f"{a.parent.parent.name} / {b.parent.parent.name} (steps {pa['global_step']} / "
            f"{pb['global_step']}): trained weights {'identical' if same else 'DIFFERENT'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoints", type=Path, nargs="+", help="pairs: A B [A2 B2 ...]")
    args = ap.parse_args()
    if len(args.checkpoints) % 2:
        ap.error("give the checkpoints in pairs")
    pairs = zip(args.checkpoints[::2], args.checkpoints[1::2], strict=True)
    for a, b in pairs:
        print(compare(a, b))


if __name__ == "__main__":
    main()
