"""Table I of the paper by measurement: the five networks trained and tested on the same data.

Taught in ``notebooks/06_dual_cnn.ipynb``; run from the shell with ``python -m gentlegrasp_min table1``.

:func:`run_table1` trains every row of :data:`gentlegrasp_min.model.VARIANTS` (CNN on the
deformation only, Dual-CNN with 3 x 3 and 5 x 5 kernels, one layer fewer, one layer more) on the
*same* training, validation and test frames, for each requested split:

* ``"random"`` — the paper's 80/20 split of frames.  Neighbouring frames of one grasp (33 ms apart,
  nearly the same image and label) fall on both sides, so the test MSE measures how well a network
  interpolates between frames it has almost seen.  This is the number comparable with the paper's.
* ``"grasp"`` — whole grasps on one side: the test frames come from grasps never seen in training
  (same objects).  This is the honest estimate of the error the closed loop meets on a new grasp.

The result (:class:`Table1`) holds per row and split the test MSE (N^2), RMSE and MAE (N), the
Fig. 6(d) confusion-matrix accuracy, training epochs and time, and the CoordCNN / Dual-CNN error
ratio (the paper's is 0.0236 / 0.0037 = 6.4); :meth:`Table1.to_markdown` and :meth:`Table1.save`
write it as markdown and JSON.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import DATA_DIR
from .. import __version__, _checks
from ..io import jsonable
from ..model import (TABLE1_LABELS, TABLE1_PAPER, VARIANTS, as_data, split_frames, build_model,
                     data_checksum, frame_metrics, plot_confusions, train)

__all__ = ["Table1", "run_table1", "load_measured", "refuse_table_overwrite", "TABLE1_KIND"]

#: ``kind`` of a saved Table I JSON (it lists the markdown beside it: :func:`gentlegrasp_min.io.write_listed`)
TABLE1_KIND = "gentlegrasp_min.table1"


@dataclass
class Table1:
    """Measured Table I.  ``rows``: one dict per (split, variant) with ``variant``, ``label``,
    ``split``, ``test_mse`` (N^2), ``rmse``, ``mae`` (N), ``accuracy``, ``within_one`` (Fig. 6(d)),
    ``best_epoch``, ``epochs_run``, ``stopped``, ``train_s``, ``n_parameters``, ``paper_mse``;
    ``confusion[split][variant]`` the counts; ``params`` how it was run."""

    rows: list = field(default_factory=list)
    confusion: dict = field(default_factory=dict)
    edges: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)

    def row(self, split: str, variant: str) -> dict:
        for r in self.rows:
            if r["split"] == split and r["variant"] == variant:
                return r
        raise KeyError(f"no row for split {split!r}, variant {variant!r}")

    @property
    def splits(self) -> list[str]:
        return list(dict.fromkeys(r["split"] for r in self.rows))

    def ratio(self, split: str) -> float:
        """CoordCNN / Dual-CNN (3x3) test-MSE ratio on ``split`` (paper: 6.4)."""
        return self.row(split, "coord_cnn")["test_mse"] / self.row(split, "dual_3x3")["test_mse"]

    def to_dict(self) -> dict:
        out = {"rows": self.rows, "confusion": self.confusion, "edges": self.edges, "params": self.params,
               "paper": {"mse": TABLE1_PAPER, "ratio": TABLE1_PAPER["coord_cnn"] / TABLE1_PAPER["dual_3x3"]}}
        out["ratio"] = {}
        for s in self.splits:
            try:
                out["ratio"][s] = self.ratio(s)
            except KeyError:
                pass
        return out

    def to_markdown(self) -> str:
        splits = self.splits
        variants = list(dict.fromkeys(r["variant"] for r in self.rows))
        head = "| Models | paper MSE / N² | " + " | ".join(
            f"MSE / N² ({'random frames' if s == 'random' else 'unseen grasps'})" for s in splits) + " |"
        lines = [head, "|" + " --- |" * (2 + len(splits))]
        for v in variants:
            cells = []
            for s in splits:
                try:
                    r = self.row(s, v)
                    cells.append(f"{r['test_mse']:.4f} (acc {r['accuracy']:.2f})")
                except KeyError:
                    cells.append("–")
            lines.append(f"| {TABLE1_LABELS.get(v, v)} | {TABLE1_PAPER.get(v, math.nan):.4f} | " + " | ".join(cells) + " |")
        d = self.to_dict()
        if d["ratio"]:
            lines.append("")
            lines.append("CoordCNN / Dual-CNN test-MSE ratio: paper " f"{d['paper']['ratio']:.1f}; measured " +
                         ", ".join(f"{v:.2f} ({'random frames' if s == 'random' else 'unseen grasps'})"
                                   for s, v in d["ratio"].items()) + ".")
        p = self.params
        lines.append(f"{p.get('n_frames', '?')} frames; test fraction {p.get('test_fraction')}, validation "
                     f"{p.get('val_fraction')} of the rest; Adam, {p.get('schedule', 'plateau')} schedule, lr {p.get('lr')}, "
                     f"batch {p.get('batch_size')}, "
                     f"{p.get('epochs')} epochs (early-stopping patience {p.get('patience')}; best validation epoch kept), "
                     f"seed {p.get('seed')}; acc = Fig. 6(d) confusion accuracy (10 intervals).")
        return "\n".join(lines)

    def paths(self, path) -> tuple[Path, Path]:
        """``(<path>.md, <path>.json)`` for a stem ``path`` (``.md``/``.json`` on it are dropped)."""
        p = Path(path)
        p = p.with_suffix("") if p.suffix in (".md", ".json") else p
        return p.with_name(p.name + ".md"), p.with_name(p.name + ".json")

    def files(self, path) -> list:
        """``[(<path>.md, bytes), (<path>.json, bytes)]`` of :meth:`save`; the JSON (``kind``
        :data:`TABLE1_KIND`) lists the markdown's SHA-256 (:func:`gentlegrasp_min.io.listing`)."""
        from ..io import listing

        md, js = self.paths(path)
        md_file = [(md, (self.to_markdown() + "\n").encode())]
        return md_file + [(js, listing(TABLE1_KIND, md_file, body=jsonable(self.to_dict())))]

    def save(self, path, *, force: bool = False) -> tuple[Path, Path]:
        """Write ``<path>.md`` and ``<path>.json`` as one all-or-nothing save (the JSON last).  The JSON
        lists the markdown's SHA-256, so a later save replaces a pair it wrote and refuses
        (FileExistsError) a file of the same name that it did not write, or that was changed since,
        unless ``force``.  Returns both paths."""
        from ..io import write_group

        refuse_table_overwrite(path, force)
        files = self.files(path)
        write_group([(p, lambda fh, b=b: fh.write(b)) for p, b in files])
        return files[0][0], files[1][0]

    @classmethod
    def load(cls, path) -> "Table1":
        """Read ``<path>.json`` written by :meth:`save`; ValueError naming what is missing."""
        p = Path(path)
        p = p.with_suffix("") if p.suffix in (".md", ".json") else p
        js = p.with_name(p.name + ".json")
        try:
            d = json.loads(js.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{js} is not valid JSON ({exc})") from None
        missing = [k for k in ("rows", "confusion", "edges", "params") if not isinstance(d, dict) or k not in d]
        if missing:
            raise ValueError(f"{js} is not a Table I file: it lacks {missing}")
        return cls(d["rows"], d["confusion"], d["edges"], d["params"])

    def plot_confusions(self, split: str = "random", axes=None):
        """Fig. 6(d): Dual-CNN (left) and CoordCNN (right) confusion matrices; returns the axes."""

        from ..model import ConfusionMatrix

        cms = [ConfusionMatrix(np.asarray(self.confusion[split][v]), np.asarray(self.edges[split]))
               for v in ("dual_3x3", "coord_cnn")]
        titles = [f"{TABLE1_LABELS[v].split(' (')[0]}: acc {cm.accuracy:.2f}"
                  for v, cm in zip(("dual_3x3", "coord_cnn"), cms)]
        return plot_confusions(cms, titles, axes=axes)   # one shared colour bar at the right


#: The converged Table I measured on the paper-scale set, shipped with the package; how it was made
#: (the commands, the machine, the wall times) is in its ``.md``.
MEASURED_PATH = DATA_DIR / "table1_measured"


def load_measured() -> Table1:
    """The shipped, measured Table I (``data/table1_measured.json``; notes in ``.md``)."""
    return Table1.load(MEASURED_PATH)


def refuse_table_overwrite(path, force: bool) -> tuple[Path, Path]:
    """The ``(md, json)`` of :meth:`Table1.save` at ``path``; FileExistsError naming a file there that
    a save of Table I did not write (or that was changed since), unless ``force``."""
    from ..io import listed_in, refuse_overwrite

    md, js = Table1().paths(path)
    for target in (md, js):
        refuse_overwrite(target, force=force, ours=listed_in(js, TABLE1_KIND), flag="--force (force=True)")
    return md, js


def run_table1(data, *, variants=tuple(VARIANTS), splits=("random", "grasp"), epochs: int = 12,
               batch_size: int = 256, lr: float = 3e-3, schedule: str = "onecycle", patience="auto",
               test_fraction: float = 0.2,
               val_fraction: float = 0.1, max_time_per_model: float | None = None, seed: int = 0,
               threads: int | None = None, progress: bool = True, out=None, force: bool = False,
               workers: int = 1) -> Table1:
    """Train and test every variant on the same frames for each split; returns a :class:`Table1`.

    ``data`` as for :func:`gentlegrasp_min.model.train`; ``variants`` names of
    :data:`~gentlegrasp_min.model.VARIANTS` or a mapping ``name -> ArchConfig`` (e.g. smaller
    networks for a quick run; the names still label the rows).  Each network starts from the same seed,
    sees the same train/validation/test frames of a split, and is trained with the same optimiser
    settings (``epochs``, ``batch_size``, ``lr``, ``schedule``, ``patience`` as for
    :func:`~gentlegrasp_min.model.train`, whose defaults they share); ``max_time_per_model`` (s) caps
    each training (None: no cap).  ``out``: a path stem; the table so far is written there
    (:meth:`Table1.save`) after every trained network, so an interrupted run keeps its finished rows;
    files there that the package did not write are refused before any training, unless ``force``.
    ``workers``: trainings run at once, each in its own forked process
    (:func:`gentlegrasp_min.model.parallel.run_trainings`); give ``threads=1`` with it.  The rows
    are those of ``workers=1`` in the same order; with ``threads=1`` their numbers are bit-identical
    on one machine (only the timings differ).
    """
    from ..model.parallel import run_trainings, shared
    configs = dict(variants) if isinstance(variants, dict) else {}
    for v in variants:
        if v not in VARIANTS:
            raise ValueError(f"unknown variant {v!r}; known: {', '.join(VARIANTS)}")
        configs.setdefault(v, VARIANTS[v])
    if not configs:
        raise ValueError("variants is empty")
    variants = list(configs)
    for s in splits:
        if s not in ("random", "grasp"):
            raise ValueError(f"split must be 'random' or 'grasp', got {s!r}")
    seed = _checks.integer("seed", seed, 0)
    workers = _checks.integer("workers", workers, 1, 256)
    d = as_data(data)
    n = len(d)
    if out is not None:   # before the trainings, not after the first one
        refuse_table_overwrite(out, force)
    table = Table1(params={"n_frames": n, "epochs": epochs, "batch_size": batch_size, "lr": lr,
                           "schedule": schedule, "patience": patience, "test_fraction": test_fraction, "val_fraction": val_fraction,
                           "max_time_per_model": max_time_per_model, "seed": seed, "threads": threads,
                           "variants": {v: c.to_dict() for v, c in configs.items()}, "splits": list(splits), "package_version": __version__,
                           "data_checksum": data_checksum(d)})
    from tqdm.auto import tqdm

    t_run = time.perf_counter()
    tasks = []
    for s in splits:
        trval, te = split_frames(s, n, d.episode, test_fraction, np.random.SeedSequence([seed, 1]))
        tr, va = split_frames(s, n, d.episode, val_fraction, np.random.SeedSequence([seed, 2]), pool=trval)
        top = float(d.target[te].max())
        table.edges[s] = np.linspace(0.0, top, 11).tolist()
        tasks += [{"variant": v, "config": configs[v], "split": s, "seed": seed, "index": (tr, va, te), "top": top,
                   "train": {"epochs": epochs, "batch_size": batch_size, "lr": lr, "schedule": schedule,
                             "patience": patience, "split": s, "seed": seed, "max_time": max_time_per_model,
                             "threads": threads}} for v in variants]
    done: dict = {}

    def finished(i, result):
        done[i] = result
        table.rows = [done[j][0] for j in sorted(done)]   # the task order, whatever finished first
        table.confusion = {}
        for j in sorted(done):
            table.confusion.setdefault(tasks[j]["split"], {})[tasks[j]["variant"]] = done[j][1]
        if out is not None:
            table.params["wall_s"] = time.perf_counter() - t_run
            table.save(out, force=force)
        bar.set_postfix(split=tasks[i]["split"], model=tasks[i]["variant"], mse=f"{result[0]['test_mse']:.4f}")
        bar.update(1)

    with tqdm(total=len(tasks), desc="Table I", unit="model", disable=not progress) as bar, shared(table1=d):
        run_trainings(_table1_task, tasks, finished, workers=workers)
    return table


def _table1_task(task: dict) -> tuple[dict, list]:
    """One row of :func:`run_table1` (in this process or a worker): :func:`train_row` on the shared frames."""
    from ..model.parallel import shared_data

    return train_row(shared_data(task.get("data", "table1")), task)


def train_row(d, task: dict) -> tuple[dict, list]:
    """Train and test the network ``task["config"]`` on the frames ``task["index"]`` = (train,
    validation, test) of ``d`` with the settings ``task["train"]`` (of :func:`~gentlegrasp_min.model.train`),
    its weights seeded by ``task["seed"]``: ``(row, confusion counts)`` as in :class:`Table1`."""
    v, (tr, va, te) = task["variant"], task["index"]
    model = build_model(task["config"], seed=task["seed"])
    t0 = time.perf_counter()
    res = train(model, d, train_index=tr, val_index=va, test_index=te, progress=False, **task["train"])
    ev = frame_metrics(model, d, te, max_value=task["top"])
    row = {"variant": v, "label": TABLE1_LABELS.get(v, v), "split": task["split"], "test_mse": ev.mse,
           "rmse": ev.rmse, "mae": ev.mae, "accuracy": ev.confusion.accuracy, "within_one": ev.confusion.within_one,
           "best_epoch": res.best_epoch, "epochs_run": res.epochs_run, "stopped": res.stopped,
           "train_s": time.perf_counter() - t0, "samples_per_s": res.samples_per_s,
           "n_parameters": model.n_parameters(), "paper_mse": TABLE1_PAPER.get(v, math.nan),
           "n_train": int(tr.size), "n_val": int(va.size), "n_test": int(te.size), "history": res.history}
    return row, ev.confusion.counts.tolist()
