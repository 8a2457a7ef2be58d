"""Training: a dataset and a :class:`TrainConfig` to a trained model and its history.

Thesis Section 5.3.2/5.4: inputs are the measured pose (deg), outputs the
measured motor angles (rad), 70 % training and 30 % validation. The validation
set is the dataset's own grouped split (whole poses, never straddling), used for
early stopping and for the reported metrics.

The loop works on whole tensors (no DataLoader, no per-sample Python): a
shuffled index per epoch and slices of it, or one full-batch step per epoch.
The loss is the MSE on the standardised outputs plus sklearn's L2 term
(``weight_decay`` = sklearn's ``alpha``, see :class:`TrainerConfig`); one step is
:func:`train_step`, the schedules are ``torch.optim.lr_scheduler``'s
(:func:`make_scheduler`).

Interrupted work: checkpoints every ``trainer.checkpoint_every`` epochs; Ctrl-C
finishes the running epoch, writes a checkpoint and re-raises
``KeyboardInterrupt``; ``resume=True`` continues bitwise as the uninterrupted run
would, and refuses a missing checkpoint or one of another config or dataset.
Deviations from sklearn's MLPRegressor: the ``adaptive`` schedule applies to
Adam as well as SGD (sklearn ignores ``learning_rate`` for Adam), and training
runs for ``epochs`` unless early stopping on the grouped validation set stops it
(sklearn also stops when the *training* loss stalls for 10 epochs).
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import torch
import torch.nn.functional as F
from tqdm.auto import tqdm

from neckid.errors import ConfigError, InputError, NeckidError
from neckid.models.checkpoint import checkpoint_exists, load_checkpoint, save_checkpoint
from neckid.models.config_train import TrainConfig, TrainerConfig
from neckid.models.features import encode_inputs, encode_outputs, fit_scaling, output_names
from neckid.models.model_mlp import NeckMLP, build_model
from neckid.units import RAD2DEG

__all__ = [
    "TrainResult",
    "TrainingDiverged",
    "resolve_device",
    "dataset_arrays",
    "evaluate",
    "check_resumable",
    "train_epoch",
    "fit_tensors",
    "make_scheduler",
    "resume_meta",
    "plan_stacks",
    "stack_cost",
    "stack_key",
    "train",
    "train_stacked",
    "train_step",
]


class TrainingDiverged(NeckidError):
    """The training loss became NaN or infinite (names the epoch)."""


@dataclass
class TrainResult:
    """What :func:`train` returns.

    Attributes:
        model: the trained :class:`NeckMLP` (on the CPU, eval mode).
        config: the resolved config of the run.
        history: one dict per epoch: ``epoch`` (1-based), ``train_loss`` and
            ``val_loss`` (MSE on standardised outputs), ``lr``, ``elapsed_s``.
        metrics: on the grouped validation set, raw units: ``mse``, ``r2``,
            ``rmse_deg`` (motor angles for inverse models, the pose for forward
            ones), ``rmse_per_output``, plus ``train_time_s``, ``n_params``,
            ``epochs_run``, ``best_epoch``, ``n_train``, ``n_val``, ``device``,
            ``num_threads``.
        dataset_manifest_hash: the dataset's :attr:`Dataset.manifest_hash`.
        neck: the dataset's neck name (from its manifest), if it has one.
    """

    model: NeckMLP
    config: TrainConfig
    history: list[dict[str, float]]
    metrics: dict[str, Any]
    dataset_manifest_hash: str | None = None
    neck: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def history_frame(self):
        import pandas as pd

        return pd.DataFrame(self.history, columns=["epoch", "train_loss", "val_loss", "lr", "elapsed_s"])


# -- environment ------------------------------------------------------------------------------
def resolve_device(name: str) -> torch.device:
    """``auto``: CUDA when present, else the CPU; ``cuda`` without CUDA is an error."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ConfigError("trainer.device: 'cuda' requested but torch sees no CUDA device")
    return torch.device(name)


