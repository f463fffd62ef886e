"""Training the seq2seq LSTM of thesis section 4.3 (PyTorch, imported lazily).

Cross-entropy (teacher forcing), RMSProp (``alpha = 0.99``), learning rate 1e-3 halved when the
training loss has not improved for 3 epochs, down to 1e-5 (``ReduceLROnPlateau``); the thesis'
batch size is 10,000. Checkpoints (``checkpoint.pt`` in the training folder) hold the model,
optimiser, scheduler, epoch, history and random states after every epoch; training resumes
from them. The model itself is :mod:`planners.learned.model`.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from planners.learned import require_torch
from planners.learned.features import T_F, T_P
from planners.learned.model import ModelConfig, build_model, save_model
from planners.learning.dataset import Examples

__all__ = ["KINDS", "TrainConfig", "example_tensors", "train"]

#: The two models: SCN's (context and action) and the action-free evaluation model.
KINDS = ("scn", "evaluation")


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation (defaults: the thesis')."""

    epochs: int = 30
    batch_size: int = 10_000
    lr: float = 1e-3
    alpha: float = 0.99
    factor: float = 0.5
    patience: int = 3
    min_lr: float = 1e-5
    seed: int = 0


def example_tensors(torch, ex: Examples):
    """``ex``'s inputs ``(N, T, F)`` float32, agent counts ``(N,)`` and labels ``(N, K)`` as
    tensors."""
    return (torch.from_numpy(np.ascontiguousarray(ex.inputs, dtype=np.float32)),
            torch.from_numpy(ex.n.astype(np.int64)), torch.from_numpy(ex.labels.astype(np.int64)))


def _loss(torch, model, x, n, y):
    """Mean cross-entropy of the teacher-forced predictions of labels ``y``."""
    logp = model(x, n, y)
    return torch.nn.functional.nll_loss(logp.reshape(-1, logp.shape[-1]), y.reshape(-1))


#: Examples per forward pass of the test loss: its memory stays bounded (a pass over all
#: 2.3 million test examples of 30,000 experiments per data set would need about 10 GB).
EVAL_BATCH = 100_000


def _mean_loss(torch, model, x, n, y) -> float:
    """:func:`_loss` over all of ``y``, in passes of :data:`EVAL_BATCH` (no gradients)."""
    total = 0.0
    for b in range(0, len(y), EVAL_BATCH):
        total += float(_loss(torch, model, x[b:b + EVAL_BATCH], n[b:b + EVAL_BATCH],
                             y[b:b + EVAL_BATCH])) * len(y[b:b + EVAL_BATCH])
    return total / len(y) if len(y) else float("nan")


