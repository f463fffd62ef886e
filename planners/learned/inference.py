"""Fast inference of the seq2seq braid model: SCN's ``P(tau | M, a)`` for all actions at once.

:func:`planners.learned.model._word_log_probs` (the reference, through ``torch.nn.LSTM``) runs
the decoder on every open prefix: ``A``, ``A (V-1)`` and ``A (V-1)^2`` rows for ``K = 3``. This
module computes the same numbers (eval mode, so no dropout) with these savings, none of which
changes a result beyond float32 rounding:

* **Shared context.** The encoder's leading steps that are equal in every row (SCN's ``T_p``
  context steps: only the ``T_f`` action steps differ between actions) are run once, on one row.
* **One matrix product per layer for the inputs.** A layer's input products for all its steps
  are one ``addmm``; a step is then one ``addmm`` (the recurrent product) and a few element-wise
  operations (``torch.lstm_cell`` takes about twenty on these small tensors).
* **Token inputs as a gather.** In the decoder's later steps a one-hot token's input product
  ``W_ih onehot`` is a row of ``W_ih``, and the recurrent product ``W_hh h`` depends only on the
  prefix *before* the last token, so it is computed on ``A (V-1)^(k-1)`` rows and broadcast over
  the ``V - 1`` next tokens; the second layer's recurrent product likewise.
* **No ``tanh``.** PyTorch's CPU ``tanh`` costs about four times its ``sigmoid`` (AMD EPYC, torch
  2.13), so every ``tanh`` is ``2 sigmoid(2 z) - 1``, with the doublings folded into the weights
  (exact in floating point: powers of two): the ``g`` gate's columns are doubled, the cell
  state is carried doubled (``C = 2 c``) and the hidden state halved (``h / 2``), and every
  matrix that reads a hidden state is doubled (:func:`_scaled`, :func:`_cell`).
* **Log-softmax along the long axis.** The output layer is computed transposed, ``(V, rows)``,
  so the log-softmax runs over the contiguous rows, not over 7 numbers at a time.
* **Memory.** The decoder's big working tensors live in scratch buffers reused between calls;
  the last step's cell state is not kept.

Entropies agree with the reference to 3.1e-6 bits (measured, 60 random SCN inputs, n = 2..4;
the pass this one replaced: 2.6e-6); the tests check 2e-5 on log-probabilities and 1e-5 bits on entropies.
``torch`` is passed in (imported lazily by the caller).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Weights", "extract_weights", "word_log_probs"]


@dataclass(frozen=True)
class Weights:
    """The trained tensors in the scaled units of :func:`_cell`, transposed for ``rows @ W``,
    gate blocks ordered ``i, f, o, g``: per layer ``(in, 4 H)`` input and ``(H, 4 H)``
    recurrent matrices and ``(4 H,)`` summed biases; ``dec_ih[0]`` holds one row per token and
    ``dec_start`` is the start token's row plus the bias. The output layer is held transposed:
    ``out_wt`` ``(n_tokens, H)`` and ``out_b`` ``(n_tokens, 1)``. ``enc_params``: the encoder's
    tensors unscaled, as ``torch.lstm`` takes them (for the shared context steps); ``half``: a
    0-d 0.5 (a Python scalar costs more in an in-place operation on small tensors)."""

    enc_params: tuple[Any, ...]
    enc_ih: tuple[Any, ...]
    enc_hh: tuple[Any, ...]
    enc_b: tuple[Any, ...]
    dec_ih: tuple[Any, ...]
    dec_hh: tuple[Any, ...]
    dec_b: tuple[Any, ...]
    dec_start: Any
    out_wt: Any
    out_b: Any
    half: Any
    start: int


def extract_weights(torch, model) -> Weights:
    """:class:`Weights` of a :func:`~planners.learned.model.build_model` model (copied)."""
    def layers(lstm):
        ih, hh, b = [], [], []
        for k in range(lstm.num_layers):
            # a layer above the first reads the halved hidden state of the one below
            ih.append(_scaled(torch, getattr(lstm, f"weight_ih_l{k}").t(), 2.0 if k else 1.0))
            hh.append(_scaled(torch, getattr(lstm, f"weight_hh_l{k}").t(), 2.0))
            b.append(_scaled(torch, getattr(lstm, f"bias_ih_l{k}") + getattr(lstm, f"bias_hh_l{k}"),
                             1.0))
        return tuple(ih), tuple(hh), tuple(b)

    with torch.no_grad():
        enc, dec = layers(model.encoder), layers(model.decoder)
        start = model.cfg.n_tokens
        params = tuple(p.detach().clone() for p in model.encoder._flat_weights)
        return Weights(params, *enc, *dec, dec_start=(dec[0][0][start] + dec[2][0]).contiguous(),
                       out_wt=(2.0 * model.out.weight.detach()).contiguous(),
                       out_b=model.out.bias.detach().clone()[:, None],
                       half=torch.tensor(0.5), start=start)


def _scaled(torch, t, factor: float):
    """PyTorch's ``(..., 4 H)`` gate blocks ``i, f, g, o`` reordered to ``i, f, o, g``, times
    ``factor``, the ``g`` block doubled once more (a copy)."""
    i, f, g, o = t.detach().chunk(4, dim=-1)
    return torch.cat([factor * i, factor * f, factor * o, 2.0 * factor * g], dim=-1).contiguous()


def _scratch(torch, scratch: dict | None, key: str, shape: tuple[int, ...]):
    """A float32 tensor of ``shape``, reused from ``scratch`` (a dict) when it holds one: fresh
    megabyte tensors cost page faults on every call, more than the arithmetic on them."""
    if scratch is None:
        return torch.empty(shape)
    t = scratch.get(key)
    if t is None or tuple(t.shape) != tuple(shape):
        t = scratch[key] = torch.empty(shape)
    return t


def _cell(torch, w: Weights, gates, c2, scratch: dict | None = None, key: str = ""):
    """One LSTM cell in scaled units, in place on ``gates`` ``(..., 4 H)``: ``(h / 2, 2 c)``.

    ``gates``: pre-activations ``i, f, o`` and ``2 z_g`` (the ``g`` columns of the weights
    doubled); ``c2``: the doubled cell state ``2 c`` (broadcastable to ``(..., H)``) or ``None``
    for a zero state. With ``s = sigmoid(2 z_g)``, ``tanh(z_g) = 2 s - 1``, so
    ``2 c' = 2 f c + 4 i s - 2 i`` and ``h / 2 = o (sigmoid(2 c') - 1/2)``. With ``scratch``
    the results go to its buffers named after ``key`` (valid until the next call)."""
    gates.sigmoid_()
    i, f, o, s = gates.chunk(4, -1)
    a, b = (i, s) if c2 is None else (f, c2)
    if scratch is None:
        c_new = torch.mul(a, b)
    else:
        shape = gates.shape[:-1] + (gates.shape[-1] // 4,)
        c_new = torch.mul(a, b, out=_scratch(torch, scratch, key + "c", shape))
    if c2 is None:
        c_new.mul_(4.0)
    else:
        c_new.addcmul_(i, s, value=4.0)
    c_new.sub_(i, alpha=2.0)
    half_h = (torch.sigmoid(c_new) if scratch is None else
              torch.sigmoid(c_new, out=_scratch(torch, scratch, key + "h", c_new.shape)))
    return half_h.sub_(w.half).mul_(o), c_new


def _shared_steps(x) -> int:
    """How many leading steps of ``x`` ``(B, T, F)`` are equal in every row."""
    equal = (x == x[:1]).all(dim=2).all(dim=0).tolist()
    return equal.index(False) if False in equal else len(equal)


def _encode(torch, w: Weights, x):
    """Final ``(h / 2, 2 c)`` per layer, each ``(B, H)``, of the encoder over ``x``
    ``(B, T, F)``.

    The leading steps equal in every row (``s`` of them) run on one row through
    ``torch.lstm`` (one call for all layers and steps); the rest on all rows, step-major
    ``((T - s) B, F)``, so each layer's input products are one ``addmm`` and each step's rows
    are contiguous; the first of them adds one row's recurrent product to every row."""
    B, T, F = x.shape
    shared = _shared_steps(x)
    if shared:
        zero = x.new_zeros(len(w.enc_hh), 1, w.enc_hh[0].shape[0])
        _, h0, c0 = torch.lstm(x[:1, :shared], (zero, zero), w.enc_params, True,
                               len(w.enc_hh), 0.0, False, False, True)
        heads = [(h0[k] * 0.5, c0[k] * 2.0) for k in range(len(w.enc_hh))]
        if shared == T:
            return [(h.expand(B, -1), c.expand(B, -1)) for h, c in heads]
    below = x[:, shared:].transpose(0, 1).reshape(-1, F)
    states = []
    for k in range(len(w.enc_hh)):
        inputs = torch.addmm(w.enc_b[k], below, w.enc_ih[k])
        h, c = heads[k] if shared else (None, None)
        outs = []
        for t in range(T - shared):
            gates = inputs[t * B:(t + 1) * B]
            if h is None:
                gates = gates.clone()
            elif h.shape[0] == 1:  # the shared state: one row's recurrent product
                gates = gates + torch.mm(h, w.enc_hh[k])
            else:
                gates = torch.addmm(gates, h, w.enc_hh[k])
            h, c = _cell(torch, w, gates, c)
            outs.append(h)
        below = torch.cat(outs)
        states.append((h, c))
    return states