def _auto_threads(n_batch: int, n_params: int) -> int:
    """Intra-op threads for a run: 1 unless a step is big and the machine has cores to
    spare. Measured on a shared 2-core machine: a (25 x 10) tanh net, full batch of
    3520 rows, 13 ms/epoch on 1 thread and 295 ms/epoch on 2 (threads fighting
    other processes); small nets never gain from threads."""
    work = n_batch * n_params
    cores = os.cpu_count() or 1
    if work < 50_000_000 or cores < 4:
        return 1
    return max(1, min(cores // 2, 8))


@contextlib.contextmanager
def _torch_env(threads: int, deterministic: bool, device: torch.device) -> Iterator[None]:
    """Thread count and deterministic algorithms for the run; restored afterwards."""
    old_threads = torch.get_num_threads()
    old_det = torch.are_deterministic_algorithms_enabled()
    if deterministic and device.type == "cuda":
        os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(deterministic)
    try:
        yield
    finally:
        torch.set_num_threads(old_threads)
        torch.use_deterministic_algorithms(old_det)


# -- data --------------------------------------------------------------------------------------
def _columns(config: TrainConfig) -> tuple[list[str], list[str]]:
    m, d = config.model, config.data
    pose = (["inclination_deg", "orientation_deg"] if d.pose_source == "measured"
            else ["cmd_inclination_deg", "cmd_orientation_deg"])
    motors = ([f"theta{i}_rad" for i in (1, 2, 3)] if d.motor_source == "measured"
              else [f"cmd_theta{i}_rad" for i in (1, 2, 3)])
    pay = ["payload_kg"] if m.payload_input else []
    if m.direction == "inverse":
        return pose + pay, motors
    return motors + pay, pose


def dataset_arrays(config: TrainConfig, dataset) -> dict[str, np.ndarray]:
    """Raw ``x_train``, ``y_train``, ``x_val``, ``y_val`` (float64) from a dataset's split."""
    xcols, ycols = _columns(config)
    out: dict[str, np.ndarray] = {}
    for split in ("train", "val"):
        frame = dataset.subset(split)
        out[f"x_{split}"] = frame[xcols].to_numpy(dtype=np.float64)
        out[f"y_{split}"] = frame[ycols].to_numpy(dtype=np.float64)
    if len(out["x_train"]) == 0:
        raise ConfigError("dataset: no samples with split 'train'")
    if len(out["x_val"]) == 0:
        raise ConfigError("dataset: no samples with split 'val' (the grouped validation set "
                          "is needed for early stopping and the metrics)")
    return out


# -- metrics ----------------------------------------------------------------------------------
def evaluate(model: NeckMLP, x: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    """MSE, R^2 and RMSE in degrees of a model on raw inputs ``x`` and targets ``y``.

    Inverse models: errors of the motor angles (rad; ``rmse_deg`` converts).
    Forward models: errors of inclination and orientation (deg; the orientation
    error is wrapped to [-180, 180)).
    """
    from sklearn.metrics import r2_score

    direction = model.architecture["direction"]
    p = predict_numpy(model, x)
    err = p - y
    if direction == "forward":
        err[:, 1] = np.mod(err[:, 1] + 180.0, 360.0) - 180.0
    per = np.sqrt(np.mean(err ** 2, axis=0))
    to_deg = RAD2DEG if direction == "inverse" else 1.0
    return {
        "mse": float(np.mean(err ** 2)),
        "r2": float(r2_score(y, y + err)) if len(y) > 1 else float("nan"),
        "rmse_deg": float(np.sqrt(np.mean(err ** 2)) * to_deg),
        "rmse_per_output": dict(zip(output_names(direction), (per * to_deg).tolist())),
    }


def predict_numpy(model: NeckMLP, x: np.ndarray) -> np.ndarray:
    """The torch model on raw numpy inputs, float64 numpy outputs."""
    p = next(model.parameters())
    with torch.no_grad():
        out = model(torch.as_tensor(np.asarray(x, dtype=np.float64), dtype=p.dtype, device=p.device))
    return out.double().cpu().numpy()


# -- the loop ---------------------------------------------------------------------------------
def _make_optimizer(model: NeckMLP, tc: TrainerConfig) -> torch.optim.Optimizer:
    if tc.optimizer == "adam":
        return torch.optim.Adam(model.parameters(), lr=tc.learning_rate, foreach=True)
    return torch.optim.SGD(model.parameters(), lr=tc.learning_rate, momentum=tc.momentum,
                           foreach=True)


def make_scheduler(optimizer: torch.optim.Optimizer, tc: TrainerConfig):
    """The learning-rate schedule of ``tc.lr_schedule``, from ``torch.optim.lr_scheduler``.

    ``constant``: None. ``cosine``: ``CosineAnnealingLR`` over ``tc.epochs``,
    stepped once per epoch. ``adaptive``: ``ReduceLROnPlateau`` on the epoch's
    training loss, scikit-learn's ``learning_rate="adaptive"`` rule (multiply by
    ``lr_factor`` = 1/5 after more than ``lr_patience`` epochs without an
    improvement of ``lr_min_delta``, down to ``min_lr``). Deviation from
    scikit-learn: the reference loss is the last *significant* improvement
    (torch), where scikit-learn also moves it on smaller ones.
    """
    from torch.optim import lr_scheduler

    if tc.lr_schedule == "cosine":
        return lr_scheduler.CosineAnnealingLR(optimizer, T_max=tc.epochs)
    if tc.lr_schedule == "adaptive":
        return lr_scheduler.ReduceLROnPlateau(
            optimizer, mode="min", factor=tc.lr_factor, patience=tc.lr_patience,
            threshold=tc.lr_min_delta, threshold_mode="abs", min_lr=tc.min_lr, eps=0.0)
    return None


def train_step(model, optimizer: torch.optim.Optimizer, z: torch.Tensor, t: torch.Tensor,
               weight_decay: float, weights) -> torch.Tensor:
    """One optimisation step on a batch; returns the batch's data loss (detached).

    The loss is the MSE on standardised targets plus scikit-learn's L2 term
    ``weight_decay * ||W||^2 / batch`` (weights only, not biases). ``model`` is
    anything with ``forward_scaled``: a :class:`NeckMLP`, or a
    :class:`~neckid.models.model_mlp.StackedMLP` whose per-network losses are
    summed (the networks share no parameter, so each gets its own gradient), or any
    module called as ``model(z)`` (e.g. a ``torch.nn.Sequential`` residual net).
    This is the one training step of neckid's torch trainers. A stack's
    gradient is its :meth:`~neckid.models.model_mlp.StackedMLP.loss_and_grad` (the
    same loss, differentiated by hand: no graph for G networks of 30 layers).
    """
    if hasattr(model, "loss_and_grad"):
        mse = model.loss_and_grad(z, t, weight_decay)
        optimizer.step()
        return mse
    optimizer.zero_grad(set_to_none=True)
    pred = getattr(model, "forward_scaled", model)(z)
    nb = pred.shape[-2]
    if pred.dim() == 2:
        mse = F.mse_loss(pred, t)
        loss = mse
        if weight_decay > 0.0:
            loss = mse + (weight_decay / nb) * sum((w * w).sum() for w in weights)
        loss.backward()
    else:                                                # (G, nb, k): one loss per network
        mse = (pred - t).square().mean(dim=(1, 2))
        loss = mse
        if weight_decay > 0.0:
            loss = mse + (weight_decay / nb) * sum((w * w).sum(dim=(1, 2)) for w in weights)
        loss.sum().backward()
    optimizer.step()
    return mse.detach()


class _DeferredInterrupt:
    """Ctrl-C during an epoch is held until the epoch ends (so the checkpoint is an
    epoch boundary and a resumed run stays bitwise the uninterrupted one); a second
    Ctrl-C interrupts at once. Only in the main thread (signal handlers live there)."""

    def __init__(self) -> None:
        self.pending = False
        self._old = None

    def __enter__(self) -> "_DeferredInterrupt":
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            self._old = signal.getsignal(signal.SIGINT)
            if self._old is signal.default_int_handler:
                signal.signal(signal.SIGINT, self._handle)
            else:
                self._old = None
        return self

    def _handle(self, signum, frame) -> None:
        if self.pending:
            raise KeyboardInterrupt
        self.pending = True

    def __exit__(self, *exc) -> None:
        if self._old is not None:
            import signal

            signal.signal(signal.SIGINT, self._old)


def train_epoch(model, optimizer: torch.optim.Optimizer, z: torch.Tensor, t: torch.Tensor, batch_size: int,
                generator: torch.Generator, weight_decay: float, weights) -> torch.Tensor:
    """One epoch of :func:`train_step` over shuffled mini-batches (one ``randperm`` of
    ``generator`` per epoch, none when a batch holds every sample); returns the
    sample-weighted mean data loss, a scalar, or one per network of a stack."""
    n = z.shape[0]
    order = None if batch_size >= n else torch.randperm(n, generator=generator).to(z.device)
    total = None
    for s in range(0, n, batch_size):
        if order is None:
            zb, tb = z, t
        else:
            idx = order[s:s + batch_size]
            zb, tb = z[idx], t[idx]
        loss = train_step(model, optimizer, zb, tb, weight_decay, weights) * zb.shape[0]
        total = loss if total is None else total + loss
    return total / n


def _first_difference(saved: Any, now: Any, path: str = "") -> str | None:
    """The dotted key path of the first difference between two JSON-like values."""
    if isinstance(saved, dict) and isinstance(now, dict):
        for k in sorted(set(saved) | set(now), key=str):
            d = _first_difference(saved.get(k), now.get(k), f"{path}.{k}" if path else str(k))
            if d is not None:
                return d
        return None
    return None if saved == now else (path or "value")


def check_resumable(checkpoint_dir: str | Path | None, meta: dict[str, Any]) -> dict[str, Any]:
    """Refuse a resume that cannot continue the run; returns the checkpoint.

    Raises:
        InputError: there is no checkpoint in ``checkpoint_dir``, or it was written
            for another resolved config (names the first differing key) or another
            dataset (its manifest hash).
    """
    if checkpoint_dir is None or not checkpoint_exists(checkpoint_dir):
        raise InputError(f"--resume: no checkpoint in {checkpoint_dir} (nothing to resume; "
                         f"train without --resume to start a new run)")
    ck = load_checkpoint(checkpoint_dir)
    saved = ck["state"].get("meta", {})
    if saved.get("dataset_manifest_hash") != meta.get("dataset_manifest_hash"):
        raise InputError(f"--resume: the checkpoint in {checkpoint_dir} was written for another "
                         f"dataset (manifest hash {str(saved.get('dataset_manifest_hash'))[:12]}, "
                         f"this dataset {str(meta.get('dataset_manifest_hash'))[:12]})")
    key = _first_difference(saved.get("config"), meta.get("config"))
    if key is not None:
        def get(d: Any) -> Any:
            for part in key.split("."):
                d = d.get(part) if isinstance(d, dict) else None
            return d

        raise InputError(f"--resume: the checkpoint in {checkpoint_dir} was written for a different "
                         f"config ({key}: saved {get(saved.get('config'))!r:.60}, now "
                         f"{get(meta.get('config'))!r:.60})")
    return ck


def fit_tensors(
    model: NeckMLP,
    z_train: torch.Tensor,
    t_train: torch.Tensor,
    z_val: torch.Tensor | None,
    t_val: torch.Tensor | None,
    tc: TrainerConfig,
    *,
    name: str = "train",
    progress: bool | None = None,
    checkpoint_dir: str | Path | None = None,
    resume: bool = False,
    stop_after: int | None = None,
    checkpoint_meta: dict[str, Any] | None = None,
    on_epoch: Callable[[dict[str, float]], None] | None = None,
) -> dict[str, Any]:
    """Train ``model`` in place on standardised tensors; returns the loop's record.

    Args:
        z_train, t_train: standardised features and targets, on the model's device.
        z_val, t_val: the validation set (None: no early stopping, NaN val loss).
        tc: the trainer section (optimizer, schedule, epochs, batch, early stopping).
        progress: a tqdm bar on stderr (None: when stderr is a terminal).
        checkpoint_dir: where checkpoints go (every ``tc.checkpoint_every`` epochs,
            when the loop ends or stops, and on Ctrl-C).
        resume: continue from the checkpoint in ``checkpoint_dir``; refused
            (:class:`InputError`) when there is none or it belongs to another
            config or dataset (:func:`check_resumable`).
        stop_after: end this call after this many epochs in total (a checkpoint is
            written), as an interruption would; a later ``resume=True`` call goes on.
        checkpoint_meta: JSON data stored in (and compared on resume with) the checkpoint.
        on_epoch: called with each epoch's history record once the epoch is complete.

    Returns:
        ``history``, ``best_epoch``, ``epochs_run``, ``train_time_s``, ``finished``,
        ``stopped_early``, ``resumed_from_epoch`` (None for a fresh run).

    Raises:
        TrainingDiverged: the training or validation loss became NaN or inf.
        KeyboardInterrupt: after writing a checkpoint of the last complete epoch
            (Ctrl-C mid-epoch finishes the epoch first).
    """
    n = int(z_train.shape[0])
    bs = n if tc.batch_size == "full" else min(int(tc.batch_size), n)
    weights = [layer.weight for layer in model.layers]
    optimizer = _make_optimizer(model, tc)
    scheduler = make_scheduler(optimizer, tc)
    gen = torch.Generator(device="cpu")
    gen.manual_seed(int(tc.seed) + 1)
    es = tc.early_stopping
    use_val = z_val is not None and len(z_val) > 0
    st: dict[str, Any] = {
        "epoch": 0, "history": [], "best_val": math.inf, "best_epoch": 0, "es_count": 0,
        "train_time_s": 0.0, "finished": False,
    }
    best_state: dict[str, torch.Tensor] | None = None
    meta = dict(checkpoint_meta or {})
    resumed_from = None

    if resume:
        ck = check_resumable(checkpoint_dir, meta)
        model.load_state_dict({k: v.to(z_train.device) for k, v in ck["model_state"].items()})
        optimizer.load_state_dict(ck["optimizer_state"])
        if scheduler is not None:
            scheduler.load_state_dict(ck["state"]["scheduler"])
        gen.set_state(ck["rng_state"])
        best_state = ck["best_state"]
        st.update({k: ck["state"][k] for k in st if k in ck["state"]})
        st["finished"] = False
        resumed_from = st["epoch"]

    def save() -> None:
        if checkpoint_dir is None:
            return
        save_checkpoint(checkpoint_dir, model_state=model.state_dict(), best_state=best_state,
                        optimizer_state=optimizer.state_dict(), rng_state=gen.get_state(),
                        state=dict(st, meta=meta,
                                   scheduler=None if scheduler is None else scheduler.state_dict()))

    show = sys.stderr.isatty() if progress is None else progress
    bar = tqdm(total=tc.epochs, initial=st["epoch"], desc=name, unit="epoch", disable=not show,
               leave=False, file=sys.stderr)
    end = tc.epochs if stop_after is None else min(tc.epochs, stop_after)
    stopped_early = False
    at_boundary = True      # model, optimizer, schedule and st describe a complete epoch
    try:
        with _DeferredInterrupt() as interrupt:
            while st["epoch"] < end:
                epoch = st["epoch"]
                t0 = time.perf_counter()
                lr = float(optimizer.param_groups[0]["lr"])
                model.train()
                at_boundary = False
                train_loss = float(train_epoch(model, optimizer, z_train, t_train, bs, gen,
                                               tc.weight_decay, weights))
                val_loss = math.nan
                if use_val:
                    model.eval()
                    with torch.no_grad():
                        val_loss = float(F.mse_loss(model.forward_scaled(z_val), t_val))
                st["train_time_s"] += time.perf_counter() - t0
                if not (math.isfinite(train_loss) and (math.isfinite(val_loss) or not use_val)):
                    raise TrainingDiverged(
                        f"{name}: the loss became {train_loss if not math.isfinite(train_loss) else val_loss} "
                        f"at epoch {epoch + 1} (learning_rate {lr:g}, optimizer {tc.optimizer}); "
                        f"lower trainer.learning_rate or check the data")
                st["epoch"] = epoch + 1
                record = {"epoch": epoch + 1, "train_loss": train_loss, "val_loss": val_loss,
                          "lr": lr, "elapsed_s": st["train_time_s"]}
                st["history"].append(record)
                if scheduler is not None:
                    if tc.lr_schedule == "adaptive":
                        scheduler.step(train_loss)
                    else:
                        scheduler.step()
                if use_val:
                    if val_loss < st["best_val"] - es.min_delta:
                        st["best_val"], st["best_epoch"], st["es_count"] = val_loss, epoch + 1, 0
                        if es.enabled:
                            best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
                    else:
                        st["es_count"] += 1
                at_boundary = True
                bar.update(1)
                if show:
                    bar.set_postfix(train=f"{train_loss:.3g}", val=f"{val_loss:.3g}", refresh=False)
                if on_epoch is not None:
                    on_epoch(dict(record))
                if interrupt.pending:
                    raise KeyboardInterrupt
                if es.enabled and use_val and st["es_count"] >= es.patience:
                    stopped_early = True
                    break
                if (checkpoint_dir is not None and tc.checkpoint_every
                        and st["epoch"] % tc.checkpoint_every == 0 and st["epoch"] < end):
                    save()
    except KeyboardInterrupt:
        # A checkpoint of the last complete epoch; an interrupt inside an epoch that
        # did not pass the deferral leaves the previous checkpoint as it was.
        if at_boundary:
            save()
        raise
    finally:
        bar.close()
    st["finished"] = stopped_early or st["epoch"] >= tc.epochs
    if st["finished"] and es.enabled and best_state is not None:
        model.load_state_dict(best_state)
    save()
    model.eval()
    return {"history": st["history"], "best_epoch": st["best_epoch"], "epochs_run": st["epoch"],
            "train_time_s": st["train_time_s"], "finished": st["finished"],
            "stopped_early": stopped_early, "resumed_from_epoch": resumed_from}


def resume_meta(config: TrainConfig, manifest_hash: str | None) -> dict[str, Any]:
    """What a checkpoint records of its run, and a resume must match: the resolved
    config (``trainer.epochs`` aside: more epochs continue a run) and the dataset's
    manifest hash."""
    d = config.to_dict()
    d["trainer"] = dict(d["trainer"], epochs=None)
    return {"config": d, "dataset_manifest_hash": manifest_hash, "epochs": config.trainer.epochs}


def _prepare(config: TrainConfig, dataset) -> dict[str, Any]:
    """The encoded, standardised arrays of a run and their scaling (numpy, float64)."""
    arrays = dataset_arrays(config, dataset)
    m = config.model
    zx = encode_inputs(arrays["x_train"], m.inputs, m.orientation_encoding)
    ty = encode_outputs(arrays["y_train"], m.direction, m.orientation_encoding)
    x_mean, x_scale = fit_scaling(zx)
    y_mean, y_scale = fit_scaling(ty)
    zv = encode_inputs(arrays["x_val"], m.inputs, m.orientation_encoding)
    tv = encode_outputs(arrays["y_val"], m.direction, m.orientation_encoding)
    return {"arrays": arrays, "scaling": (x_mean, x_scale, y_mean, y_scale),
            "z": (zx - x_mean) / x_scale, "t": (ty - y_mean) / y_scale,
            "zv": (zv - x_mean) / x_scale, "tv": (tv - y_mean) / y_scale}


def _init_model(config: TrainConfig, prep: dict[str, Any],
                init_state: dict[str, torch.Tensor] | None = None) -> NeckMLP:
    """The seeded initial network of a run, with the run's scaling (as every run starts).

    ``init_state`` (a warm start, :func:`_init_state_dict`): its weights *and* its
    scaling replace the seeded ones, so the network computes exactly the function
    it was given; :func:`_warm_prep` re-standardises the run's data with that
    scaling.
    """
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(config.trainer.seed)
        init_gen = torch.Generator().manual_seed(config.trainer.seed)
        model = build_model(config.model, dtype=config.trainer.dtype, generator=init_gen)
    model.set_scaling(*prep["scaling"])
    if init_state is not None:
        own = model.state_dict()
        for k, v in init_state.items():
            if k in own and tuple(own[k].shape) != tuple(v.shape):
                raise ConfigError(f"init_state: {k} has shape {tuple(v.shape)}, the config's "
                                  f"model needs {tuple(own[k].shape)} (another architecture)")
        missing = sorted(set(own) - set(init_state))
        unknown = sorted(set(init_state) - set(own))
        if missing or unknown:
            raise ConfigError(f"init_state: {'lacks ' + missing[0] if missing else 'has unknown ' + unknown[0]}"
                              " (not a state of this config's model)")
        model.load_state_dict({k: v.detach().to(own[k].dtype) for k, v in init_state.items()})
    return model


def _init_state_dict(init_state: Any, config: TrainConfig) -> dict[str, torch.Tensor] | None:
    """A warm start as a state dict: from a :class:`TrainResult` (its architecture must be
    the config's), a :class:`NeckMLP`, or a state dict itself; None stays None."""
    if init_state is None:
        return None
    if isinstance(init_state, TrainResult):
        init_state = init_state.model
    if isinstance(init_state, NeckMLP):
        from neckid.models.model_mlp import architecture_from_config

        want, have = architecture_from_config(config.model), init_state.architecture
        diff = next((k for k in want if want[k] != have.get(k)), None)
        if diff is not None:
            raise ConfigError(f"init_state: model.{diff} is {have.get(diff)!r}, the config has "
                              f"{want[diff]!r} (a warm start needs the same architecture)")
        init_state = init_state.state_dict()
    if not isinstance(init_state, dict) or not all(isinstance(v, torch.Tensor) for v in init_state.values()):
        raise ConfigError("init_state: expected a TrainResult, a NeckMLP or its state_dict")
    return {k: v.detach().cpu().clone() for k, v in init_state.items()}


def _warm_prep(prep: dict[str, Any], model: NeckMLP) -> dict[str, Any]:
    """``prep`` standardised with the scaling of a warm-started ``model`` (its buffers)."""
    sc = model.scaling()
    new = tuple(np.asarray(sc[k], float) for k in ("x_mean", "x_scale", "y_mean", "y_scale"))
    (xm0, xs0, ym0, ys0), (xm, xs, ym, ys) = prep["scaling"], new
    return dict(prep, scaling=new,
                z=(prep["z"] * xs0 + xm0 - xm) / xs, zv=(prep["zv"] * xs0 + xm0 - xm) / xs,
                t=(prep["t"] * ys0 + ym0 - ym) / ys, tv=(prep["tv"] * ys0 + ym0 - ym) / ys)


def _threads(config: TrainConfig, prep: dict[str, Any], n_params: int) -> int:
    tc = config.trainer
    n = len(prep["z"])
    n_batch = n if tc.batch_size == "full" else min(int(tc.batch_size), n)
    return tc.num_threads or _auto_threads(n_batch, n_params)


def _result(config: TrainConfig, model: NeckMLP, loop: dict[str, Any], prep: dict[str, Any],
            dataset, device: torch.device, threads: int) -> TrainResult:
    model.eval()
    arrays = prep["arrays"]
    metrics = evaluate(model, arrays["x_val"], arrays["y_val"])
    metrics.update(
        train_time_s=loop["train_time_s"], n_params=model.n_params, epochs_run=loop["epochs_run"],
        best_epoch=loop["best_epoch"], n_train=len(prep["z"]), n_val=len(prep["zv"]),
        device=str(device), num_threads=threads, finished=loop["finished"],
    )
    training_range = {name: [float(arrays["x_train"][:, j].min()), float(arrays["x_train"][:, j].max())]
                      for j, name in enumerate(config.model.inputs)}
    return TrainResult(model=model, config=config, history=loop["history"], metrics=metrics,
                       dataset_manifest_hash=getattr(dataset, "manifest_hash", None),
                       neck=getattr(dataset, "neck", None),
                       extra={"stopped_early": loop.get("stopped_early", False),
                              "resumed_from_epoch": loop.get("resumed_from_epoch"),
                              "training_range": training_range})


def train(
    config: TrainConfig,
    dataset,
    *,
    progress: bool | None = None,
    checkpoint_dir: str | Path | None = None,
    resume: bool = False,
    stop_after: int | None = None,
    init_state: TrainResult | NeckMLP | dict[str, torch.Tensor] | None = None,
) -> TrainResult:
    """Train the model a config describes on a dataset's grouped train split.

    Args:
        config: a :class:`TrainConfig` (backend torch or sklearn).
        dataset: a :class:`neckid.datasets.Dataset` with "train" and "val" rows.
        progress: show a tqdm progress bar (None: when stderr is a terminal).
        checkpoint_dir: write resumable checkpoints there (torch backend).
        resume: continue from the checkpoint in ``checkpoint_dir``; the result is
            the same as that of an uninterrupted run.
        stop_after: stop after this many epochs (simulates an interruption).
        init_state: a warm start (fine-tuning, e.g. of a network pretrained on
            virtual-neck data, thesis Section 5.3): a :class:`TrainResult`, a
            :class:`NeckMLP` or its ``state_dict``, of this config's architecture.
            The run starts from its weights and keeps its input/output scaling
            (the dataset's data are standardised with it), so before the first
            step the network is exactly the given one. torch backend only.
            ``extra["training_range"]`` then spans both runs' data.

    Returns:
        A :class:`TrainResult`; ``metrics`` are on the grouped validation set.

    Raises:
        ConfigError: the dataset lacks a split or a column.
        InputError: ``resume`` without a checkpoint, or with one of another config or dataset.
        TrainingDiverged: NaN or inf loss (names the epoch).
    """
    if config.model.kind != "mlp":
        raise ConfigError(f"model.kind: train() trains 'mlp'; {config.model.kind!r} has its own trainer")
    tc = config.trainer
    prep = _prepare(config, dataset)
    device = resolve_device(tc.device) if config.backend == "torch" else torch.device("cpu")
    init = _init_state_dict(init_state, config)
    if init is not None and config.backend != "torch":
        raise ConfigError(f"init_state: a warm start needs backend torch (this config: {config.backend})")
    model = _init_model(config, prep, init)
    if init is not None:
        prep = _warm_prep(prep, model)
    threads = _threads(config, prep, model.n_params)
    if config.backend == "sklearn":
        loop = _fit_sklearn(model, prep["z"], prep["t"], prep["zv"], prep["tv"], config)
    else:
        dt = next(model.parameters()).dtype
        model = model.to(device)

        def tens(a: np.ndarray) -> torch.Tensor:
            return torch.as_tensor(a, dtype=dt).to(device)

        with _torch_env(threads, tc.deterministic, device):
            loop = fit_tensors(
                model, tens(prep["z"]), tens(prep["t"]), tens(prep["zv"]), tens(prep["tv"]), tc,
                name=config.name, progress=progress, checkpoint_dir=checkpoint_dir,
                resume=resume, stop_after=stop_after,
                checkpoint_meta=resume_meta(config, getattr(dataset, "manifest_hash", None)))
        model = model.cpu()
    res = _result(config, model, loop, prep, dataset, device, threads)
    if init is not None:
        res.extra["init_state"] = "warm start"
        before = getattr(init_state, "extra", {}).get("training_range") or {}
        rng = res.extra["training_range"]
        for k, (lo, hi) in before.items():
            if k in rng:
                rng[k] = [min(lo, rng[k][0]), max(hi, rng[k][1])]
    return res


# -- many runs as one stack -------------------------------------------------------------------
def stack_key(config: TrainConfig) -> str | None:
    """Runs with equal keys can train as one :class:`StackedMLP` (None: this run trains alone).

    Stackable: torch backend, no early stopping (each network would stop on its
    own), a schedule that does not depend on the network's loss (constant or
    cosine). The key is the resolved config without the widths and the activation,
    plus the depth (and the widths of logistic nets: they cannot be zero-padded).
    Which of them *should* share a stack is :func:`plan_stacks`'s choice.
    """
    tc = config.trainer
    if (config.backend != "torch" or config.model.kind != "mlp" or tc.early_stopping.enabled
            or tc.lr_schedule not in ("constant", "cosine")):
        return None
    import json

    d = config.to_dict()
    d.pop("name", None)
    d.pop("description", None)
    model = dict(d["model"])
    for k in ("hidden", "family", "depth", "activation"):
        model.pop(k, None)
    hidden = list(config.model.hidden_sizes)
    shape: Any = hidden if config.model.activation == "logistic" else len(hidden)
    return json.dumps({"config": dict(d, model=model), "shape": shape}, sort_keys=True)


#: The step-cost model of :func:`stack_cost`, in microseconds, fitted to
#: :meth:`StackedMLP.loss_and_grad` plus an Adam step on a shared 2-core machine
#: (float64, 10 layers of 5, 25 or 75 units, 1 or 3 networks, batch 200): a fixed
#: cost per layer and step (the kernel calls), per network a cost per
#: multiply-add and row (the three products of the layer) and per unit and row
#: (activation, its derivative, the bias), and per extra activation block.
STACK_COST_US = {"layer": 64.0, "mac_row": 1.5e-4, "unit_row": 1.2e-2, "block": 15.0}


def _layer_sizes(config: TrainConfig) -> tuple[int, ...]:
    """Inputs, hidden widths and outputs of a run's network (encoded features)."""
    from neckid.models.features import encoded_input_names, encoded_output_names

    m = config.model
    return (len(encoded_input_names(tuple(m.inputs or ()), m.orientation_encoding)),
            *m.hidden_sizes, len(encoded_output_names(m.direction, m.orientation_encoding)))


def stack_cost(configs: list[TrainConfig], rows: int) -> float:
    """Modelled time of one step (microseconds) of runs of one depth as one zero-padded
    stack (:data:`STACK_COST_US`); ``rows`` per batch."""
    c = STACK_COST_US
    widths = [_layer_sizes(cfg) for cfg in configs]
    if len({len(w) for w in widths}) != 1:
        raise ConfigError("stack_cost: the runs differ in depth")
    pad = [max(w[i] for w in widths) for i in range(len(widths[0]))]
    per_net = sum(c["mac_row"] * a * b + c["unit_row"] * b for a, b in itertools.pairwise(pad)) * rows
    blocks = len({cfg.model.activation for cfg in configs})
    return (len(pad) - 1) * (c["layer"] + c["block"] * (blocks - 1)) + len(configs) * per_net


def plan_stacks(configs: list[TrainConfig], rows: int) -> list[list[int]]:
    """Split runs of one :func:`stack_key` into the stacks that train them fastest.

    A stack shares its kernel calls between its networks but pads each layer to
    its widest network (:class:`~neckid.models.model_mlp.StackedMLP`): networks of
    equal widths always gain from sharing, a narrow network with a wide one may
    lose. Greedy: start from one stack per run and merge the pair of stacks whose
    merge lowers the modelled cost (:func:`stack_cost`) most, while one does.
    (The family study of thesis Section 5.4.2 at depth 30, batch 200: the
    symmetric nets reach 75 units, the constant ones 25, the alternating 10/20;
    one padded stack of all six costs 2.2x the multiply-adds of the six alone.)

    Returns:
        Stacks as lists of indices into ``configs``, each in ascending order.
    """
    if not configs:
        return []
    keys = {stack_key(c) for c in configs}
    if None in keys or len(keys) != 1:
        raise ConfigError("plan_stacks: the configs do not share a stack key (see stack_key)")

    def cost(group: list[int]) -> float:
        return stack_cost([configs[i] for i in group], rows)

    stacks = [[i] for i in range(len(configs))]
    costs = [cost(g) for g in stacks]
    while len(stacks) > 1:
        best = None
        for a in range(len(stacks)):
            for b in range(a + 1, len(stacks)):
                merged = sorted(stacks[a] + stacks[b])
                gain = costs[a] + costs[b] - cost(merged)
                if gain > 0 and (best is None or gain > best[0]):
                    best = (gain, a, b, merged)
        if best is None:
            break
        _, a, b, merged = best
        stacks[a], costs[a] = merged, cost(merged)
        del stacks[b], costs[b]
    return sorted(stacks)


def fit_stacked(stack, z_train: torch.Tensor, t_train: torch.Tensor, z_val: torch.Tensor,
                t_val: torch.Tensor, tc: TrainerConfig, *, names: list[str],
                progress: bool | None = None) -> list[dict[str, Any]]:
    """:func:`fit_tensors` for a :class:`StackedMLP`: the same epochs, batches (one
    shuffling generator, seeded as every run's), :func:`train_step`, optimizer and
    schedule, with one loss per network. Returns one loop record per stack row."""
    n = int(z_train.shape[0])
    bs = n if tc.batch_size == "full" else min(int(tc.batch_size), n)
    weights = list(stack.weights)
    optimizer = torch.optim.Adam(stack.parameters(), lr=tc.learning_rate, foreach=True) \
        if tc.optimizer == "adam" else torch.optim.SGD(stack.parameters(), lr=tc.learning_rate,
                                                       momentum=tc.momentum, foreach=True)
    scheduler = make_scheduler(optimizer, tc)
    gen = torch.Generator(device="cpu")
    gen.manual_seed(int(tc.seed) + 1)
    G = stack.n_networks
    hist: list[list[dict[str, float]]] = [[] for _ in range(G)]
    best_val, best_epoch = [math.inf] * G, [0] * G
    elapsed = 0.0
    show = sys.stderr.isatty() if progress is None else progress
    bar = tqdm(total=tc.epochs, desc=f"{G} stacked runs", unit="epoch", disable=not show,
               leave=False, file=sys.stderr)
    try:
        for epoch in range(tc.epochs):
            t0 = time.perf_counter()
            lr = float(optimizer.param_groups[0]["lr"])
            train_loss = train_epoch(stack, optimizer, z_train, t_train, bs, gen,
                                     tc.weight_decay, weights).tolist()
            val_loss = stack.predict_scaled(z_val).sub_(t_val).square_().mean(dim=(1, 2)).tolist()
            elapsed += time.perf_counter() - t0
            for g in range(G):
                if not (math.isfinite(train_loss[g]) and math.isfinite(val_loss[g])):
                    bad = train_loss[g] if not math.isfinite(train_loss[g]) else val_loss[g]
                    raise TrainingDiverged(
                        f"{names[g]}: the loss became {bad} at epoch {epoch + 1} (learning_rate "
                        f"{lr:g}, optimizer {tc.optimizer}); lower trainer.learning_rate or check the data")
                hist[g].append({"epoch": epoch + 1, "train_loss": train_loss[g], "val_loss": val_loss[g],
                                "lr": lr, "elapsed_s": elapsed / G})
                if val_loss[g] < best_val[g] - tc.early_stopping.min_delta:
                    best_val[g], best_epoch[g] = val_loss[g], epoch + 1
            if scheduler is not None:
                scheduler.step()
            bar.update(1)
    finally:
        bar.close()
    return [{"history": hist[g], "best_epoch": best_epoch[g], "epochs_run": tc.epochs,
             "train_time_s": elapsed / G, "finished": True, "stopped_early": False}
            for g in range(G)]


def train_stacked(configs: list[TrainConfig], dataset, *,
                  progress: bool | None = None) -> list[TrainResult]:
    """Train runs of one :func:`stack_key` as one stack; each result is the run's own
    (as :func:`train` would give, to rounding; tested to 1e-10 in float64).

    Raises:
        ConfigError: the configs do not share a stack key.
        TrainingDiverged: a network's loss became NaN or inf (names its run).
    """
    from neckid.models.model_mlp import StackedMLP

    if not configs:
        return []
    keys = {stack_key(c) for c in configs}
    if None in keys or len(keys) != 1:
        raise ConfigError("train_stacked: the configs do not share a stack key (see stack_key)")
    config = configs[0]
    tc = config.trainer
    prep = _prepare(config, dataset)
    device = resolve_device(tc.device)
    nets = [_init_model(c, prep) for c in configs]
    stack = StackedMLP(nets).to(device)
    threads = _threads(config, prep, max(n.n_params for n in nets))
    dt = next(stack.parameters()).dtype

    def tens(a: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(a, dtype=dt).to(device)

    with _torch_env(threads, tc.deterministic, device):
        loops = fit_stacked(stack, tens(prep["z"]), tens(prep["t"]), tens(prep["zv"]), tens(prep["tv"]),
                            tc, names=[configs[g].name for g in stack.order], progress=progress)
        stack = stack.cpu()
        by_input = [None] * len(configs)
        for row, g in enumerate(stack.order):
            by_input[g] = loops[row]
        # the metrics too in the run's threads (more threads than cores fight on a loaded machine)
        return [_result(c, net, loop, prep, dataset, device, threads)
                for c, net, loop in zip(configs, stack.unstack(), by_input)]


def _fit_sklearn(model: NeckMLP, z: np.ndarray, t: np.ndarray, zv: np.ndarray, tv: np.ndarray,
                 config: TrainConfig) -> dict[str, Any]:
    """Train with scikit-learn's MLPRegressor (thesis Table 5.3's tool) on the same
    scaled data; its weights are copied into ``model``.

    Mapping: optimizer -> solver, weight_decay -> alpha, lr_schedule -> learning_rate,
    epochs -> max_iter, lr_min_delta -> tol, lr_patience -> n_iter_no_change.
    Deviation: sklearn's own early stopping holds out a random 10 % of the training
    rows (not the grouped validation set); the reported metrics still use the
    grouped validation set.
    """
    import warnings

    from sklearn.exceptions import ConvergenceWarning
    from sklearn.neural_network import MLPRegressor

    tc, es = config.trainer, config.trainer.early_stopping
    reg = MLPRegressor(
        hidden_layer_sizes=tuple(model.architecture["hidden"]),
        activation=model.architecture["activation"], solver=tc.optimizer, alpha=tc.weight_decay,
        batch_size=len(z) if tc.batch_size == "full" else int(tc.batch_size),
        learning_rate=tc.lr_schedule, learning_rate_init=tc.learning_rate, max_iter=tc.epochs,
        momentum=tc.momentum, early_stopping=es.enabled, tol=tc.lr_min_delta,
        n_iter_no_change=es.patience if es.enabled else tc.lr_patience,
        random_state=tc.seed, shuffle=True,
    )
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        reg.fit(z, t)
    elapsed = time.perf_counter() - t0
    with torch.no_grad():
        for layer, w, b in zip(model.layers, reg.coefs_, reg.intercepts_):
            layer.weight.copy_(torch.as_tensor(w.T))
            layer.bias.copy_(torch.as_tensor(b))
    pv = reg.predict(zv).reshape(len(zv), -1)
    val = float(np.mean((pv - tv) ** 2))
    hist = [{"epoch": i + 1, "train_loss": 2.0 * float(v), "val_loss": math.nan,
             "lr": tc.learning_rate, "elapsed_s": math.nan} for i, v in enumerate(reg.loss_curve_)]
    if hist:
        hist[-1]["val_loss"], hist[-1]["elapsed_s"] = val, elapsed
    return {"history": hist, "best_epoch": len(hist), "epochs_run": int(reg.n_iter_),
            "train_time_s": elapsed, "finished": True}