def train(examples: Examples, folder: Path, *, model_config: ModelConfig = ModelConfig(),
          train_config: TrainConfig = TrainConfig(), resume: bool = True,
          progress: bool = True, log: Callable[[str], None] = print,
          kind: str = "scn") -> dict[str, Any]:
    """Train on ``examples[~test]``, checkpointing into ``folder`` after every epoch.

    ``kind``: ``"scn"`` (SCN's model ``P(tau | M, a)``, inputs ``T_p + T_f`` steps) or
    ``"evaluation"`` (the action-free ``P(tau | M_T)`` of sections 4.3-4.5: pass
    :meth:`~planners.learning.dataset.Examples.action_free` examples); recorded in the history,
    and a checkpoint of the other kind is refused.

    Returns the history ``{"epochs": [{"epoch", "loss", "test_loss", "lr", "seconds"}], "model",
    "train" (this invocation's configuration), "runs" (every invocation, see
    :func:`_record_run`)}``. With ``resume`` an existing ``folder/checkpoint.pt`` is continued.
    """
    torch = require_torch()
    from tqdm import tqdm

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    ckpt_path = folder / "checkpoint.pt"
    torch.manual_seed(train_config.seed)
    model = build_model(model_config)
    opt = torch.optim.RMSprop(model.parameters(), lr=train_config.lr, alpha=train_config.alpha)
    sched = torch.optim.lr_scheduler.ReduceLROnPlateau(
        opt, mode="min", factor=train_config.factor, patience=train_config.patience,
        min_lr=train_config.min_lr)
    _check_kind(examples, kind)
    history: dict[str, Any] = {"epochs": [], "model": asdict(model_config),
                               "train": asdict(train_config), "kind": kind}
    rng = np.random.default_rng(train_config.seed)
    start_epoch = 0
    if resume and ckpt_path.exists():
        history, start_epoch = _resume(torch, ckpt_path, model, opt, sched, rng, kind)
        log(f"resumed from {ckpt_path} after epoch {start_epoch}")
    tr = examples.subset(~examples.test)
    te = examples.subset(examples.test)
    x, n, y = example_tensors(torch, tr)
    xt, nt, yt = example_tensors(torch, te)
    batch = min(train_config.batch_size, len(tr))
    _record_run(history, train_config, start_epoch, batch, len(tr))
    for epoch in range(start_epoch, train_config.epochs):
        began = time.perf_counter()
        model.train()
        perm = torch.from_numpy(rng.permutation(len(tr)))
        batches = range(0, len(tr), batch)
        total = 0.0
        bar = tqdm(batches, desc=f"epoch {epoch + 1}/{train_config.epochs}", unit="batch",
                   disable=not progress, leave=False)
        for b in bar:
            idx = perm[b:b + batch]
            opt.zero_grad()
            loss = _loss(torch, model, x[idx], n[idx], y[idx])
            loss.backward()
            opt.step()
            total += float(loss.detach()) * idx.numel()
            bar.set_postfix(loss=f"{float(loss.detach()):.3f}")
        bar.close()
        train_loss = total / len(tr)
        sched.step(train_loss)
        model.eval()
        with torch.no_grad():
            test_loss = _mean_loss(torch, model, xt, nt, yt)
        row = {"epoch": epoch + 1, "loss": train_loss, "test_loss": test_loss,
               "lr": opt.param_groups[0]["lr"], "seconds": time.perf_counter() - began}
        history["epochs"].append(row)
        log(f"epoch {epoch + 1}: train loss {train_loss:.4f}, test loss {test_loss:.4f}, "
            f"lr {row['lr']:.2g}, {row['seconds']:.1f} s")
        torch.save({"model": model.state_dict(), "optimizer": opt.state_dict(),
                    "scheduler": sched.state_dict(), "history": history, "epoch": epoch + 1,
                    "rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state()},
                   ckpt_path)
    save_model(model, folder / "model.pt", {"history": history})
    return history


def _resume(torch, ckpt_path: Path, model, opt, sched, rng: np.random.Generator,
            kind: str) -> tuple[dict[str, Any], int]:
    """Load ``ckpt_path`` into the model, optimiser, scheduler and random states; its history
    and epoch. A checkpoint of another ``kind`` is refused."""
    ck = torch.load(ckpt_path, weights_only=False)
    history = ck["history"]
    if history.setdefault("kind", "scn") != kind:
        raise ValueError(f"{ckpt_path} trains a {history['kind']!r} model, not "
                         f"{kind!r}: use another --out or --no-resume")
    model.load_state_dict(ck["model"])
    opt.load_state_dict(ck["optimizer"])
    sched.load_state_dict(ck["scheduler"])
    rng.bit_generator.state = ck["rng"]
    torch.set_rng_state(ck["torch_rng"])
    return history, int(ck["epoch"])


def _check_kind(examples: Examples, kind: str) -> None:
    """``kind`` is one of :data:`KINDS` and ``examples`` have its number of input steps."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    steps = T_P if kind == "evaluation" else T_P + T_F
    if examples.inputs.shape[1] != steps:
        raise ValueError(f"a {kind!r} model reads {steps} input steps; the examples have "
                         f"{examples.inputs.shape[1]} (Examples.action_free() cuts the action)")


def _record_run(history: dict[str, Any], config: TrainConfig, start_epoch: int, batch: int,
                examples: int) -> None:
    """Record this invocation truthfully in ``history``: ``train`` becomes its configuration
    (a resumed run used to keep the first run's), and ``runs`` gains ``{"from_epoch",
    "to_epoch", "resumed", "batch_size", "batch_used", "training_examples"}``. A checkpoint
    written before ``runs`` existed gets a first entry from its stored configuration, marked
    ``"reconstructed"``."""
    runs = history.setdefault("runs", [])
    if start_epoch > 0 and not runs:
        old = history.get("train", {})
        runs.append({"from_epoch": 0, "to_epoch": start_epoch, "resumed": False,
                     "batch_size": old.get("batch_size"), "batch_used": None,
                     "training_examples": None, "reconstructed": True})
    runs.append({"from_epoch": int(start_epoch), "to_epoch": int(config.epochs),
                 "resumed": start_epoch > 0, "batch_size": int(config.batch_size),
                 "batch_used": int(batch), "training_examples": int(examples)})
    history["train"] = asdict(config)