def _log_softmax_rows(torch, w: Weights, half_h, n_valid: int):
    """Log-probabilities ``(rows, V)`` (a transposed view) of the first ``n_valid`` tokens from
    the top layer's ``h / 2`` ``(..., H)``, computed as ``(V, rows)``."""
    logits = torch.addmm(w.out_b[:n_valid], w.out_wt[:n_valid],
                         half_h.reshape(-1, half_h.shape[-1]).t())
    return torch.log_softmax(logits, dim=0).t()


def _first_step(torch, w: Weights, states, n_valid: int):
    """The decoder's step from the start token: per layer ``(h / 2, 2 c)`` ``(B, H)`` and the
    log-probabilities ``(B, V)`` of the first token."""
    new, below = [], None
    for k, (h, c) in enumerate(states):
        if k == 0:
            gates = torch.addmm(w.dec_start, h, w.dec_hh[0])
        else:
            gates = torch.addmm(w.dec_b[k], below, w.dec_ih[k]).addmm_(h, w.dec_hh[k])
        new.append(_cell(torch, w, gates, c))
        below = new[-1][0]
    return new, _log_softmax_rows(torch, w, below, n_valid)


def _next_gates(torch, k: int, w: Weights, tokens, below, h, scratch, key):
    """Pre-activations ``(B P, G, 4 H)`` of decoder layer ``k`` for ``B P`` prefixes grown by
    ``G`` tokens: the recurrent product of the prefixes' ``h / 2`` ``(B P, H)`` broadcast over
    the tokens, plus the tokens' input rows (first layer, ``tokens`` ``(G, 4 H)``) or the
    product of the layer below's ``h / 2`` ``(B P, G, H)``."""
    rec = torch.addmm(w.dec_b[k], h, w.dec_hh[k])[:, None]
    if tokens is not None:
        shape = (rec.shape[0], tokens.shape[0], rec.shape[-1])
        return torch.add(rec, tokens[None], out=_scratch(torch, scratch, key, shape))
    shape = below.shape[:-1] + (rec.shape[-1],)
    gates = _scratch(torch, scratch, key, shape)
    torch.mm(below.reshape(-1, below.shape[-1]), w.dec_ih[k], out=gates.view(-1, shape[-1]))
    return gates.add_(rec)


