"""The learned braid model of thesis section 4.3: data sets, the seq2seq LSTM, the shipped model.

* :mod:`.features` (numpy only): the encoding of inputs and tokens, shared by the planner.
* :mod:`.dataset` (numpy only): Social Force experiments ``X_C,n`` / ``X_R,n`` cut into
  (context, action) -> braid examples.
* :mod:`.model` (PyTorch): the encoder-decoder LSTM, training with resumable checkpoints, the
  accuracies of Tables 4.2 and 4.3, and :func:`~.model.load_shipped_model`.

PyTorch is an optional dependency (the ``learn`` extra, CPU build ``torch==2.13.0``);
:func:`require_torch` imports it with a clear error when it is missing.
"""

from __future__ import annotations

from pathlib import Path

from planners.errors import SocnavError

__all__ = ["MissingTorch", "ModelNotFound", "SHIPPED_MODEL", "require_torch"]

#: The small trained model shipped with the project.
SHIPPED_MODEL = Path(__file__).resolve().parent / "models" / "braid_seq2seq.pt"


class MissingTorch(SocnavError, ImportError):
    """PyTorch is needed (the learned braid model) but not installed."""


class ModelNotFound(SocnavError, FileNotFoundError):
    """No trained model at the given path."""


def require_torch():
    """``import torch`` or raise :class:`MissingTorch` with the install command."""
    try:
        import torch  # noqa: PLC0415
    except ImportError:
        raise MissingTorch("the learned braid model needs PyTorch, which is not installed: "
                           "`make install-test` adds the locked CPU build (torch 2.13.0+cpu); "
                           "outside this checkout, pip install 'socnav[learn]'") from None
    return torch
