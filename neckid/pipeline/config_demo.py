"""What ``neckid demo`` runs: one typed schema, every field a CLI flag of ``neckid demo``."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from neckid.configio import Bool, NonNegFloat, PosInt, Str, schema

__all__ = ["QUICK_MODELS", "STUDY_MODELS", "DemoConfig"]

#: The models of the thesis's study (Tables 5.1, 5.2 and 5.4) and neckid's recommended
#: one, by their ``configs/train`` names, in the order of the report.
STUDY_MODELS = ("thesis-simple-mlp", "thesis-table-5-2-constant-tanh", "thesis-table-5-2-constant-elu",
                "thesis-table-5-4", "neckid-best")
#: ``--quick``: the recommended model alone (on the quick grid's 24 poses it still learns a
#: map the outer loop can correct; the thesis's scikit-learn networks underfit there).
QUICK_MODELS = ("neckid-best",)


@schema
class DemoConfig:
    """The demo pipeline's settings (see :mod:`neckid.pipeline.demo`).

    ``None`` takes the study's value, or the quick one with ``quick``.

    Attributes:
        out: the output folder.
        neck: the neck preset (``configs/necks/NAME.yaml``).
        seed: the seed of the virtual neck, the split, the training and the evaluation poses.
        quick: the smallest budgets that still run every step (tests): a 3 x 8
            collection grid, one evaluation pose at 0 and 1 kg, the models of
            :data:`QUICK_MODELS`.
        train_configs: preset names in ``configs/train`` (default :data:`STUDY_MODELS`).
        epochs: overrides every train config's epochs (None: keep them).
        eval_poses: random evaluation poses (default 4; 1 with ``quick``).
        payloads_kg: the evaluation payloads (default 0, 0.5, 1 kg; 0, 1 with ``quick``).
        collect_orientation_step_deg: the collection grid's orientation step:
            10 deg, the thesis's grid (Section 5.3.1: 36 orientations at each of 7
            inclinations). A coarser grid halves the data the thesis's scikit-learn
            networks see per epoch, and they underfit: on 20 deg steps the simple MLP
            of Table 5.1 reaches a validation RMSE of 44 deg (12 deg on the thesis's
            grid), and two of the demo's four targets lie out of its reach: commanded
            anywhere in the workspace, the neck gets no closer than 9 and 14 deg.
        loop_config: the outer loop's gains and settle criterion: a name in
            ``configs/control`` or a YAML path.
        bus_config: the simulated drives' bus (SYNC period ...): a name in
            ``configs/demo`` or a YAML path.
        workers: processes that evaluate (model, payload, loop) runs side by side;
            the numbers do not depend on it.
        force: write into a non-empty folder neckid did not write, adding only its
            own files (:mod:`neckid.outputs`).
    """

    out: Annotated[Str, Field(min_length=1)] = "runs/demo"
    neck: Annotated[Str, Field(min_length=1)] = "thesis-soft"
    seed: Annotated[int, Field(strict=True, ge=0, lt=2**32)] = 0
    quick: Bool = False
    train_configs: Annotated[tuple[Annotated[Str, Field(min_length=1)], ...], Field(min_length=1)] | None = None
    epochs: PosInt | None = None
    eval_poses: PosInt | None = None
    payloads_kg: Annotated[tuple[NonNegFloat, ...], Field(min_length=1)] | None = None
    collect_orientation_step_deg: Annotated[int, Field(strict=True, ge=5, le=120)] = 10
    loop_config: Annotated[Str, Field(min_length=1)] = "outer-loop-twin"
    bus_config: Annotated[Str, Field(min_length=1)] = "virtual-bus"
    workers: Annotated[int, Field(strict=True, ge=1, le=64)] = 2
    force: Bool = False

    @property
    def models(self) -> tuple[str, ...]:
        """The train configs this run trains and evaluates."""
        if self.train_configs is not None:
            return tuple(self.train_configs)
        return QUICK_MODELS if self.quick else STUDY_MODELS

    @property
    def eval_poses_used(self) -> int:
        return self.eval_poses if self.eval_poses is not None else (1 if self.quick else 4)

    @property
    def payloads_used(self) -> tuple[float, ...]:
        if self.payloads_kg is not None:
            return tuple(float(p) for p in self.payloads_kg)
        return (0.0, 1.0) if self.quick else (0.0, 0.5, 1.0)