def word_log_probs(torch, w: Weights, x, n_valid: int, scratch: dict | None = None):
    """Log-probabilities ``(B, W)`` of every braid word of at most ``K = 3`` generators over
    the first ``n_valid`` tokens, from encoder inputs ``x`` ``(B, T, F)`` float32; the words
    and their order are :func:`planners.learned.model._word_log_probs`'s (by length, then
    lexicographic; ``W = 1 + (V-1) + (V-1)^2 V``). Every row has the same agent count, whose
    valid tokens are the first ``n_valid``. ``scratch``: a dict this function keeps its big
    working tensors in between calls (one per caller; not for concurrent calls).
    """
    B = x.shape[0]
    new, total = _first_step(torch, w, _encode(torch, w, x), n_valid)
    finished = [total[:, :1]]
    active = total[:, 1:]  # (B, G): log-probabilities of the open prefixes
    tokens = w.dec_ih[0][1:n_valid]  # (G, 4H): inputs of the non-e tokens
    for step in (1, 2):
        grown, below = [], None
        for k, (h, c) in enumerate(new):
            gates = _next_gates(torch, k, w, tokens if k == 0 else None, below, h, scratch,
                                f"g{step}{k}")
            below, c_new = _cell(torch, w, gates, c[:, None], scratch, f"{step}{k}")
            grown.append((below, c_new))
        logp = _log_softmax_rows(torch, w, below, n_valid).unflatten(0, (B, -1))
        total = active[:, :, None] + logp  # (B, prefixes, V)
        if step == 2:
            finished.append(total.reshape(B, -1))
            break
        finished.append(total[:, :, 0])
        active = total[:, :, 1:].reshape(B, -1)
        new = [(h.reshape(-1, h.shape[-1]), c.reshape(-1, c.shape[-1])) for h, c in grown]
    return torch.cat(finished, dim=1)
