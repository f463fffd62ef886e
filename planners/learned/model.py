"""The seq2seq LSTM of thesis section 4.3.3-4.3.4 (PyTorch, imported lazily).

Architecture (as specified): an encoder LSTM of 2 layers, hidden/cell size 80, reads the
``T_p + T_f`` input steps of :mod:`planners.learned.dataset`; its final states initialise a
decoder LSTM of 2 layers, hidden size 80, which emits ``K = 3`` tokens, each from the previous
token (one-hot; a start token first) through a linear layer to :data:`~.dataset.N_TOKENS`
logits: ``P(tau_1 | M, a)``, ``P(tau_2 | M, a, tau_1)``, ``P(tau_3 | M, a, tau_1, tau_2)``
(eq. 4.2). Dropout 0.3 after each layer. Tokens that do not exist for ``n`` agents
(``sigma_j`` with ``j >= n``) are masked. Training: cross-entropy (teacher forcing), RMSProp
(``alpha = 0.99``), learning rate 1e-3 halved when the training loss has not improved for 3
epochs, down to 1e-5 (``ReduceLROnPlateau``); the thesis' batch size is 10,000.

Checkpoints (``checkpoint.pt`` in the training folder) hold the model, optimiser, scheduler,
epoch, history and random states after every epoch; training resumes from them.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from planners.learned import SHIPPED_MODEL, ModelNotFound, require_torch
from planners.learned.features import K, N_FEATURES, N_TOKENS, Examples, vocabulary

__all__ = ["ModelConfig", "TrainConfig", "accuracy_tables", "inference_fn", "build_model",
           "load_model", "load_shipped_model", "save_model", "train"]


@dataclass(frozen=True)
class ModelConfig:
    """Architecture (defaults: the thesis')."""

    n_features: int = N_FEATURES
    n_tokens: int = N_TOKENS
    hidden: int = 80
    layers: int = 2
    dropout: float = 0.3
    steps: int = K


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


def _valid_mask(torch, n: Any, n_tokens: int):
    """``(B, V)`` bool: tokens that exist for ``n`` agents (e, sigma_1^+-1 .. sigma_{n-1}^+-1)."""
    tokens = torch.arange(n_tokens)[None, :]
    return tokens <= 2 * (n[:, None] - 1)


def build_model(config: ModelConfig = ModelConfig()):
    """A fresh :class:`BraidModel` (a ``torch.nn.Module``)."""
    torch = require_torch()
    nn = torch.nn

    class BraidModel(nn.Module):
        """Encoder-decoder LSTM; see the module docstring."""

        def __init__(self, cfg: ModelConfig) -> None:
            super().__init__()
            self.cfg = cfg
            self.encoder = nn.LSTM(cfg.n_features, cfg.hidden, cfg.layers, batch_first=True,
                                   dropout=cfg.dropout)
            self.decoder = nn.LSTM(cfg.n_tokens + 1, cfg.hidden, cfg.layers, batch_first=True,
                                   dropout=cfg.dropout)
            self.drop = nn.Dropout(cfg.dropout)
            self.out = nn.Linear(cfg.hidden, cfg.n_tokens)

        def encode(self, x):
            _, state = self.encoder(x)
            return state

        def step(self, previous, state, n):
            """One decoder step: ``previous`` ``(B,)`` tokens (``n_tokens`` = start) ->
            masked log-probabilities ``(B, V)`` and the new state."""
            onehot = torch.nn.functional.one_hot(previous, self.cfg.n_tokens + 1).float()
            h, state = self.decoder(onehot[:, None, :], state)
            logits = self.out(self.drop(h[:, 0]))
            logits = logits.masked_fill(~_valid_mask(torch, n, self.cfg.n_tokens), -1e9)
            return torch.log_softmax(logits, dim=-1), state

        def forward(self, x, n, targets):
            """Teacher-forced log-probabilities ``(B, K, V)``."""
            state = self.encode(x)
            prev = torch.full((x.shape[0],), self.cfg.n_tokens, dtype=torch.long)
            out = []
            for k in range(self.cfg.steps):
                logp, state = self.step(prev, state, n)
                out.append(logp)
                prev = targets[:, k]
            return torch.stack(out, dim=1)

        def greedy(self, x, n):
            """Most likely token at each step given the predicted prefix: ``(B, K)``."""
            state = self.encode(x)
            prev = torch.full((x.shape[0],), self.cfg.n_tokens, dtype=torch.long)
            out = []
            for _ in range(self.cfg.steps):
                logp, state = self.step(prev, state, n)
                prev = logp.argmax(dim=-1)
                out.append(prev)
            return torch.stack(out, dim=1)

        def sequence_log_probs(self, x, n, n_valid: int):
            """Log-probabilities ``(B, W)`` of every braid word of at most ``K`` generators over
            the first ``n_valid`` tokens: the distribution ``P(tau | M, a)`` of eq. 4.2.

            A word ends at its first ``e`` (the thesis: once no further crossing occurs, all
            later events are ``e``), so the words are ``e``; ``g1 e``; ``g1 g2 e``; ``g1 g2 g3``
            with ``g`` non-trivial: ``W = 1 + (V-1) + (V-1)^2 V`` for ``K = 3`` (``V`` =
            ``n_valid``). Order: by length, then lexicographic.
            """
            state = self.encode(x)
            B = x.shape[0]
            prev = torch.full((B,), self.cfg.n_tokens, dtype=torch.long)
            active = torch.zeros(B, 1)  # log-probabilities of the open (all non-e) prefixes
            finished = []
            nn_ = n
            for k in range(self.cfg.steps):
                logp, state = self.step(prev, state, nn_)
                logp = logp[:, :n_valid].reshape(B, -1, n_valid)  # (B, prefixes, V)
                total = active[:, :, None] + logp
                if k == self.cfg.steps - 1:
                    finished.append(total.reshape(B, -1))
                    break
                finished.append(total[:, :, 0])
                active = total[:, :, 1:].reshape(B, -1)
                grow = n_valid - 1
                h, c = state
                state = (h.repeat_interleave(grow, dim=1), c.repeat_interleave(grow, dim=1))
                prev = torch.arange(1, n_valid).repeat(h.shape[1])
                nn_ = nn_.repeat_interleave(grow)
            return torch.cat(finished, dim=1)

    return BraidModel(config)


def _tensors(torch, ex: Examples):
    return (torch.from_numpy(np.ascontiguousarray(ex.inputs, dtype=np.float32)),
            torch.from_numpy(ex.n.astype(np.int64)), torch.from_numpy(ex.labels.astype(np.int64)))


def _loss(torch, model, x, n, y):
    logp = model(x, n, y)
    return torch.nn.functional.nll_loss(logp.reshape(-1, logp.shape[-1]), y.reshape(-1))


def train(examples: Examples, folder: Path, *, model_config: ModelConfig = ModelConfig(),
          train_config: TrainConfig = TrainConfig(), resume: bool = True,
          progress: bool = True, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Train on ``examples[~test]``, checkpointing into ``folder`` after every epoch.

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
    history: dict[str, Any] = {"epochs": [], "model": asdict(model_config),
                               "train": asdict(train_config)}
    rng = np.random.default_rng(train_config.seed)
    start_epoch = 0
    if resume and ckpt_path.exists():
        ck = torch.load(ckpt_path, weights_only=False)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        sched.load_state_dict(ck["scheduler"])
        history = ck["history"]
        rng.bit_generator.state = ck["rng"]
        torch.set_rng_state(ck["torch_rng"])
        start_epoch = ck["epoch"]
        log(f"resumed from {ckpt_path} after epoch {start_epoch}")
    tr = examples.subset(~examples.test)
    te = examples.subset(examples.test)
    x, n, y = _tensors(torch, tr)
    xt, nt, yt = _tensors(torch, te)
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
            test_loss = float(_loss(torch, model, xt, nt, yt)) if len(te) else float("nan")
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


def save_model(model, path: Path, meta: dict[str, Any]) -> None:
    """Write the weights, the architecture and ``meta`` (JSON-ready) to ``path``."""
    torch = require_torch()
    torch.save({"state": model.state_dict(), "config": asdict(model.cfg),
                "meta": json.dumps(meta)}, Path(path))


def load_model(path: Path):
    """A model written by :func:`save_model`, in eval mode, with ``model.meta`` (dict)."""
    torch = require_torch()
    path = Path(path)
    if not path.exists():
        raise ModelNotFound(f"no model at {path}; train one with: socnav learn train")
    data = torch.load(path, weights_only=True)
    model = build_model(ModelConfig(**data["config"]))
    model.load_state_dict(data["state"])
    model.eval()
    model.meta = json.loads(data["meta"])
    return model


_SHIPPED = None


def load_shipped_model():
    """The model shipped in the repository (:data:`planners.learned.SHIPPED_MODEL`), cached."""
    global _SHIPPED
    if _SHIPPED is None:
        _SHIPPED = load_model(SHIPPED_MODEL)
    return _SHIPPED


def accuracy_tables(model, examples: Examples) -> dict[str, Any]:
    """Tables 4.2 and 4.3 on ``examples[test]``, per data set ``X_{C|R, n}``.

    Table 4.2: the fraction of examples whose whole predicted topology (greedy decoding, ``K``
    tokens) is right, and per event ``tau_1..tau_K``; beside it the word baselines of
    :func:`_word_priors` and ``tau_by_class``, the whole-topology accuracy per true ``tau_1``. Table 4.3: for each true next generator
    ``tau_1`` the fraction predicted right, against the prior baseline (guessing each generator
    with its training frequency: expected accuracy = that frequency) and random guessing
    (``1 / (2 (n - 1) + 1)``).
    """
    torch = require_torch()
    names = vocabulary()
    out: dict[str, Any] = {"table_4_2": {}, "table_4_3": {}}
    test = examples.subset(examples.test)
    train_ = examples.subset(~examples.test)
    model.eval()
    for ws_code, ws in enumerate(("C", "R")):
        for n in sorted(set(examples.n.tolist())):
            key = f"X_{ws},{n}"
            sel = (test.workspace == ws_code) & (test.n == n)
            if not sel.any():
                continue
            sub = test.subset(sel)
            x, nn_, y = _tensors(torch, sub)
            with torch.no_grad():
                pred = model.greedy(x, nn_).numpy()
            y = sub.labels
            v = 2 * (n - 1) + 1
            tr_sel = (train_.workspace == ws_code) & (train_.n == n)
            right = (pred == y).all(axis=1)
            row = {"examples": int(len(sub)), "tau": float(right.mean()),
                   **_word_priors(train_.labels[tr_sel], y)}
            for k in range(K):
                row[f"tau_{k + 1}"] = float((pred[:, k] == y[:, k]).mean())
            row["tau_by_class"] = {names[t]: float(right[y[:, 0] == t].mean())
                                   if (y[:, 0] == t).any() else None for t in range(v)}
            out["table_4_2"][key] = row
            freq = np.bincount(train_.labels[tr_sel, 0], minlength=v)[:v].astype(float)
            freq = freq / max(freq.sum(), 1.0)
            per = {}
            for t in range(v):
                m = y[:, 0] == t
                per[names[t]] = {"accuracy": float((pred[m, 0] == t).mean()) if m.any() else None,
                                 "count": int(m.sum()), "prior": float(freq[t]),
                                 "random": 1.0 / v}
            out["table_4_3"][key] = per
    return out


def _word_priors(train_labels: np.ndarray, test_labels: np.ndarray) -> dict[str, float]:
    """Baselines of the whole topology ``tau`` from the training words' frequencies:
    ``prior_tau`` (guessing each word with its training frequency: expected accuracy
    ``sum_w p_train(w) p_test(w)``) and ``majority_tau`` (always the most frequent word)."""
    if len(train_labels) == 0 or len(test_labels) == 0:
        return {"prior_tau": None, "majority_tau": None}
    words, counts = np.unique(train_labels, axis=0, return_counts=True)
    p_train = counts / counts.sum()
    match = (test_labels[:, None, :] == words[None, :, :]).all(axis=2)  # (E, W)
    p_test = match.mean(axis=0)
    return {"prior_tau": float((p_train * p_test).sum()),
            "majority_tau": float(p_test[int(np.argmax(counts))])}


def inference_fn(model):
    """``f(inputs (A, T, F) float32, n: int) -> (A,)`` entropies (bits) of ``P(tau | M, a)`` over
    the braid words of :meth:`sequence_log_probs`."""
    torch = require_torch()

    def entropy(inputs: np.ndarray, n: int) -> np.ndarray:
        v = 2 * (n - 1) + 1
        with torch.inference_mode():
            x = torch.from_numpy(np.ascontiguousarray(inputs, dtype=np.float32))
            lp = model.sequence_log_probs(x, torch.full((x.shape[0],), n, dtype=torch.long), v)
            lp = torch.clamp(lp, min=-80.0)
            p = lp.exp()
            h = -(p * lp).sum(dim=1) / math.log(2.0)
        return h.numpy().astype(float)

    return entropy
