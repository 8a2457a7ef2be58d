"""What ``neckid demo`` runs: one typed schema, every field a CLI flag of ``neckid demo``."""

from __future__ import annotations

from typing import Annotated, Optional

from pydantic import Field

from neckid.configio import Bool, PosInt, Str, schema

__all__ = ["DemoConfig"]


@schema
class DemoConfig:
    """The demo pipeline's settings (see :mod:`neckid.pipeline.demo`).

    Attributes:
        out: the output folder.
        neck: the neck preset (``configs/necks/NAME.yaml``).
        seed: the seed of the virtual neck, the split and the evaluation poses.
        quick: a 4 x 12 collection grid and at most 12 evaluation poses (tests).
        train_config: a preset name in ``configs/train``.
        epochs: overrides the train config's epochs (None: keep them).
        eval_poses: random evaluation poses.
    """

    out: Annotated[Str, Field(min_length=1)] = "runs/demo"
    neck: Annotated[Str, Field(min_length=1)] = "thesis-soft"
    seed: Annotated[int, Field(strict=True, ge=0)] = 0
    quick: Bool = False
    train_config: Annotated[Str, Field(min_length=1)] = "neckid-best"
    epochs: Optional[PosInt] = None
    eval_poses: PosInt = 60
