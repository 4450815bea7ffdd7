"""Target grasp-force prediction from one tactile frame: the Dual-CNN (paper, section II-C, Fig. 5).

Taught in ``notebooks/06_dual_cnn.ipynb``.

The network reads one Tac3D frame and predicts the grasp force (N) to command for the *next* frame
(the demonstrations' label, :class:`~gentlegrasp_min.demos.DemoDataset` ``target``):

* :class:`DualCNN` — two CNN branches, one on the deformed marker-coordinate field, one on the
  FEM-reconstructed, contact-masked nodal force field, each 3 x 20 x 20 (channels = x, y, z); each
  branch is a stack of Conv-BatchNorm-ReLU layers and 2 max-pooling layers (20 -> 10 -> 5); the two
  feature maps are flattened and concatenated, and an MLP (FC-ReLU, dropout 0.2, FC) gives one output.
* :class:`CoordCNN` — the coordinate branch alone: Table I's "CNN (trained with deformation only)".
* :data:`VARIANTS` / :func:`variant` — the five rows of Table I as :class:`ArchConfig` (3 x 3 and
  5 x 5 kernels, one layer fewer, one more) and ``dual_history``, a Dual-CNN that also reads the
  frame index and a short history (:data:`HISTORY_INPUTS`, :func:`history_inputs`; not in the paper).

One file a job: :mod:`.networks` (the CNNs and their config), :mod:`.normalise` (normalisation and
the contact mask), :mod:`.data` (datasets and the two splits), :mod:`.training` (:class:`TrainConfig`,
:func:`train`), :mod:`.metrics` (per-frame metrics, the confusion matrix of Fig. 6(d)),
:mod:`.storage` (save, load, :func:`load_pretrained`).  The choices the paper leaves open (sizes,
normalisation, optimiser and schedule, splits, threads) are stated in those modules; what was measured
to make them is in ``benchmarks/README.md``.

Files (:func:`save_model` / :func:`load_model`): ``<name>.pt`` (the state dict, loaded with
``torch.load(weights_only=True)``) and ``<name>.json`` (architecture, normaliser, training summary and
configuration, training-data checksum, package and torch versions, SHA-256 of the ``.pt``), both
written atomically.  :func:`load_pretrained` loads the model shipped as ``data/dual_cnn.pt``.
"""
from __future__ import annotations

from .data import (FrameData, as_data, check_indices, data_checksum, history_inputs, split_by_grasp,
                   split_frames, split_random)
from .metrics import (ConfusionMatrix, FrameMetrics, confusion_matrix, frame_metrics, plot_channels,
                      plot_confusion, plot_confusions)
from .networks import (BRANCHES, HISTORY_INPUTS, PAPER_VARIANTS, TABLE1_LABELS, TABLE1_PAPER, VARIANTS,
                       ArchConfig, CoordCNN, DualCNN, TactileCNN, build_model, variant)
from .normalise import CHUNK, Normaliser
from .storage import (CHECK_KIND, CHECK_TOLERANCE, FORMAT_VERSION, MODEL_KIND, PRETRAINED_PATH,
                      check_batch_path, check_frames, is_saved_model, load_model, load_pretrained,
                      model_paths, read_sidecar, save_check_batch, save_model, trained_profile,
                      verify_check_batch)
from .training import TrainConfig, TrainResult, train

#: the former names of :class:`FrameMetrics` and :func:`frame_metrics` (notebook 06, the tests)
EvalResult = FrameMetrics
evaluate = frame_metrics

__all__ = ["ArchConfig", "VARIANTS", "TABLE1_LABELS", "TABLE1_PAPER", "variant", "Normaliser",
           "TactileCNN", "DualCNN", "CoordCNN", "build_model", "TrainConfig", "TrainResult", "train",
           "FrameMetrics", "frame_metrics", "evaluate", "EvalResult", "FrameData", "as_data", "split_frames",
           "check_indices", "split_random", "split_by_grasp", "ConfusionMatrix", "confusion_matrix",
           "plot_channels", "plot_confusion", "plot_confusions", "data_checksum", "save_model", "load_model", "load_pretrained",
           "PRETRAINED_PATH", "MODEL_KIND", "CHECK_KIND", "FORMAT_VERSION", "BRANCHES", "CHUNK",
           "save_check_batch", "verify_check_batch", "read_sidecar", "check_batch_path", "CHECK_TOLERANCE",
           "model_paths", "is_saved_model", "HISTORY_INPUTS", "history_inputs", "check_frames",
           "PAPER_VARIANTS", "trained_profile"]
